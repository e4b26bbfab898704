"""The operator registry: one declaration per canonical operator of the adapter protocol.

Every operator an implementation can be asked for is an :class:`Operator` record here — name,
shape, dtype, sign, units, how an adapter is called for it, how its result is validated, and
its documentation. The registry is built once, at import; everything else reads it:

- :meth:`Implementation.evaluate <verification.adapters.base.Implementation.evaluate>` and
  :func:`verification.adapters.dec.evaluate_dec` call an adapter through :func:`evaluate`;
- the file adapter takes its operator names and expected shapes from :func:`names` and
  :func:`shape`;
- the checks build parameterised names with :func:`name` (``name("vertex_mass_matrix", n=2)``)
  and a test asserts that every operator a check requires is registered;
- ``tools/protocol_page.py`` writes the protocol reference page from :data:`REGISTRY`.

Parameterised operators (a mass kind, a symmetry order n) are declared with their parameters,
so no code parses a name: ``vertex_mass_matrix[n=2]`` is the record with
``family="vertex_mass_matrix"`` and ``params=(("n", 2),)``.

Sizes in shapes: ``nV`` vertices, ``nE`` canonical edges (sorted pairs ``i < j`` of the face
edges, lexicographic order), ``nF`` faces; ``3nF`` rows are the interleaved face-vector layout
(row ``3f + c`` is component ``c`` of face ``f``).
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from .. import profile
from ..errors import AdapterOutputError, UnsupportedOperator

MASS_KINDS: tuple[str, ...] = ("galerkin", "barycentric", "voronoi", "mixed")
STAR_KINDS: tuple[str, ...] = ("circumcentric", "barycentric")
VERTEX_SYMMETRIES: tuple[int, ...] = (1, 2, 4)
FACE_CONNECTION_SYMMETRIES: tuple[int, ...] = (1, 2, 4, 6)

#: Capabilities an adapter may declare in ``Implementation.capabilities`` (besides operators).
CAPABILITIES: dict[str, str] = {
    "intrinsic": "accepts intrinsic meshes (faces + squared edge lengths, no positions) "
                 "through ``Implementation.intrinsic()``; used by the flat-torus studies",
}


@dataclass(frozen=True)
class Operator:
    """One canonical operator of the protocol.

    ``shape`` uses the size symbols ``nV``, ``nE``, ``nF``, ``3nF`` (``()`` for a Python int);
    ``kind`` is ``"sparse"`` (a ``scipy.sparse`` matrix, returned as CSR), ``"vector"`` (a 1-D
    ndarray) or ``"int"`` (a Python int); ``dtype`` the canonical dtype of the values.
    ``method``/``args`` say how an adapter is called: ``getattr(impl, method)(V, F, *args)``.
    ``coerce`` (real vectors only): the result is converted with ``np.asarray(dtype=float64)``
    instead of having its dtype checked. ``pattern`` names the sparsity pattern the file adapter
    enforces (``diagonal``, ``vertex-adjacency``, ...; empty if unconstrained).
    ``conventions`` lists the manifest keys that may declare a non-canonical form.
    """

    name: str
    family: str
    part: str
    shape: tuple[str, ...]
    kind: str
    dtype: str
    units: str
    sign: str
    doc: str
    method: str
    args: tuple = ()
    params: tuple[tuple[str, object], ...] = ()
    coerce: bool = False
    pattern: str = ""
    conventions: tuple[str, ...] = ()
    evaluable: bool = True  # False: needs more input than (V, F) (face_field_indices)
    allow_nan: bool = False  # NaN is a canonical value (e.g. "undefined at the boundary")
    aliases: tuple[str, ...] = field(default=())

    @property
    def param_dict(self) -> dict:
        return dict(self.params)

    def size(self, nV: int, nF: int, nE: int) -> tuple[int, ...]:
        sizes = {"nV": nV, "nF": nF, "nE": nE, "3nF": 3 * nF}
        return tuple(sizes[s] for s in self.shape)


def _bracket(family: str, params: tuple) -> str:
    if not params:
        return family
    inner = ",".join(f"{k}={v}" if k == "n" else f"{v}" for k, v in params)
    return f"{family}[{inner}]"


_OPS: list[Operator] = []


def _add(family: str, part: str, shape, kind: str, dtype: str, units: str, sign: str,
         doc: str, method: str | None = None, args: tuple = (), params: tuple = (),
         **kw) -> None:
    _OPS.append(Operator(_bracket(family, params), family, part, tuple(shape), kind, dtype,
                         units, sign, doc, method or family, tuple(args), tuple(params), **kw))


# -- scalar (notes Part I §2) ---------------------------------------------------------------
_add("cotan_laplacian", "scalar", ("nV", "nV"), "sparse", "float64", "dimensionless",
     "positive semi-definite",
     "Cotangent Laplacian ``(L f)_i = 1/2 Σ_{j~i} (cot α_ij + cot β_ij)(f_i − f_j)`` (notes "
     "Part I Eq. 11). ``L @ 1 = 0``, ``L = Lᵀ``. libigl's ``cotmatrix`` is the negative.",
     pattern="vertex-adjacency", conventions=("sign",))
_MASS_DOC = {
    "galerkin": "consistent P1 mass ``M_ij = ∫ φ_i φ_j dA`` (area/6 diagonal, area/12 "
                "off-diagonal per triangle)",
    "barycentric": "diagonal, one third of the incident triangle areas",
    "voronoi": "diagonal, signed circumcentric dual areas ``Σ |e|² cot θ / 8`` (negative "
               "contributions on obtuse triangles kept); the same matrix as "
               "``dec_star0[circumcentric]`` (refimpl's kind ``circumcentric``; not libigl's "
               "VORONOI, which is ``mixed``)",
    "mixed": "diagonal, Meyer et al. 2003 mixed Voronoi areas (= libigl VORONOI): "
             "circumcentric on non-obtuse triangles, area/2 at an obtuse corner and area/4 at "
             "the other two",
}
for _k in MASS_KINDS:
    _add("mass_matrix", "scalar", ("nV", "nV"), "sparse", "float64", "area",
         "signed (negative entries possible on obtuse triangles)" if _k == "voronoi"
         else "positive",
         f"Vertex mass, kind ``{_k}``: {_MASS_DOC[_k]}. ``1ᵀ M 1`` = total area.",
         args=(_k,), params=(("kind", _k),),
         pattern="vertex-adjacency" if _k == "galerkin" else "diagonal",
         aliases=("dec_star0[circumcentric]",) if _k == "voronoi" else
         ("dec_star0[barycentric]",) if _k == "barycentric" else ())
_add("angle_defect", "scalar", ("nV",), "vector", "float64", "radians",
     "positive where the surface is convex",
     "``2π − Σθ`` at interior vertices, ``π − Σθ`` at boundary vertices (θ the incident corner "
     "angles), so that ``Σ_v K_v = 2πχ`` (discrete Gauss–Bonnet, boundary turning included).",
     coerce=True)

# -- topology -------------------------------------------------------------------------------
for _name, _doc in (
        ("euler_characteristic", "``χ = V − E + F`` over referenced vertices"),
        ("genus", "total genus ``Σ_c (2 − χ_c − b_c)/2`` over connected components"),
        ("n_boundary_loops", "number of boundary loops (cycles of edges with one incident "
                             "face)"),
        ("n_components", "number of vertex-connected components")):
    _add(_name, "topology", (), "int", "int", "count", "—",
         f"Python int from the combinatorics of ``F``: {_doc}.")

# -- face-based (notes Part I) --------------------------------------------------------------
_add("face_gradient", "face", ("3nF", "nV"), "sparse", "float64", "1/length", "—",
     "Gradient of the hat (P1) interpolant, constant per face, ``∇φ_i = n × e_jk / 2|t|``, "
     "row ``3f + c`` (``igl.grad`` stacks coordinate blocks, row ``c nF + f``).",
     pattern="face-vertices", conventions=("layout",))
_add("cr_gradient", "face", ("3nF", "nE"), "sparse", "float64", "1/length", "—",
     "Gradient of the Crouzeix–Raviart (edge-midpoint) basis, ``∇ψ_jk = −2 ∇φ_i``.",
     pattern="face-edges", conventions=("layout",))
_add("cr_laplacian", "face", ("nE", "nE"), "sparse", "float64", "dimensionless",
     "positive semi-definite",
     "Crouzeix–Raviart stiffness ``∫ ∇ψ_a · ∇ψ_b`` (notes Part I Eq. 10; off-diagonal "
     "−2 cot θ).", pattern="edge-adjacency", conventions=("sign",))
_add("cr_mass_matrix", "face", ("nE", "nE"), "sparse", "float64", "area", "positive",
     "Crouzeix–Raviart mass ``∫ ψ_a ψ_b``: diagonal, one third of the incident face areas.",
     pattern="diagonal")

# -- DEC (notes Part II) --------------------------------------------------------------------
_add("dec_d0", "dec", ("nE", "nV"), "sparse", "float64", "dimensionless", "—",
     "``(d0 f)_e = f_j − f_i`` for the canonical edge e = (i, j); entries ±1.",
     pattern="edge-vertices")
_add("dec_d1", "dec", ("nF", "nE"), "sparse", "float64", "dimensionless",
     "counter-clockwise",
     "``(d1 c)_t`` = circulation of c around t counter-clockwise: +1 where t walks e from i "
     "to j, −1 where it walks j → i.", pattern="face-edges-d1")
_add("dec_star0", "dec", ("nV", "nV"), "sparse", "float64", "area", "signed",
     "Hodge star on 0-forms, kind ``circumcentric``: signed Voronoi dual areas (the same "
     "matrix as ``mass_matrix[voronoi]``).", args=("circumcentric",),
     params=(("kind", "circumcentric"),), pattern="diagonal")
_add("dec_star0", "dec", ("nV", "nV"), "sparse", "float64", "area", "positive",
     "Hodge star on 0-forms, kind ``barycentric``: a third of the one-ring area (the same "
     "matrix as ``mass_matrix[barycentric]``).", args=("barycentric",),
     params=(("kind", "barycentric"),), pattern="diagonal")
_add("dec_star1", "dec", ("nE", "nE"), "sparse", "float64", "dimensionless",
     "signed (negative across non-Delaunay edges)",
     "Hodge star on 1-forms, kind ``circumcentric``: ``|e*|/|e| = (cot α + cot β)/2``.",
     args=("circumcentric",), params=(("kind", "circumcentric"),), pattern="diagonal")
_add("dec_star1", "dec", ("nE", "nE"), "sparse", "float64", "dimensionless", "positive",
     "Hodge star on 1-forms, kind ``barycentric``: ``2 a_e/|e|²`` (a_e a third of the areas "
     "of the faces at e).", args=("barycentric",), params=(("kind", "barycentric"),),
     pattern="diagonal")
_add("dec_star2", "dec", ("nF", "nF"), "sparse", "float64", "1/area", "positive",
     "Hodge star on 2-forms: ``1/|t|``.", pattern="diagonal")

# -- vertex-based (notes Part III) ----------------------------------------------------------
_VERTEX = {
    "connection_laplacian": (("nV", "nV"), "sparse", "complex128", "dimensionless",
                             "Hermitian positive semi-definite",
                             "connection Laplacian of the power bundle in the implementation's "
                             "own vertex frames: energy ``u^H A u = ∫|∇u|²``",
                             "vertex-adjacency"),
    "mass_matrix": (("nV", "nV"), "sparse", "complex128", "area", "Hermitian positive",
                    "Galerkin mass of the power bundle: ``u^H M u = ∫|u|²``",
                    "vertex-adjacency"),
    "lumped_mass": (("nV", "nV"), "sparse", "complex128", "area", "positive",
                    "lumped (real diagonal) mass of the power bundle", "diagonal"),
    "smoothest_indices": (("nF",), "vector", "int64", "n × index", "—",
                          "n times the index per face of the implementation's smoothest "
                          "n-direction field (measured with its own connection)", ""),
    "designed_indices": (("nF",), "vector", "int64", "n × index", "—",
                         "n times the index per face of the implementation's field designed "
                         "with the singularities of ``design_singularities(V, F, n)`` (a "
                         "suite-chosen deterministic set; the implementation may decline a "
                         "set it cannot represent by raising UnsupportedOperator)", ""),
}
for _op, (_shape, _kind, _dt, _units, _sign, _doc, _pat) in _VERTEX.items():
    for _n in VERTEX_SYMMETRIES:
        _add(f"vertex_{_op}", "vertex", _shape, _kind, _dt, _units, _sign,
             f"{_doc[0].upper()}{_doc[1:]} (symmetry order n = {_n}).",
             method="vertex_operator", args=(_op, _n), params=(("n", _n),), pattern=_pat)
_add("vertex_face_curvature", "vertex", ("nF",), "vector", "float64", "radians",
     "counter-clockwise",
     "Curvature of the discrete vector-field connection per face.",
     method="vertex_operator", args=("vertex_face_curvature", None), coerce=True)

# -- face-based connection (notes Part I §5–§6) ---------------------------------------------
_add("face_vertex_holonomy", "face_connection", ("nV",), "vector", "float64", "radians",
     "counter-clockwise",
     "Rotation of the implementation's discrete Levi-Civita transport once around the "
     "counter-clockwise face loop of each interior vertex (any branch; compared modulo 2π), "
     "NaN at boundary vertices.", method="face_connection_operator",
     args=("vertex_holonomy", None), coerce=True, allow_nan=True)
for _n in FACE_CONNECTION_SYMMETRIES:
    _add("face_nfield_energy", "face_connection", ("nF", "nF"), "sparse", "complex128",
         "dimensionless", "Hermitian positive semi-definite",
         f"Energy of face n-fields (n = {_n}) in the power representation, in the "
         "implementation's own face frames (the suite supplies the mass diag(|t|), Eq. 7).",
         method="face_connection_operator", args=("nfield_energy", _n), params=(("n", _n),))
for _n in FACE_CONNECTION_SYMMETRIES:
    _add("face_smoothest_indices", "face_connection", ("nV",), "vector", "int64",
         "n × index", "—",
         f"n times the index (n = {_n}) at each vertex of the implementation's smoothest face "
         "n-field (0 at boundary vertices).", method="face_connection_operator",
         args=("smoothest_indices", _n), params=(("n", _n),))
for _n in FACE_CONNECTION_SYMMETRIES:
    _add("face_field_indices", "face_connection", ("nV",), "vector", "int64", "n × index",
         "—",
         f"Indices of a *given* face field (n = {_n}): the method ``face_field_indices(V, F, "
         "field, n)`` → n × index per vertex (field (nF, 3) world vectors, the representative "
         "of an n-RoSy); checks reach it through ``Implementation.field_indices``.",
         method="face_field_indices", args=(_n,), params=(("n", _n),), evaluable=False)

#: name -> Operator, in protocol order; built once.
REGISTRY: dict[str, Operator] = {op.name: op for op in _OPS}
if len(REGISTRY) != len(_OPS):  # pragma: no cover  (a duplicate declaration above)
    raise RuntimeError("duplicate operator name in the registry")
del _OPS

PARTS: tuple[str, ...] = ("scalar", "topology", "face", "dec", "vertex", "face_connection")


def names(part: str | None = None) -> tuple[str, ...]:
    """Every canonical operator name (of ``part`` if given), in protocol order."""
    return tuple(n for n, op in REGISTRY.items() if part is None or op.part == part)


def name(family: str, **params) -> str:
    """The canonical name of ``family`` with ``params``, e.g. ``name("mass_matrix",
    kind="galerkin")`` -> ``"mass_matrix[galerkin]"``; KeyError if not registered."""
    key = _bracket(family, tuple(params.items()))
    if key not in REGISTRY:
        raise KeyError(f"no registered operator {key!r}{suggest(key)}")
    return key


def lookup(operator: str) -> Operator:
    """The record of ``operator``; ValueError naming the nearest registered name."""
    try:
        return REGISTRY[operator]
    except (KeyError, TypeError):
        raise ValueError(f"unknown operator {operator!r}{suggest(str(operator))}") from None


def nearest(operator: str) -> str | None:
    """The registered name closest to ``operator`` (difflib), or None."""
    m = difflib.get_close_matches(operator, list(REGISTRY), n=1, cutoff=0.6)
    return m[0] if m else None


def suggest(operator: str) -> str:
    n = nearest(operator)
    return f"; did you mean {n!r}?" if n else "; see the protocol page (docs/protocol.md)"


def shape(operator: str, nV: int, nF: int, nE: int) -> tuple[int, ...]:
    """Canonical shape of ``operator`` for a mesh of these sizes (``()`` for ints)."""
    return lookup(operator).size(nV, nF, nE)


_ELEMENT = {"nV": "vertex", "nE": "edge", "nF": "face"}


def element(operator: str, axis: int, index: int) -> str:
    """The mesh element behind entry ``index`` along ``axis`` of ``operator``, e.g.
    ``"vertex 12"``, ``"edge 40"`` (canonical edge order), ``"face 7 (component 2)"``."""
    sym = lookup(operator).shape[axis]
    if sym == "3nF":
        return f"face {index // 3} (component {index % 3})"
    return f"{_ELEMENT[sym]} {index}"


def n_edges(F: np.ndarray) -> int:
    F = np.ascontiguousarray(F, dtype=np.int64)
    # Every operator output is validated against it, and the sort below costs ~100x the hash
    # of F; the content is the key, so a recycled or mutated array cannot be mistaken.
    import hashlib

    key = (F.shape, hashlib.blake2b(F.tobytes(), digest_size=16).digest())
    n = _N_EDGES.get(key)
    if n is None:
        n = len(canonical_edges(F))
        if len(_N_EDGES) >= 16:
            _N_EDGES.pop(next(iter(_N_EDGES)))
        _N_EDGES[key] = n
    return n


_N_EDGES: dict[tuple, int] = {}


def validate(op: Operator, value, impl_name: str, nV: int, nF: int, nE: int | None,
             F: np.ndarray | None = None):
    """``value`` in canonical type (CSR, float64/int64 vector, int) or AdapterOutputError."""
    where = f"{impl_name}.{op.name}"
    if op.kind == "int":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise AdapterOutputError(f"{where} returned {type(value).__name__}, expected int")
        return int(value)
    needs_e = "nE" in op.shape
    if needs_e and nE is None:
        nE = n_edges(F)
    want = op.size(nV, nF, nE if nE is not None else -1)
    if op.kind == "vector":
        if op.coerce:
            out = np.asarray(value, dtype=np.float64)
            if out.shape != want:
                raise AdapterOutputError(f"{where} has shape {out.shape}, expected {want}")
            return out
        out = np.asarray(value)
        if out.shape != want or not np.issubdtype(out.dtype, np.integer):
            raise AdapterOutputError(f"{where} must be {want} integers, got shape {out.shape} "
                                     f"dtype {out.dtype}")
        return out.astype(np.int64)
    if not sp.issparse(value):
        raise AdapterOutputError(f"{where} returned {type(value).__name__}, not scipy.sparse")
    if value.shape != want:
        raise AdapterOutputError(f"{where} has shape {value.shape}, expected {want}")
    # Any sparse layout (CSC, COO) is a legitimate library choice and is converted; another
    # dtype is rejected because silently upcasting would hide where the precision went.
    if not profile.accepts(value.dtype, op.dtype):
        raise AdapterOutputError(f"{where} has dtype {value.dtype}, expected {op.dtype}"
                                 f" (precision profile {profile.precision()})")
    return sp.csr_matrix(value, dtype=op.dtype)


def evaluate(impl, operator: str, V: np.ndarray, F: np.ndarray, *, supported=None):
    """Call ``impl`` for ``operator`` on (V, F) as the registry declares, and validate.

    ``supported`` (default ``impl.supports``) decides whether the operator is provided;
    UnsupportedOperator (with the adapter's reason) if not, ValueError for an unknown name
    or one that needs more than (V, F)."""
    op = lookup(operator)
    if not op.evaluable:
        raise ValueError(f"{operator} needs more input than (V, F); use "
                         "Implementation.field_indices")
    ok = supported(operator) if supported is not None else impl.supports(operator)
    if not ok:
        reason = getattr(impl, "reason_unsupported", None)
        raise UnsupportedOperator(impl.name, operator, reason(operator) if reason else
                                  f"{impl.name} does not provide {operator}")
    method = getattr(impl, op.method, None)
    if method is None:
        raise UnsupportedOperator(impl.name, operator, f"{impl.name} has no method "
                                  f"{op.method}() for {operator}")
    value = method(V, F, *op.args)
    return validate(op, value, impl.name, V.shape[0], F.shape[0], None, F)


def check_provides(provides, where: str) -> None:
    """Raise :class:`~verification.errors.UnknownOperatorName` for the first name in
    ``provides`` that is not registered, naming the nearest valid one."""
    from ..errors import UnknownOperatorName

    for op in sorted(provides):
        if op not in REGISTRY:
            raise UnknownOperatorName(f"{where} declares unknown operator {op!r} in "
                                      f"'provides'{suggest(op)}")


__all__ = ["CAPABILITIES", "FACE_CONNECTION_SYMMETRIES", "MASS_KINDS", "Operator", "PARTS",
           "REGISTRY", "STAR_KINDS", "VERTEX_SYMMETRIES", "check_provides", "evaluate",
           "lookup", "name", "names", "nearest", "shape", "validate"]
