# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 02 · Edge-based vector fields (discrete 1-forms)
#
# Part II of the notes stores a tangent field as **one number per edge**: its
# line integral along the edge, oriented from the lower to the higher vertex
# index. No frame is needed, and the numbers are measurements, so they do not
# depend on how the plane of a face is parametrized. This chapter builds the
# machinery behind that idea step by step, each step next to the code in
# `refimpl.edge` that implements it and the test that checks it:
#
# 1. the de Rham map (sampling by integration) and Whitney interpolation
#    (Eq. 16), whose 1-form basis we derive in sympy together with its
#    Galerkin mass matrix, emitted to `refimpl/_generated/whitney.py`;
# 2. `d`, `⋆`, `δ` and the 1-form Hodge Laplacian (Eq. 17 and its row, Eq. 18);
# 3. the Hodge decomposition (Eq. 19), harmonic bases of dimension 2g on closed
#    surfaces and 2g + b − 1 with either boundary condition;
# 4. the design method of Fisher et al. 2007 (§4, Eq. 20 and the Z1–Z3 vector
#    constraints), with boundary conditions and re-solves that reuse the
#    factorization;
# 5. what we measured: identities, rates, spectra, speed.
#
# `tools/regen.py` runs this file with `REFIMPL_CODEGEN_ONLY=1`; then only the
# derivation and the emitter run and every picture and table is skipped.

# %%
import sympy as sp

from refimpl.codegen import emit

CHAPTER = "chapters/02_edge_based.py"
DEMO = not emit.codegen_only()

if DEMO:
    import time
    from pathlib import Path

    import numpy as np

    import refimpl
    from refimpl import TriMesh, families
    from refimpl import edge as E

    np.set_printoptions(precision=4, suppress=True)
    here = globals().get("__file__")
    SHARED = (Path(here).resolve().parents[2] / "shared" / "meshes") if here else None

# %% [markdown]
# ## 1. Sampling: the de Rham map
#
# A 0-form is sampled at vertices, a 1-form by its integral along each edge and
# a 2-form by its integral over each face. For an ambient field `u`, the edge
# value of the canonical edge `(i, j)` is `c_ij = ∫₀¹ u(p_i + s p_ij) · p_ij ds`
# with `p_ij = p_j − p_i` (Notations). The notes evaluate it with one midpoint
# sample; `refimpl.edge.de_rham(mesh, u, points=n)` uses an n-point Gauss rule
# (exact for polynomial fields of degree 2n − 1 along the edge), and 2-forms
# use triangle rules of degree 1, 2 or 4. Reversing an edge flips the sign of
# its value; no frame enters.
#
# ## 2. Reconstruction: Whitney forms, derived
#
# Inside a triangle with barycentric coordinates `α_0, α_1, α_2` the Whitney
# 1-form of the local edge from corner a to corner b is
# `W_ab = α_a ∇α_b − α_b ∇α_a`. We work in the parameter chart of chapter 00
# (`x = p0 + s a + t b`, metric `G`), where `∇α_i · ∇α_j = g_iᵀ G⁻¹ g_j`, and
# check three facts before printing anything:
#
# * its line integral is 1 along its own edge and 0 along the two others (the
#   interpolation property quoted after Eq. 16);
# * summing the three basis fields with the edge values reproduces Eq. 16
#   term by term (with `∇α_i = p_jk^⊥ / 2|t|`);
# * the Galerkin mass `∫_t W_k · W_l dA`, evaluated on the edge values of a
#   constant field `u` (for which Whitney interpolation is exact), gives
#   `|t| |u|²`.

# %%
s, t = sp.symbols("s t", real=True)
g00, g01, g11 = sp.symbols("g00 g01 g11", positive=True)
Gm = sp.Matrix([[g00, g01], [g01, g11]])
detG = Gm.det()
Ginv = Gm.adjugate() / detG
alpha = [1 - s - t, s, t]
grad_ref = [sp.Matrix([sp.diff(a_, s), sp.diff(a_, t)]) for a_ in alpha]  # parameter gradients
corners_ref = [sp.Matrix([0, 0]), sp.Matrix([1, 0]), sp.Matrix([0, 1])]
NEXT, PREV = (1, 2, 0), (2, 0, 1)


def integrate_reference(f):
    return sp.integrate(sp.integrate(f, (t, 0, 1 - s)), (s, 0, 1))


def whitney_param(k):
    """Parameter-space covector of the Whitney form of local edge k (corner k+1 -> k+2):
    its contraction with a parameter displacement v is W_k(v)."""
    a_, b_ = NEXT[k], PREV[k]
    return alpha[a_] * grad_ref[b_] - alpha[b_] * grad_ref[a_]


# Interpolation property: integrate W_k along local edge m (straight segment, parameter λ).
lam = sp.symbols("lambda", real=True)
for k in range(3):
    for m in range(3):
        start, end = corners_ref[NEXT[m]], corners_ref[PREV[m]]
        point = start + lam * (end - start)
        w = whitney_param(k).subs({s: point[0], t: point[1]})
        value = sp.integrate((w.T * (end - start))[0], (lam, 0, 1))
        assert sp.simplify(value - (1 if k == m else 0)) == 0

# Galerkin mass in the chart: ∫ W_k · W_l dA with the metric inverse and √det G dA.
root = sp.sqrt(detG)
MW_param = sp.Matrix(3, 3, lambda k, l_: sp.simplify(
    root * integrate_reference((whitney_param(k).T * Ginv * whitney_param(l_))[0])))

# Exactness on constant fields: a constant covector with parameter components (w0, w1) has
# local edge values c_k = w · (corner_{k+2} - corner_{k+1}); cᵀ M c must equal |t| |w|²_G.
w0, w1 = sp.symbols("w0 w1", real=True)
wv = sp.Matrix([w0, w1])
c_const = sp.Matrix([(wv.T * (corners_ref[PREV[k]] - corners_ref[NEXT[k]]))[0] for k in range(3)])
assert sp.simplify((c_const.T * MW_param * c_const)[0] - root / 2 * (wv.T * Ginv * wv)[0]) == 0
MW_param

# %% [markdown]
# The entries are quadratic in the metric over `√det G`. To print them in
# coordinates we use the same edge vectors as chapter 00 (`e_k = p_{k+2} −
# p_{k+1}`, `e1 × e2` = twice the area times the normal): the hat gradients
# are `∇α_i = n × e_i / (2|t|)`, so `∇α_i · ∇α_j = e_i · e_j / (4|t|²)`, and
# `∫_t α_a α_b dA = |t|(1 + δ_ab)/12`. Expanding `W_k · W_l` with these gives
# the emitted mass; we check it against `MW_param` at the metric of the
# coordinates (the dot products of `a = e2`, `b = −e1`).

# %%
E = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"e{k}_{'xyz'[c]}", real=True))
ev = [E[k, :].T for k in range(3)]
Psym = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"p{k}_{'xyz'[c]}", real=True))
pv = [Psym[k, :].T for k in range(3)]
edge_defs = tuple((E[k, c], (pv[PREV[k]] - pv[NEXT[k]])[c]) for k in range(3) for c in range(3))
n2 = ev[1].cross(ev[2])
dbl_area = sp.sqrt(n2.dot(n2))  # 2|t|
area_t = dbl_area / 2


def grad_dot(i, j):
    return ev[i].dot(ev[j]) / dbl_area**2  # = e_i·e_j / (4|t|²)


def mass_alpha(i, j):
    return area_t * (2 if i == j else 1) / 12


def whitney_mass_entry(k, l_):
    a_, b_ = NEXT[k], PREV[k]
    c_, d_ = NEXT[l_], PREV[l_]
    return (mass_alpha(a_, c_) * grad_dot(b_, d_) - mass_alpha(a_, d_) * grad_dot(b_, c_)
            - mass_alpha(b_, c_) * grad_dot(a_, d_) + mass_alpha(b_, d_) * grad_dot(a_, c_))


MW_emit = sp.Matrix(3, 3, lambda k, l_: sp.factor(whitney_mass_entry(k, l_)))

# The coordinate form equals the chart integral: substitute G = [[a·a, a·b], [a·b, b·b]]
# with a = p1 - p0 = e2 and b = p2 - p0 = -e1 (positive-definite Gram matrix).
to_metric = {g00: ev[2].dot(ev[2]), g01: -ev[2].dot(ev[1]), g11: ev[1].dot(ev[1])}
e0_rel = {E[0, c]: -(E[1, c] + E[2, c]) for c in range(3)}  # e0 + e1 + e2 = 0
for k in range(3):
    for l_ in range(3):
        lhs = MW_emit[k, l_].subs(e0_rel)
        rhs = MW_param[k, l_].subs(to_metric)
        # compare squares of the √-free parts: both are (polynomial) / (2|t|)
        diff = sp.simplify(sp.expand((lhs - rhs) * dbl_area.subs(e0_rel)))
        assert diff == 0, (k, l_, diff)

# Basis values at barycentric coordinates B (the vector field W_k at that point).
Bsym = sp.Matrix(1, 3, lambda _, k: sp.Symbol(f"b{k}", real=True))
grad_xyz = [n2.cross(ev[i]) / n2.dot(n2) for i in range(3)]  # n × e_i / (2|t|)
W_emit = sp.Matrix(3, 3, lambda k, c: (Bsym[NEXT[k]] * grad_xyz[PREV[k]][c]
                                       - Bsym[PREV[k]] * grad_xyz[NEXT[k]][c]))

# Eq. 16 as printed (corners i, j, k = 0, 1, 2; c_ij on local edge 2, c_jk on 0, c_ki on 1),
# with p^⊥ = n × p: the same field as Σ_k c_k W_k.
cij, cjk, cki = sp.symbols("c_ij c_jk c_ki", real=True)
perp = [n2.cross(ev[k]) / dbl_area for k in range(3)]  # unit-normal rotation of e_k
b0, b1, b2 = Bsym
eq16 = ((cki * b2 - cij * b1) * perp[0] + (cij * b0 - cjk * b2) * perp[1]
        + (cjk * b1 - cki * b0) * perp[2]) / dbl_area
ours = cjk * W_emit[0, :].T + cki * W_emit[1, :].T + cij * W_emit[2, :].T
assert sp.simplify(eq16 - ours) == sp.zeros(3, 1)
DERIVED = {"whitney_mass": MW_emit, "whitney_basis": W_emit}

# %% [markdown]
# ## 3. Emitting the kernels
#
# Two kernels, both vectorized over faces; the assembly in
# `refimpl/edge/whitney.py` multiplies by the face-edge signs to go from local
# (face-walk) to global (canonical) edge orientation.

# %%
corners = emit.ArrayInput(
    "P", Psym, "Corner positions, P[t, k] = V[F[t, k]], corners counter-clockwise\n"
    "seen from outside. Length units.")
bary = emit.ArrayInput(
    "B", sp.Array([b0, b1, b2]),
    "Barycentric coordinates of the evaluation point, B[..., k] belongs to\n"
    "corner k (they should sum to 1).")
KERNELS = [
    emit.Kernel(
        "whitney_mass", MW_emit, (corners,),
        "Element Galerkin mass of the Whitney 1-forms, M[t, k, l] = ∫_t W_k · W_l dA,\n"
        "W_k = α_{k+1} ∇α_{k+2} − α_{k+2} ∇α_{k+1} for local edge k oriented from\n"
        "corner k+1 to corner k+2 (notes Part II §2, Eq. 16). Dimensionless;\n"
        "symmetric positive definite.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "whitney_basis", W_emit, (bary, corners),
        "Whitney 1-form basis fields at barycentric point B: W[t, k] (world vector\n"
        "in the plane of t, units 1/length) for local edge k oriented from corner\n"
        "k+1 to corner k+2. Σ_k c_k W[t, k] is Eq. 16; ∫ along edge m of W_k is δ_km.",
        intermediates=edge_defs,
    ),
]

result = emit.publish(
    "whitney",
    KERNELS,
    chapter=CHAPTER,
    cell="3. Emitting the kernels",
    doc="Whitney 1-form kernels on triangles: the basis fields of Eq. 16 and their Galerkin\n"
    "mass matrix. Derived in chapters/02_edge_based.py §2.",
)
print(("wrote " if result.written else "checked ") + str(result.path),
      "" if result.written else f"(up to date: {result.up_to_date})")
