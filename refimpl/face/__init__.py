"""Face-based (piecewise-constant) tangent vector fields: notes Part I §1–§4.

Submodules: :mod:`.frames` (encoding, Eq. 7), :mod:`.gradients` (hat / Crouzeix–Raviart
gradients, J, A), :mod:`.operators` (Eq. 8–12), :mod:`.hodge` (Eq. 13–14, harmonic fields,
boundary conditions, unified bases), :mod:`.laplacian` (Eq. 15). Derivations and pictures:
``chapters/01_face_based.py``.
"""

from .frames import *  # noqa: F401,F403
from .frames import __all__ as _frames_all
from .gradients import *  # noqa: F401,F403
from .gradients import __all__ as _gradients_all
from .hodge import *  # noqa: F401,F403
from .hodge import __all__ as _hodge_all
from .laplacian import *  # noqa: F401,F403
from .laplacian import __all__ as _laplacian_all
from .operators import *  # noqa: F401,F403
from .operators import __all__ as _operators_all

__all__ = _frames_all + _gradients_all + _operators_all + _hodge_all + _laplacian_all

# Part I §5–§6 (connection, holonomy, n-RoSy / polyvectors, trivial connections)
from .connection import *  # noqa: F401,F403,E402
from .connection import __all__ as _connection_all  # noqa: E402
from .rosy import *  # noqa: F401,F403,E402
from .rosy import __all__ as _rosy_all  # noqa: E402
from .trivial import *  # noqa: F401,F403,E402
from .trivial import __all__ as _trivial_all  # noqa: E402

__all__ = __all__ + _connection_all + _rosy_all + _trivial_all
