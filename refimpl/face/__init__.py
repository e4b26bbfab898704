"""Face-based (piecewise-constant) tangent vector fields: notes Part I.

§1–§4 — :mod:`.frames` (encoding, Eq. 7), :mod:`.gradients` (hat / Crouzeix–Raviart
gradients, J, A), :mod:`.operators` (Eq. 8–12), :mod:`.hodge` (Eq. 13–14, harmonic fields,
boundary conditions, unified bases), :mod:`.laplacian` (Eq. 15); derivations and pictures in
``chapters/01_face_based.py``.

§5–§6 — :mod:`.connection` (discrete Levi-Civita connection on dual edges, transport,
holonomy, tree–cotree generators), :mod:`.rosy` (n-RoSy and polyvector fields, matching,
singularity indices, smoothest n-direction fields), :mod:`.trivial` (trivial connections,
Crane et al. 2010); explained in ``chapters/01_face_connections.py``.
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

from .connection import *  # noqa: F401,F403
from .connection import __all__ as _connection_all
from .rosy import *  # noqa: F401,F403
from .rosy import __all__ as _rosy_all
from .trivial import *  # noqa: F401,F403
from .trivial import __all__ as _trivial_all

__all__ = (_frames_all + _gradients_all + _operators_all + _hodge_all + _laplacian_all
           + _connection_all + _rosy_all + _trivial_all)
