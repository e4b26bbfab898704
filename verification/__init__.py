"""refimpl verification suite: identities, topology, parity and convergence checks run over
implementations of mesh operators through adapters (``verification.adapters``).

Run ``python -m verification --help`` (console script ``refimpl-verify``).
"""

__version__ = "0.1.0"
SCHEMA = "refimpl-verification/1"

__all__ = ["SCHEMA", "__version__"]
