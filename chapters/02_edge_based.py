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
# 2. $d$, `⋆`, $\delta$ and the 1-form Hodge Laplacian (Eq. 17 and its row, Eq. 18);
# 3. the Hodge decomposition (Eq. 19), harmonic bases of dimension 2g on closed
#    surfaces and 2g + b − 1 with either boundary condition;
# 4. the design method of Fisher et al. 2007 (§4, Eq. 20 and the Z1–Z3 vector
#    constraints), with boundary conditions and re-solves that reuse the
#    factorization;
# 5. what we measured: identities, rates, spectra, speed.
#
# `tools/regen.py` runs this file with `REFIMPL_CODEGEN_ONLY=1`; then only the
# derivation and the emitter run and every picture and table is skipped.

# %% [markdown]
# **Learning goals.** Discrete 1-forms: the de Rham map, Whitney interpolation derived, d,
# ⋆, δ and the Hodge Laplacian, the Hodge decomposition on a genus-2 surface, rates, and
# the design of Fisher et al. 2007.
#
# **Prerequisites.** Chapter 00 · Conventions; exterior calculus at the level of notes
# Part II §1–3.
#
# **Time.** Reading about 40 minutes (2831 words of prose at 120 words a minute and 488 lines
# of code at 30 a minute); running it takes about 29 s without the mesh corpus and 72 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** E11 The exterior derivatives d0 and d1 (6 points, §5); E12 The Hodge
# stars ⋆0, ⋆1, ⋆2 (8 points, §5). About 45 minutes each; list and hints in
# `docs/exercises.md`, grading with `python -m verification grade`.

# %%
import sympy as sp

from refimpl.codegen import emit

CHAPTER = "chapters/02_edge_based.py"
DEMO = not emit.codegen_only()

if DEMO:
    import time
    from pathlib import Path

    import numpy as np
    import scipy.sparse as sps

    import refimpl
    from refimpl import TriMesh, families
    from refimpl import edge as E

    np.set_printoptions(precision=4, suppress=True)
    from refimpl.corpus import folder, have

    SHARED = folder()  # the mesh corpus, wherever refimpl.corpus finds each file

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
# ($x = p0 + s a + t b$, metric $G$), where `∇α_i · ∇α_j = g_iᵀ G⁻¹ g_j`, and
# check three facts before printing anything:
#
# * its line integral is 1 along its own edge and 0 along the two others (the
#   interpolation property quoted after Eq. 16);
# * summing the three basis fields with the edge values reproduces Eq. 16
#   term by term (with `∇α_i = p_jk^⊥ / 2|t|`);
# * the Galerkin mass `∫_t W_k · W_l dA`, evaluated on the edge values of a
#   constant field `u` (for which Whitney interpolation is exact), gives
#   $|t| |u|^2$.
#
# ```eq 16
# tex: \mathbf{u}(\alpha_i, \alpha_j, \alpha_k) = \left( (c_{ki}\alpha_k - c_{ij}\alpha_j)\, \mathbf{p}_{jk}^{\perp} + (c_{ij}\alpha_i - c_{jk}\alpha_k)\, \mathbf{p}_{ki}^{\perp} + (c_{jk}\alpha_j - c_{ki}\alpha_i)\, \mathbf{p}_{ij}^{\perp} \right) / 2|t_{ijk}| = \sum_{ab} c_{ab} \left(\alpha_a \nabla\alpha_b - \alpha_b \nabla\alpha_a\right)
# code: refimpl.edge.whitney.whitney, refimpl.edge.whitney_basis, refimpl.edge.whitney_mass_matrix, refimpl._generated.whitney.whitney_basis, refimpl.edge.de_rham, refimpl.edge.whitney_texture
# test: tests/test_edge_dec.py::test_whitney_interpolation_property, tests/test_edge_dec.py::test_whitney_reproduces_the_killing_field, tests/test_edge_dec.py::test_whitney_mass_exact_on_constant_fields_and_circumcentric_star, tests/test_edge_dec.py::test_whitney_texture_variant_matches_pushforward, tests/test_edge_convergence.py::test_de_rham_whitney_first_order_in_l2, tests/test_edge_codegen.py::test_kernel_equals_derived_expression
# cell: next
# note: Whitney interpolation of the edge values c; the texture-domain variant carries the 1-form, not the pushed-forward vector (errata E11)
# ```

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
# coordinates (the dot products of $a = e2$, $b = -e1$).

# %%
Esym = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"e{k}_{'xyz'[c]}", real=True))
ev = [Esym[k, :].T for k in range(3)]
Psym = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"p{k}_{'xyz'[c]}", real=True))
pv = [Psym[k, :].T for k in range(3)]
edge_defs = tuple((Esym[k, c], (pv[PREV[k]] - pv[NEXT[k]])[c]) for k in range(3) for c in range(3))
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
e0_rel = {Esym[0, c]: -(Esym[1, c] + Esym[2, c]) for c in range(3)}  # e0 + e1 + e2 = 0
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
print(("wrote " + str(result.path)) if result.written else ("checked refimpl/_generated/" + result.path.name),
      "" if result.written else f"(up to date: {result.up_to_date})")

# %% [markdown]
# ## 4. Whitney forms at work
#
# `refimpl.edge.whitney(mesh, c, face, barycentric)` evaluates Eq. 16 at any
# point; `whitney_basis` gives the three basis fields of a face, already
# multiplied by the face-edge signs so that they refer to the canonically
# oriented edges. Below, as in the notes' Fig. 5, one basis function of each
# degree on a small flat disk: the hat function of a vertex (a 0-form is
# interpolated piecewise linearly), the basis field of one interior edge on its
# two faces (its support), and the constant $1/|t|$ of one face (a 2-form is
# a density, constant per face). Along the edge the tangential component of the
# 1-form basis is constant, $1/|e|$, from both sides; across the edge its normal
# component jumps, which is the discontinuity the notes mention after Eq. 16.
#
# ```fig 5
# note: the Whitney bases of a small disk: the hat function of a vertex (0-form), the basis field of one interior edge on its two faces (1-form), the constant 1/|t| of one face (2-form)
# image: 02_whitney_bases.png
# ```

# %%
if DEMO:
    import matplotlib.pyplot as plt

    from refimpl import plotting

    disk = families.flat_disk(4)
    e_star = int(np.argmin(np.linalg.norm(disk.V[disk.edges].mean(axis=1), axis=1)))
    support = disk.edge_faces[e_star]
    c_basis = np.zeros(disk.n_edges)
    c_basis[e_star] = 1.0

    def whitney_bases_figure(m, e, name):
        """Fig. 5: the hat function of a vertex of e, the 1-form basis field of e, the 2-form of a face."""
        import matplotlib.tri as mtri

        tri = mtri.Triangulation(m.V[:, 0], m.V[:, 1], m.F)
        v = int(m.edges[e, 0])
        hat = (np.arange(m.n_vertices) == v).astype(float)
        fig, axes = plt.subplots(1, 3, figsize=(11, 3.9), dpi=100)
        for ax in axes:
            ax.triplot(tri, color="0.75", linewidth=0.5)
            ax.set_aspect("equal")
            ax.axis("off")
        tp = axes[0].tripcolor(tri, hat, shading="gouraud", cmap="Oranges", vmin=0, vmax=1)
        axes[0].plot(*m.V[v, :2], "o", color="k", markersize=4)
        fig.colorbar(tp, ax=axes[0], fraction=0.04, pad=0.02, label="φ_i")
        axes[0].set_title("0-form: hat function φ_i of vertex i", fontsize=10)
        # the 1-form basis, sampled on a barycentric lattice of its two faces
        lat = np.array([(i, j, 6 - i - j) for i in range(7) for j in range(7 - i)], float) / 6
        lat = lat[(lat > 0.02).all(axis=1)]
        fs = np.repeat(m.edge_faces[e], len(lat))
        Bq = np.tile(lat, (2, 1))
        X = np.einsum("nk,nkc->nc", Bq, m.V[m.F[fs]])
        U = E.whitney(m, c_basis, fs, Bq)
        axes[1].tripcolor(mtri.Triangulation(m.V[:, 0], m.V[:, 1], m.F[m.edge_faces[e]]),
                          np.ones(2), cmap="Greys", vmin=0, vmax=8, alpha=0.6)
        axes[1].quiver(X[:, 0], X[:, 1], U[:, 0], U[:, 1], color="crimson", angles="xy", scale_units="xy",
                       scale=np.linalg.norm(U, axis=1).max() / (0.3 * m.mean_edge_length), width=0.006)
        axes[1].plot(*m.V[m.edges[e]][:, :2].T, color="royalblue", linewidth=2.5)
        axes[1].set_title("1-form: Whitney basis field of edge e_ij", fontsize=10)
        f = int(m.edge_faces[e, 0])
        const = (np.arange(m.n_faces) == f) / m.face_areas[f]
        tc = axes[2].tripcolor(tri, facecolors=const, cmap="Greens", vmin=0)
        fig.colorbar(tc, ax=axes[2], fraction=0.04, pad=0.02, label="1/|t| on t")
        axes[2].set_title("2-form: constant 1/|t| on one face t", fontsize=10)
        mid = m.V[m.edges[e]].mean(axis=0)
        for ax in axes:   # the supports are a few faces: show the neighbourhood of e
            ax.set_xlim(mid[0] - 3 * m.mean_edge_length, mid[0] + 3 * m.mean_edge_length)
            ax.set_ylim(mid[1] - 3 * m.mean_edge_length, mid[1] + 3 * m.mean_edge_length)
        fig.tight_layout()
        fig.savefig(plotting.figures_dir() / name)
        plt.close(fig)

    whitney_bases_figure(disk, e_star, "02_whitney_bases.png")

# %% [markdown]
# What the middle panel shows, measured: across $e_{ij}$ the basis field is tangentially
# continuous (its tangential component integrates to 1 along the edge, from either face) and
# its normal component jumps: Whitney 1-forms are $H(\mathrm{curl})$-conforming, not $H^1$.

# %%
if DEMO:
    t = disk.edge_vectors[e_star] / disk.edge_lengths[e_star]
    mid_b = []  # the point at a quarter of the edge, seen from each of its two faces
    i0, j0 = disk.edges[e_star]
    for f in support:
        b = np.zeros(3)
        b[list(disk.F[f]).index(i0)], b[list(disk.F[f]).index(j0)] = 0.75, 0.25
        mid_b.append(E.whitney(disk, c_basis, np.array([f]), b[None])[0])
    n_in = np.cross([0, 0, 1.0], t)
    tang_e = [float(u @ t) * disk.edge_lengths[e_star] for u in mid_b]
    norm_e = [float(u @ n_in) for u in mid_b]
    print("tangential components at a quarter of the edge, from both faces:",
          np.round(tang_e, 12), "(× |e|)\nnormal components:", np.round(norm_e, 4))
    assert np.allclose(tang_e, 1.0, atol=1e-12)                  # conforming: ∫_e of the basis is 1
    assert abs(norm_e[0] - norm_e[1]) > 0.1 * abs(norm_e[0])      # but the normal part jumps

# %% [markdown]
# ## 5. d, ⋆, δ and the Hodge Laplacian (Eq. 17, 18)
#
# `d0` and `d1` are the signed incidence matrices of chapter 00. The diagonal
# stars are ratios of dual to primal measures; refimpl offers the circumcentric
# ones of the notes, a barycentric variant (always positive) and the Whitney
# Galerkin mass for ⋆1. The codifferentials are the ⋆-adjoints of d,
# `δ1 = ⋆0⁻¹ d0ᵀ ⋆1`, `δ2 = ⋆1⁻¹ d1ᵀ ⋆2`, and with these signs **δ1 is minus the
# divergence** (erratum E12; §4.2 of the notes silently uses this sign when it
# calls positive `s_v` sinks). $M = d1^\top  \star 2 d1 + \star 1 d0 \star 0^{-1} d0^\top  \star 1$ (Eq. 17)
# is the weak form: `cᵀ M c` is the squared curl plus squared divergence, and
# the spectrum of the Hodge Laplacian is that of the pencil `(M, ⋆1)`.
#
# ```eq 17
# tex: E(c_e, c_e) = c_e^\top M c_e, \quad M = d_1^\top \star_2 d_1 + \star_1 d_0 \star_0^{-1} d_0^\top \star_1
# code: refimpl.edge.hodge_laplacian_1, refimpl.edge.d0, refimpl.edge.d1, refimpl.edge.star0, refimpl.edge.star1, refimpl.edge.star2, refimpl.edge.delta1, refimpl.edge.delta2
# check: edge.d1_d0_zero, edge.codifferential_laplacian, convergence.hodge_spectrum, edge.star_closed_form
# test: tests/test_edge_dec.py::test_hodge_laplacian_structure, tests/test_edge_dec.py::test_adjointness, tests/test_edge_dec.py::test_delta1_d0_is_star0_inverse_cotan_laplacian, tests/test_edge_dec.py::test_d1_d0_is_exactly_zero, tests/test_edge_convergence.py::test_hodge_laplacian_spectrum_on_icospheres
# note: M is the weak operator; the Hodge Laplacian is its pencil with star1 (errata E13); delta1 is minus the divergence (errata E12)
# ```
#
# The identities, computed now on an irregular Delaunay sphere (relative to
# the scale of each computation):

# %%
if DEMO:
    bump = families.delaunay_sphere(2000, seed=2)  # irregular, Delaunay (⋆1 > 0)
    rng = np.random.default_rng(1)
    f, c, b = (rng.normal(size=n) for n in (bump.n_vertices, bump.n_edges, bump.n_faces))
    # solution of exercises E11, E12: d0, d1, star0, star1, star2 (removed in the student notebook)
    ### BEGIN SOLUTION
    D0, D1, S0, S1, S2 = E.d0(bump), E.d1(bump), E.star0(bump), E.star1(bump), E.star2(bump)
    ### END SOLUTION
    L = refimpl.cotan_laplacian(bump)
    Linv0 = sps.diags(1.0 / S0.diagonal()) @ L
    rows = [
        ("d1 d0 = 0", abs(D1 @ D0).max()),
        ("<d0 f, c>_⋆1 = <f, δ1 c>_⋆0",
         abs((D0 @ f) @ (S1 @ c) - f @ (S0 @ (E.delta1(bump) @ c))) / (np.abs(D0 @ f) @ np.abs(S1 @ c))),
        ("<d1 c, b>_⋆2 = <c, δ2 b>_⋆1",
         abs((D1 @ c) @ (S2 @ b) - c @ (S1 @ (E.delta2(bump) @ b))) / (np.abs(D1 @ c) @ np.abs(S2 @ b))),
        ("δ1 d0 = ⋆0⁻¹ L", abs(E.delta1(bump) @ D0 - Linv0).max() / abs(Linv0).max()),
    ]
    M = E.hodge_laplacian_1(bump)
    rows.append(("M = Mᵀ", abs(M - M.T).max() / abs(M).max()))
    for name, val in rows:
        print(f"  {name:32s} {val:.1e}")
        assert val < 1e-12, name
    ico = families.icosphere(4)
    Mi = E.hodge_laplacian_1(ico)
    print("nonzeros per row of M (Eq. 18): icosphere(4)", round(Mi.nnz / Mi.shape[0], 3),
          " irregular Delaunay sphere", round(M.nnz / M.shape[0], 3))
    # the stencil of Fig. 6: e and the other edges at v_i and v_j, 11 when both have valence 6
    assert 10.9 < Mi.nnz / Mi.shape[0] <= 11

# %% [markdown]
# **Eq. 18 (erratum E10).** Written out for the edge `e_ij` with the face
# `t_ijk` on its left and `t_ijl` on its right, the row of M has the second
# face term with a **plus** sign (both faces contribute $+1/|t|$ to the
# diagonal: the curl energy is a sum of squares), and the divergence bracket
# with the **opposite** sign to the printed one when the sums run over edges
# oriented away from `v_j` and `v_i`: `⋆1_e (Σ_k ⋆1_ik c_ik / |v_i*| −
# Σ_l ⋆1_jl c_jl / |v_j*|)`. `tests/test_edge_dec.py::
# test_eq18_row_as_printed_vs_corrected` evaluates both forms against `M c`.
#
# ```eq 18
# tex: (M c)_{e_{ij}} = \frac{c_{ij} + c_{jk} + c_{ki}}{|t_{ijk}|} + \frac{c_{ij} + c_{jl} + c_{li}}{|t_{ijl}|} + \star_{1,ij} \left( \sum_{k} \frac{\star_{1,ik}\, c_{ik}}{|v_i^*|} - \sum_{l} \frac{\star_{1,jl}\, c_{jl}}{|v_j^*|} \right)
# code: refimpl.edge.hodge_laplacian_1
# test: tests/test_edge_dec.py::test_eq18_row_as_printed_vs_corrected, tests/test_edge_dec.py::test_hodge_laplacian_structure
# note: corrected row (errata E10): the second face term has a plus sign and the divergence bracket the opposite sign to the print, sums over edges oriented away from the vertex; star1 written for |e*|/|e|
# ```

# %% [markdown]
# ### The stencil of Eq. 18 (the notes' Fig. 6)
#
# Which coefficients one row of $M$ touches, read off the assembled matrix
# rather than from the formula: the curl part $d_1^\top \star_2 d_1$ couples
# $e_{ij}$ to the edges of its two triangles, the divergence part
# $\star_1 d_0 \star_0^{-1} d_0^\top \star_1$ to every edge that shares $v_i$
# or $v_j$ with it. The cell asserts that the nonzeros of the row are exactly
# that union, and draws the three pieces.
#
# ```fig 6
# note: the nonzeros of the row of M (Eq. 18) of an interior edge of a flat disk: the two triangles' edges (curl part), the edges at v_i and at v_j (divergence part)
# image: 02_fig6_stencil.png
# ```

# %%
if DEMO:
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    from refimpl import plotting

    def stencil(m, e):
        """The row of M for edge e, split as in Fig. 6: (triangle edges, edges at v_i, edges at v_j)."""
        vi, vj = m.edges[e]
        tri_e = np.unique(m.face_edges[m.edge_faces[e]])
        at_i = np.flatnonzero((m.edges == vi).any(axis=1))
        at_j = np.flatnonzero((m.edges == vj).any(axis=1))
        return tri_e, at_i, at_j

    disk6 = families.flat_disk(4)
    inner = ~disk6.is_boundary_vertex[disk6.edges].any(axis=1)
    e6 = int(np.flatnonzero(inner)[np.argmin(np.linalg.norm(disk6.V[disk6.edges[inner]].mean(axis=1), axis=1))])
    row = E.hodge_laplacian_1(disk6).tocsr()[e6]
    nz = set(row.indices[np.abs(row.data) > 1e-12 * np.abs(row.data).max()].tolist())
    tri_e, at_i, at_j = stencil(disk6, e6)
    assert nz == set(tri_e) | set(at_i) | set(at_j)      # nothing else, nothing missing
    print(f"row of edge {e6}: {len(nz)} nonzeros = {len(tri_e)} triangle edges ∪ {len(at_i)} edges at v_i"
          f" ∪ {len(at_j)} edges at v_j")

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8), dpi=100)
    tri = mtri.Triangulation(disk6.V[:, 0], disk6.V[:, 1], disk6.F)
    vi, vj = disk6.edges[e6]
    mid6 = disk6.V[[vi, vj]].mean(axis=0)
    for ax, sel, title in zip(axes, (tri_e, at_i, at_j),
                              ("curl part: the two triangles of $e_{ij}$", "divergence part: edges at $v_i$",
                               "divergence part: edges at $v_j$")):
        ax.triplot(tri, color="0.8", linewidth=0.6)
        if sel is tri_e:
            ax.tripcolor(mtri.Triangulation(disk6.V[:, 0], disk6.V[:, 1], disk6.F[disk6.edge_faces[e6]]),
                         np.ones(2), cmap="Oranges", vmin=0, vmax=4, alpha=0.7)
        for k in sel:
            ax.plot(*disk6.V[disk6.edges[k]][:, :2].T, color="#d95f02", linewidth=2.2)
        ax.plot(*disk6.V[[vi, vj]][:, :2].T, color="royalblue", linewidth=3.5)
        ax.annotate("$v_i$", disk6.V[vi, :2], xytext=(-14, -12), textcoords="offset points")
        ax.annotate("$v_j$", disk6.V[vj, :2], xytext=(6, 4), textcoords="offset points")
        ax.set_xlim(mid6[0] - 3 * disk6.mean_edge_length, mid6[0] + 3 * disk6.mean_edge_length)
        ax.set_ylim(mid6[1] - 2.6 * disk6.mean_edge_length, mid6[1] + 2.6 * disk6.mean_edge_length)
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(plotting.figures_dir() / "02_fig6_stencil.png")
    plt.close(fig)

# %% [markdown]
# ## 6. Hodge decomposition (Eq. 19) on a genus-2 surface
#
# `hodge_decomposition(mesh, c)` solves two Poisson problems, `L α = d0ᵀ ⋆1 c`
# (vertices) and `(d1 ⋆1⁻¹ d1ᵀ) γ = d1 c` (faces, `β = ⋆2⁻¹ γ`), pinning one
# unknown per singular component and projecting the potentials to zero mean;
# the harmonic part is what remains. `harmonic_basis` builds 2g closed,
# non-exact generators by tree–cotree and removes their exact part; with a
# boundary it does the same in the absolute (tangential) or relative (normal)
# complex, giving 2g + b − 1 in both cases. The circumcentric ⋆1 must be
# positive to be an inner product: on `eight.off` it is, on `3holes.off` it is
# not (the barycentric star works there).
#
# ```eq 19
# tex: c_e = d_0 c_v + \delta_2 c_t + h, \quad d_1 h = 0, \quad \delta_1 h = 0
# code: refimpl.edge.hodge_decomposition, refimpl.edge.harmonic_basis, refimpl.edge.harmonic_dimension, refimpl.edge.cohomology_generators
# check: edge.harmonic_dimension
# test: tests/test_edge_hodge.py::test_decomposition_genus2, tests/test_edge_hodge.py::test_decomposition_torus_and_potentials, tests/test_edge_hodge.py::test_decomposition_annulus_both_conditions, tests/test_edge_hodge.py::test_families_closed_dimensions, tests/test_edge_hodge.py::test_sphere_has_no_harmonic_part
# note: two Poisson solves (vertices for alpha, faces for beta), the harmonic part h is the remainder: 2g closed, 2g + b - 1 with a tangential or normal boundary
# ```

# %%
if DEMO and have('eight.off', section='§6 Hodge decomposition on eight.off'):
    eight = TriMesh.from_file(SHARED / "eight.off")
    print(eight, " ⋆1 > 0:", bool((E.star1(eight).diagonal() > 0).all()))
    cen = eight.V[eight.F].mean(axis=1)
    field = lambda X: np.stack([np.sin(3 * X[:, 1]), np.cos(2 * X[:, 0]) * X[:, 2],  # noqa: E731
                                X[:, 0] * X[:, 1]], 1)
    c8 = E.de_rham(eight, field, points=2)
    dec8 = E.hodge_decomposition(eight, c8)
    s1e = E.star1(eight).diagonal()
    nrm = lambda x: float(np.sqrt(x @ (s1e * x)))  # noqa: E731
    print("harmonic dimension:", E.harmonic_basis(eight).shape[1], "(2g = 4)")
    print("‖exact‖, ‖coexact‖, ‖harmonic‖ / ‖c‖:",
          [round(nrm(x) / nrm(c8), 4) for x in (dec8.exact, dec8.coexact, dec8.harmonic)])
    print("cross inner products / ‖c‖²:",
          [f"{(x @ (s1e * y)) / nrm(c8) ** 2:.1e}" for x, y in
           ((dec8.exact, dec8.coexact), (dec8.exact, dec8.harmonic), (dec8.coexact, dec8.harmonic))])
    print("curl of exact, div of coexact, both of harmonic:",
          f"{abs(E.d1(eight) @ dec8.exact).max():.1e} {abs(E.delta1(eight) @ dec8.coexact).max():.1e}",
          f"{abs(E.d1(eight) @ dec8.harmonic).max():.1e} {abs(E.delta1(eight) @ dec8.harmonic).max():.1e}")
    assert (E.star1(eight).diagonal() > 0).all() and E.harmonic_basis(eight).shape[1] == 2 * eight.genus
    assert all(abs(x @ (s1e * y)) < 1e-12 * nrm(c8) ** 2 for x, y in
               ((dec8.exact, dec8.coexact), (dec8.exact, dec8.harmonic), (dec8.coexact, dec8.harmonic)))
    sc_d, sc_c = abs(E.d1(eight) @ c8).max(), abs(E.delta1(eight) @ c8).max()
    assert abs(E.d1(eight) @ dec8.exact).max() < 1e-10 * sc_d and abs(E.d1(eight) @ dec8.harmonic).max() < 1e-10 * sc_d
    assert max(abs(E.delta1(eight) @ x).max() for x in (dec8.coexact, dec8.harmonic)) < 1e-10 * sc_c

# %%
if DEMO:
    from refimpl import face

    def vertex_field(m, c):
        """Whitney field averaged at vertices (for drawing only), tangent to the vertex normal."""
        acc = np.zeros((m.n_vertices, 3))
        for k in range(3):  # the three corners
            b = np.zeros((m.n_faces, 3))
            b[:, k] = 1.0
            u = E.whitney(m, c, np.arange(m.n_faces), b)
            for ax in range(3):
                acc[:, ax] += np.bincount(m.F[:, k], weights=u[:, ax], minlength=m.n_vertices)
        n = m.vertex_normals
        acc -= np.einsum("vi,vi->v", acc, n)[:, None] * n
        return acc

    def zeros_of(m, c):
        """Singularities of the Whitney field of c (sampled at the face barycentres), indices
        summing to χ (Poincaré–Hopf, asserted): sources, sinks and vortices +1, saddles −1."""
        u = E.whitney(m, c, np.arange(m.n_faces), np.full((m.n_faces, 3), 1 / 3))
        ind = face.singularity_index(m, u, 1)
        assert sum(ind) == m.euler_characteristic
        return plotting.singularities_at(m, {v: x for v, x in enumerate(ind) if x != 0})

    def streamlines(m, fields, titles, name, marks=None, strokes=(), camera=None):
        """Draw 1-forms as fields (Whitney, averaged at vertices) by LIC: refimpl.plotting."""
        return plotting.draw_fields(m, [vertex_field(m, c_) for c_ in fields], titles, name,
                                    singularities=marks, strokes=strokes, camera=camera)


# %%
if DEMO and have("eight.off", section="§6 pictures on eight.off"):
    H8 = E.harmonic_basis(eight)
    streamlines(eight, list(H8.T), [f"h{k}" for k in range(4)],
                "02_harmonic_eight.png", marks=[zeros_of(eight, h_) for h_ in H8.T])
    parts8 = [c8, dec8.exact, dec8.coexact, dec8.harmonic]
    marks8 = [zeros_of(eight, c_) for c_ in parts8]
    print("singularities (count of index +1 / −1) of c, dα, δβ, h:",
          [(int((m_[1] > 0).sum()), int((m_[1] < 0).sum())) for m_ in marks8])
    streamlines(eight, parts8, ["c", "d α", "δ β", "h"], "02_decomposition_eight.png", marks=marks8)

# %% [markdown]
# ## 7. Rates, computed live
#
# Errors against the analytic ground truth of `docs/ground_truth.md` over four levels (the
# tests assert the same rates over the same levels):
#
# * de Rham + Whitney interpolation of a nonlinear field, L2 error: O(h);
# * the Killing field (−y, x, 0) on the sphere: reproduced to rounding;
# * the spectrum of `(M, ⋆1)` on icospheres (erratum E13: M is the weak
#   operator): 2 (×6) and 6 (×10), O(h²);
# * torus (R, r) = (1, 0.4): the squared norms of the harmonic forms with
#   periods 2π: 4π² r/√(R²−r²) and 4π² √(R²−r²)/r, O(h²).

# %%
if DEMO:
    import scipy.sparse.linalg as ssla

    from refimpl.edge.derham import TRIANGLE_RULES

    def l2_err(m, fld, c):
        Bq, wq = TRIANGLE_RULES[4]
        tot = 0.0
        for q in range(len(wq)):
            Bb = np.broadcast_to(Bq[q], (m.n_faces, 3))
            Xq = np.einsum("fk,fkc->fc", Bb, m.V[m.F])
            u = fld(Xq)
            u = u - np.einsum("fi,fi->f", u, m.face_normals)[:, None] * m.face_normals
            d = E.whitney(m, c, np.arange(m.n_faces), Bb) - u
            tot += wq[q] * np.sum(m.face_areas * np.einsum("fi,fi->f", d, d))
        return np.sqrt(tot)

    nonlin = lambda X: np.stack([np.sin(2 * X[:, 1]) + X[:, 2] ** 2, np.cos(3 * X[:, 0]),  # noqa: E731
                                 X[:, 0] * X[:, 1] * np.exp(X[:, 2])], 1)
    killing = lambda X: np.stack([-X[:, 1], X[:, 0], 0 * X[:, 0]], 1)  # noqa: E731
    table = []
    for L_ in (1, 2, 3, 4):
        m = families.icosphere(L_)
        w = np.sort(ssla.eigsh(E.hodge_laplacian_1(m), k=16, M=E.star1(m), sigma=-0.5,
                               which="LM")[0])
        table.append((m.mean_edge_length, l2_err(m, nonlin, E.de_rham(m, nonlin, points=2)),
                      l2_err(m, killing, E.de_rham(m, killing)),
                      np.abs(w[:6] - 2).max() / 2, np.abs(w[6:] - 6).max() / 6))
    table = np.array(table)
    rate = lambda col: np.polyfit(np.log(table[:, 0]), np.log(table[:, col]), 1)[0]  # noqa: E731
    print(" h       L2(nonlin)  L2(Killing)  λ(l=1)    λ(l=2)")
    for row in table:
        print(" ".join(f"{v:.3e}" for v in row))
    print(f"rates: nonlinear {rate(1):.2f}, spectrum l=1 {rate(3):.2f}, l=2 {rate(4):.2f}")
    assert abs(rate(1) - 1) < 0.15 and abs(rate(3) - 2) < 0.15 and abs(rate(4) - 2) < 0.15
    assert table[:, 2].max() < 1e-13     # the Killing field is reproduced to rounding

# %% [markdown]
# On the torus of revolution $(R, r) = (1, 0.4)$ the harmonic forms whose periods around the
# two generating loops are $(2\pi, 0)$ and $(0, 2\pi)$, i.e. the classes of $d\varphi$ and
# $d\theta$, have squared $\star_1$-norms $4\pi^2 r/\sqrt{R^2-r^2}$ and $4\pi^2 \sqrt{R^2-r^2}/r$.
# The plot then shows all five studies of this section against their theoretical slopes.

# %%
if DEMO:
    R_, r_ = 1.0, 0.4
    exact_t = np.array([4 * np.pi**2 * r_ / np.sqrt(R_**2 - r_**2),
                        4 * np.pi**2 * np.sqrt(R_**2 - r_**2) / r_])

    def period(m, loop, H):
        a, b = loop, np.roll(loop, -1)  # consecutive vertices of a closed edge loop
        key = m.edges[:, 0] * m.n_vertices + m.edges[:, 1]  # canonical edges are sorted
        idx = np.searchsorted(key, np.minimum(a, b) * m.n_vertices + np.maximum(a, b))
        return np.where(a < b, 1.0, -1.0) @ H[idx]

    ttab = []
    for n_ in (1, 2, 3, 4):
        nu, nv = 12 * 2**n_, 6 * 2**n_
        m = families.torus(R_, r_, nu, nv)
        H = E.harmonic_basis(m, orthonormal=False)
        P = np.array([period(m, np.arange(nu) * nv, H), period(m, np.arange(nv), H)])
        s1 = E.star1(m).diagonal()
        got = [hh @ (s1 * hh) for hh in (H @ np.linalg.solve(P, t_) for t_ in
                                        ([2 * np.pi, 0.0], [0.0, 2 * np.pi]))]
        ttab.append((m.mean_edge_length, *np.abs(np.array(got) / exact_t - 1)))
    ttab = np.array(ttab)
    trate = [np.polyfit(np.log(ttab[:, 0]), np.log(ttab[:, k]), 1)[0] for k in (1, 2)]
    print(" h          |rel err| class dφ   class dθ")
    for row in ttab:
        print(" ".join(f"{v:.3e}" for v in row))
    print(f"torus harmonic norms: rates {trate[0]:.2f}, {trate[1]:.2f} (theory 2)")
    assert all(abs(q - 2) < 0.15 for q in trate)
    from refimpl import plotting

    plotting.convergence_plot(
        {"Whitney L2 error, nonlinear field": table[:, 0], "λ(l=1) = 2": table[:, 0], "λ(l=2) = 6": table[:, 0],
         "torus ‖h‖², class dφ": ttab[:, 0], "torus ‖h‖², class dθ": ttab[:, 0]},
        {"Whitney L2 error, nonlinear field": (table[:, 1], 1), "λ(l=1) = 2": (table[:, 3], 2),
         "λ(l=2) = 6": (table[:, 4], 2), "torus ‖h‖², class dφ": (ttab[:, 1], 2),
         "torus ‖h‖², class dθ": (ttab[:, 2], 2)},
        "02_convergence.png", title="Edge-based (DEC / Whitney) convergence", ylabel="error (relative for λ and ‖h‖²)")

# %% [markdown]
# ## 8. Design after Fisher et al. 2007 (§4)
#
# `design(mesh, s=..., r=..., constraints=..., boundary=...)` solves the normal
# equations of §4.1, $(M + Z^\top  W Z) c = d1^\top  \star 2 r + \star 1 d0 s + Z^\top  W c_z$ (with the
# free boundary condition `⋆1 d0 s` becomes `Dᵀ s`, §8.1), after
# the zero-mean corrections of §4.2 (per component, and only where the
# divergence theorem constrains the data). Pictures below are the situations of
# the notes' Fig. 7 (a single source — the correction adds a uniform sink
# everywhere, so the flow ends all over the surface rather than at extremities
# as the notes' hoofs; and a balanced source/sink pair), Fig. 8 (a stroke),
# Fig. 9 (one stroke on a flat disk, tangential vs normal vs free, §8.1) and
# Fig. 10 (boundary conditions compared on `camelhead.off`).
#
# ```eq 20
# tex: Z c_e := c_{ij} = \bar{c}_{ij}, \qquad (M + Z^\top W Z)\, c_e = d_1^\top \star_2 r_t + \star_1 d_0 s_v + Z^\top W c_z
# code: refimpl.edge.design.design, refimpl.edge.edge_constraints, refimpl.edge.vector_constraints, refimpl.edge.stroke_constraints, refimpl.edge.design.Design.resolve
# test: tests/test_edge_design.py::test_normal_equations_match_stacked_least_squares, tests/test_edge_design.py::test_vector_constraint_is_met_for_large_weight, tests/test_edge_design.py::test_stroke_constraints_follow_the_path, tests/test_edge_design.py::test_factorization_reuse_equals_refactorization, tests/test_edge_design.py::test_single_source_zero_mean_correction
# note: an edge constraint row of Z, solved in the weighted normal equations of section 4.1 together with the zero-mean corrected s and r of section 4.2 (delta1 read as minus div, errata E12)
# ```
#
# ```fig 7
# note: spot.obj: a single source (the zero-mean correction spreads a uniform sink) and a balanced source/sink pair
# image: 02_design_spot.png
# ```
#
# ```fig 8
# note: the source/sink pair reshaped by a stroke of edge constraints along a face path
# image: 02_design_spot.png
# ```
#
# ```fig 9
# note: a flat disk with one stroke (vector constraints along a straight, then a curved path): tangential, normal and free boundary conditions; free is refimpl's derived condition (section 8.1, errata E30), not Liu et al.'s
# image: 02_boundary_disk_straight.png, 02_boundary_disk_curved.png
# ```
#
# ```fig 10
# note: camelhead.off with a single source: tangential, normal, fixed angle pi/4, fixed angle per edge (the field leaves every boundary edge along the projected global -y, as in the notes' right panel) and free boundary conditions
# image: 02_boundary_camelhead.png
# ```

# %%
DESIGN_MESHES = DEMO and have('spot.obj', 'camelhead.off', section='§8 design on spot and camelhead')
if DESIGN_MESHES:
    spot = TriMesh.from_file(SHARED / "spot.obj")
    top = int(np.argmax(spot.V[:, 1]))
    low = int(np.argmin(spot.V[:, 1]))
    s1v = np.zeros(spot.n_vertices)
    s1v[top] = -1.0 / spot.barycentric_areas[top]
    one = E.design(spot, s=s1v, kind="barycentric")
    s2v = s1v.copy()
    s2v[low] = 1.0 / spot.barycentric_areas[low]
    pair = E.design(spot, s=s2v, kind="barycentric")
    print("single source: removed mean", one.s_mean, "; pair: removed mean", pair.s_mean)
    assert abs(one.s_mean[0]) > 0.01 and abs(pair.s_mean[0]) < 1e-15   # only the unbalanced source is corrected
    # The stroke runs along the flank the figure shows: between the two faces, among those
    # facing the camera at mid height, that lie furthest apart across the picture.
    eye_, focus_, up_ = (np.array(x) for x in plotting.upright_view(spot.V))
    towards = (eye_ - focus_) / np.linalg.norm(eye_ - focus_)
    cen_s = spot.V[spot.F].mean(1)
    height = (cen_s - focus_) @ up_
    shown = np.flatnonzero((spot.face_normals @ towards > 0.7) & (np.abs(height) < 0.15 * np.ptp(height)))
    across = cen_s[shown] @ np.cross(up_, towards)
    path = E.face_path(spot, int(shown[np.argmin(across)]), int(shown[np.argmax(across)]))
    stroke = E.design(spot, s=s2v, constraints=E.stroke_constraints(spot, path, weight=1e3),
                      kind="barycentric")
    # The marks are the zeros of the drawn fields: the prescribed source (and sink), index +1,
    # and whatever else the design needs to reach χ = 2.
    marks_s = [zeros_of(spot, x.c) for x in (one, pair, stroke)]
    print("singularities (count of index +1 / −1):", [(int((m_[1] > 0).sum()), int((m_[1] < 0).sum())) for m_ in marks_s])
    streamlines(spot, [one.c, pair.c, stroke.c], ["single source", "source + sink", "source + sink + stroke"],
                "02_design_spot.png", marks=marks_s,
                strokes=[[], [], [spot.V[spot.F[path]].mean(axis=1)]])

# %% [markdown]
# Fig. 10: on camelhead.off (a disk) one source under the five boundary conditions. The two
# fixed-angle designs are asserted to meet their angle $\beta$ at every boundary edge.

# %%
if DESIGN_MESHES:
    camel = TriMesh.from_file(SHARED / "camelhead.off")
    cc = camel.V[camel.F].mean(axis=1)
    mid = int(np.argmin(np.linalg.norm(camel.V - camel.V.mean(0), axis=1)))
    sc = np.zeros(camel.n_vertices)
    sc[mid] = -1.0 / camel.barycentric_areas[mid]
    # Fig. 10, right: a per-edge β that makes the field leave every boundary edge along
    # the projection of one global direction ("down", -y here). β is measured
    # counter-clockwise from the outward normal towards the loop direction, in the frames
    # of E.boundary_edge_frames.
    be_c, bf_c, t_c, n_c = E.boundary_edge_frames(camel)
    down = np.array([0.0, -1.0, 0.0])
    beta_down = np.arctan2(t_c @ down, n_c @ down)
    runs = {}
    for name, bc, kw in (("tangential", "tangential", {}), ("normal", "normal", {}),
                         ("angle pi/4", "angle", {"beta": np.pi / 4}),
                         ("angle down", "angle", {"beta": beta_down}), ("free", "free", {})):
        runs[name] = E.design(camel, s=sc, boundary=bc, kind="barycentric", **kw)
    # seen from the side of the source, head up (+z), so that the source is in view
    c0_ = 0.5 * (camel.V.max(axis=0) + camel.V.min(axis=0))
    d_ = camel.V[mid] - c0_
    d_[2] = 0.0
    d_ /= np.linalg.norm(d_)
    camel_view = [tuple(c0_ + 2.6 * np.ptp(camel.V, axis=0).max() * d_), tuple(c0_), (0.0, 0.0, 1.0)]
    # the angle the Whitney field makes at each boundary-edge midpoint, against β (mod π)
    kk = np.argmax(camel.face_edges[bf_c] == be_c[:, None], axis=1)
    Bm = np.full((len(be_c), 3), 0.5)
    Bm[np.arange(len(be_c)), kk] = 0.0
    for name, beta_ in (("angle pi/4", np.pi / 4), ("angle down", beta_down)):
        u = E.whitney(camel, runs[name].c, bf_c, Bm)
        got = np.arctan2(np.einsum("ki,ki->k", u, t_c), np.einsum("ki,ki->k", u, n_c))
        miss = np.abs(np.angle(np.exp(2j * (got - beta_)))) / 2  # difference mod π
        print(f"{name}: max |angle - β| mod π over {len(be_c)} boundary edges = {miss.max():.1e} rad")
        assert miss.max() < 1e-8
    streamlines(camel, [r.c for r in runs.values()],
                                 ["tangential", "normal", "fixed angle pi/4",
                                  "fixed angle, leave downwards", "free"],
                                 "02_boundary_camelhead.png", marks=plotting.singularities_at(camel, {mid: 1}),
                camera=camel_view)

# %% [markdown]
# ### 8.1 The free boundary condition (§4.4, Fig. 9)
#
# The notes say Fisher et al.'s free condition "was not quite correct" and
# send the reader to a later paper we could not consult, so what follows is
# our own derivation (errata E30); it is not claimed to be that paper's.
#
# The energy of Eq. 17 adds, per vertex, the squared net flux out of the
# vertex's dual cell divided by the cell's area. An interior cell is closed by
# dual edges only, and ⋆1 turns each edge value into the flux through its dual
# edge. A boundary vertex's cell is also bounded by two half boundary edges,
# and the three conditions differ only in how they treat the flux through
# them:
#
# * **tangential** counts it as zero, so minimizing pushes the real boundary
#   flux to zero;
# * **Fisher et al.'s free** condition, as the notes describe it, drops the
#   boundary vertices' terms. Nothing then controls the field near the
#   boundary: every gradient of a function that is discrete-harmonic inside
#   costs nothing, which is `n_boundary_vertices − 1` null directions on a
#   disk. Their number grows with the resolution, so no fixed set of
#   constraints removes them (`hodge_laplacian_1(..., "fisher_free")`);
# * **refimpl's free** condition keeps the term but closes the cell with the
#   flux the field itself carries: the Whitney field (Eq. 16) is linear along
#   a boundary edge, so its flux through a half edge is exact from one
#   evaluation (`refimpl.edge.boundary_flux`). Nothing is prescribed on the
#   boundary (neither flux nor circulation), so it is the natural condition,
#   and the divergence theorem holds on every cell. A constant field on a flat
#   domain then has zero energy *exactly* (its circumcentric cells are closed
#   polygons), so the null space is the parallel fields: 2 on a flat disk, 0 on
#   curved patches. One vector or stroke constraint makes the design unique.
#
# Off disks there is more to it, and a simple count says how much. The stack
# `[d1; D]` has one row per face and one per vertex, nF + nV = nE + χ rows for
# nE unknowns, so at least −χ = 2g + b − 2 fields have zero energy on a
# component with g handles and b boundary loops, whatever the geometry. The
# second table (below the disk one) measures them on flat annuli and on tori
# with one or two holes, vertices jittered so that the meshes have no
# symmetry: exactly −χ such fields (plus the 2 parallel ones where the
# circumcentric annulus is flat), all closed and in independent cohomology
# classes, at every level and with both stars. They are discrete harmonic
# fields with a free boundary: the continuum has one per function harmonic in
# the interior, the discretization keeps −χ of them exactly and the rest at
# eigenvalues that fall with h. A symmetric mesh can have more (the generated
# annulus has one extra with the barycentric stars; jittering removes it).
# `design` therefore accepts every component type and tests the constrained
# system itself: if some zero-energy direction is not pinned by a constraint,
# it raises `FreeNullSpaceError`, which lists those directions (and an edge
# where each is largest) instead of returning one arbitrary minimizer. On
# lionstatue.obj (g = 3, b = 1) that means 5 directions with the barycentric
# stars, and one vector constraint does not fix them: they are nearly zero
# away from the handles.
#
# What the table shows, and what it means: refimpl's null space stays exactly
# 2 at every level and Fisher's grows as `n_bv − 1`; one vector constraint
# reproduces the constant field to rounding only with the free condition. But
# the continuous energy ∫ div² + curl² with no boundary condition vanishes on
# every harmonic field (an infinite-dimensional space), and the discrete
# problem remembers this: the third eigenvalue λ₃ of `(M, ⋆1)` goes to zero
# with h (fitted rate below). The free design is well posed at every
# resolution, but less and less well conditioned, and far from the
# constraints the field is only weakly determined. (The barycentric stars
# do not close the cells exactly, so there a constant field has a small
# positive energy and a single constraint yields a decaying field instead.)

# %%
if DEMO:
    from refimpl.edge.laplacian import boundary_flux

    rows = []
    for nr in (4, 8, 16, 32):
        dk = families.flat_disk(nr)
        Mf = E.hodge_laplacian_1(dk, boundary="free")
        S1b = E.star1(dk, "barycentric")
        w = np.sort(ssla.eigsh(Mf, k=5, M=S1b, sigma=-1e-3, which="LM",
                               return_eigenvectors=False))
        k_free = int((np.abs(w) <= 1e-10 * w[-1]).sum())
        n_bv = int(dk.is_boundary_vertex.sum())
        if nr <= 16:
            wf = np.linalg.eigvalsh(E.hodge_laplacian_1(dk, boundary="fisher_free").toarray())
            k_fisher = int((np.abs(wf) <= 1e-10 * np.abs(wf).max()).sum())
        else:
            k_fisher = -1
        u = np.array([0.6, 0.8, 0.0])
        f0 = int(np.argmin(np.linalg.norm(dk.V[dk.F].mean(1) - [0.3, 0.2, 0.0], axis=1)))
        cons = E.vector_constraints(dk, [f0], [u])
        exact = dk.edge_vectors @ u
        err = {bc: np.abs(E.design(dk, constraints=cons, boundary=bc).c - exact).max()
               / np.abs(exact).max() for bc in ("free", "tangential", "normal")}
        rows.append((1.0 / nr, dk.n_faces, n_bv, k_free, k_fisher, w[k_free], err["free"],
                     err["tangential"], err["normal"]))
    print(" h      faces  n_bv  ker(free)  ker(fisher)  λ3(free)   const err: free    tang   normal")
    for r_ in rows:
        fis = f"{r_[4]:11d}" if r_[4] >= 0 else "          -"
        print(f"{r_[0]:.4f} {r_[1]:6d} {r_[2]:5d} {r_[3]:10d} {fis}  {r_[5]:.3e}  "
              f"{r_[6]:.1e}  {r_[7]:.3f}  {r_[8]:.3f}")
    hs, l3 = np.array([r_[0] for r_ in rows]), np.array([r_[5] for r_ in rows])
    for r_ in rows:
        assert r_[3] == 2 and r_[4] in (-1, r_[2] - 1)   # free: the 2 parallel fields; Fisher's: |V_b| − 1
        assert r_[6] < 1e-8 and min(r_[7], r_[8]) > 0.9   # only free reproduces a constant field
    assert np.all(np.diff(l3) < 0)                        # λ3(free) has no positive limit
    print(f"λ3(free) -> 0 at the fitted rate {np.polyfit(np.log(hs), np.log(l3), 1)[0]:.2f} "
          "(the continuum has no gap); tangential's first eigenvalue stays at",
          f"{np.sort(ssla.eigsh(E.hodge_laplacian_1(dk), k=1, M=S1b, sigma=-1e-3, which='LM', return_eigenvectors=False))[0]:.3f}",
          "(Neumann-type j'_11² = 3.390)")
    lam_t = np.sort(ssla.eigsh(E.hodge_laplacian_1(dk), k=1, M=S1b, sigma=-1e-3, which='LM', return_eigenvectors=False))[0]
    assert abs(lam_t - 3.390) < 0.01 * 3.390

# %% [markdown]
# Off disks: the exact null fields of the free stack `[⋆2^½ d1; ⋆0^-½ δ1]` (dense SVD),
# against the count −χ = 2g + b − 2, on jittered (symmetry-free) annuli and holed tori;
# "+2" are the parallel fields of a flat mesh with the circumcentric star.

# %%
if DEMO:
    def _jittered(m, amount, planar):
        rng = np.random.default_rng(0)
        V = np.asarray(m.V).copy()
        mv = ~np.asarray(m.is_boundary_vertex) if planar else np.ones(len(V), bool)
        d = rng.uniform(-1, 1, (int(mv.sum()), 3))
        if planar:
            d[:, 2] = 0.0
        V[mv] += amount * np.linalg.norm(m.edge_vectors, axis=1).mean() * d
        return TriMesh(V, np.asarray(m.F))

    def _holed_torus(n_holes, nM, nm):
        t = families.torus(1.0, 0.4, nM, nm)
        V, F = np.asarray(t.V), np.asarray(t.F)
        keep = np.ones(len(F), bool)
        for c in [[1.4, 0, 0], [-1.4, 0, 0]][:n_holes]:
            keep &= ~(np.linalg.norm(V - np.asarray(c), axis=1) < 0.25)[F].any(axis=1)
        used = np.unique(F[keep])
        remap = np.full(len(V), -1)
        remap[used] = np.arange(len(used))
        return _jittered(TriMesh(V[used], remap[F[keep]]), 0.1, planar=False)

    from refimpl.edge.laplacian import integrated_codifferential
    print("mesh             edges  -chi  exact nulls circ / bary   next σ/σmax circ / bary")
    cases = [(f"annulus n={n}", _jittered(families.annulus(n_rings=n), 0.15, True))
             for n in (3, 4, 5)]
    cases += [(f"torus {h} hole{'s' if h > 1 else ''} L{i}", _holed_torus(h, *lv))
              for h in (1, 2) for i, lv in enumerate([(16, 8), (24, 12), (32, 16)])]
    for name, mm in cases:
        got = []
        for kind in ("circumcentric", "barycentric"):
            Dk, _ = integrated_codifferential(mm, kind, "free")
            s0k = np.asarray(E.star0(mm, kind).diagonal())
            Ak = sps.vstack([sps.diags(1 / np.sqrt(mm.face_areas)) @ E.d1(mm),
                             sps.diags(1 / np.sqrt(s0k)) @ Dk]).toarray()
            sv = np.linalg.svd(Ak, compute_uv=False)
            rel = np.sort(np.concatenate([sv, np.zeros(Ak.shape[1] - len(sv))]) / sv.max())
            kk = int((rel <= 1e-12).sum())
            got.append((kk, rel[kk]))
        chi = mm.n_vertices - mm.n_edges + mm.n_faces
        print(f"{name:16s} {mm.n_edges:5d} {-chi:5d}  {got[0][0]:11d} / {got[1][0]:d}"
              f"{'':16s}{got[0][1]:.1e} / {got[1][1]:.1e}")
        # −χ null fields, plus the 2 parallel fields of a flat mesh with the circumcentric star
        assert got[1][0] == -chi and got[0][0] == -chi + (2 if name.startswith("annulus") else 0), name

# %% [markdown]
# The Fig. 9 situation: one stroke across a flat disk, under the three boundary conditions.
# The stroke is drawn as the vector constraints Z1–Z3 of the faces along it with the curve's
# tangent (edge-crossing constraints alone would be ≈ 0 here: on this nearly regular mesh a
# dual path crosses its edges almost at right angles, so $t \cdot p_{ij} \approx 0$).

# %%
if DEMO:
    from refimpl.edge.laplacian import boundary_flux

    disk = families.flat_disk(20)
    cen = disk.V[disk.F].mean(axis=1)
    near = lambda x, y: int(np.argmin(np.linalg.norm(cen - [x, y, 0.0], axis=1)))  # noqa: E731
    curves = {"straight": (lambda x: 0.55 * x, lambda x: 0.55 + 0 * x),
              "curved": (lambda x: 0.4 * np.sin(2.2 * x), lambda x: 0.88 * np.cos(2.2 * x))}
    for sname, (yc, dyc) in curves.items():
        xs = np.linspace(-0.65, 0.65, 6)
        way = [near(x, yc(x)) for x in xs]
        ordered = np.concatenate([E.face_path(disk, a, b) for a, b in zip(way[:-1], way[1:])])
        path = np.unique(ordered)
        xp = cen[path, 0]
        tang = np.stack([np.ones_like(xp), dyc(xp), 0 * xp], axis=1)
        tang /= np.linalg.norm(tang, axis=1, keepdims=True)
        cons = E.vector_constraints(disk, path, tang, weight=1e3)
        runs9 = {bc: E.design(disk, constraints=cons, boundary=bc)
                 for bc in ("tangential", "normal", "free")}
        Phi = boundary_flux(disk)
        be9 = E.boundary_edges(disk)
        for bc, D_ in runs9.items():
            print(f"{sname:8s} {bc:10s} Σ|boundary flux| {np.abs(Phi @ D_.c).sum():.3e}  "
                  f"Σ|boundary circulation| {np.abs(D_.c[be9]).sum():.3e}  "
                  f"max|c| {np.abs(D_.c).max():.3e}")
        assert np.abs(runs9["normal"].c[be9]).sum() < 1e-12   # normal: no circulation along the boundary
        streamlines(disk, [r_.c for r_ in runs9.values()],
                                     ["tangential", "normal", "free"],
                                     f"02_boundary_disk_{sname}.png", strokes=[cen[ordered]])

# %% [markdown]
# ### Re-solving after a constraint change
#
# `Design.resolve(add=..., remove=...)` reuses the Cholesky factor of the first
# solve through the Woodbury identity (one block back-substitution with the k
# changed rows as right-hand sides, then a k × k dense solve). Measured on a
# 20k-face sphere (the benchmark repeats this on 327k faces):

# %%
if DEMO:
    big = families.icosphere(5)
    sb = np.zeros(big.n_vertices)
    sb[0] = -1.0
    t0 = time.perf_counter()
    Dg = E.design(big, s=sb, constraints=E.vector_constraints(big, [7], [[1.0, 0, 0]]))
    t_first = time.perf_counter() - t0
    change = E.vector_constraints(big, [4000], [[0, 1.0, 0]])
    t0 = time.perf_counter()
    c_fast = Dg.resolve(add=change)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    c_full = E.design(big, s=sb, constraints=Dg.constraints + change).c
    t_full = time.perf_counter() - t0
    print(f"first solve {t_first:.2f} s, re-solve {t_fast:.3f} s, refactor {t_full:.2f} s: "
          f"{t_full / t_fast:.0f}x; difference {abs(c_fast - c_full).max() / abs(c_full).max():.1e}")
    assert abs(c_fast - c_full).max() < 1e-12 * abs(c_full).max()   # Woodbury = refactorization

# %% [markdown]
# ## 9. Pros and cons, measured
#
# * **No frames** (notes' pros): every quantity above was computed without a
#   tangent frame; the only orientation is the edge's, fixed by vertex order.
# * **Exact structure**: $d1 d0 = 0$ holds exactly in integers, Stokes holds
#   to rounding for linear fields, and the harmonic dimension is topological
#   (2g, 2g + b − 1) on every mesh, Delaunay or not.
# * **Accuracy**: the spectrum converges at O(h²) on Delaunay meshes, the
#   interpolated field at O(h) (the lowest-order Nédélec rate).
# * **Cons**: the normal component jumps across edges (§4 above); the
#   circumcentric ⋆1 is indefinite on non-Delaunay meshes (spot.obj has 269
#   edges with ⋆1 ≤ 0, fertility.off 1434), so the ⋆1 inner product and the
#   eigenproblem lose their meaning there (the harmonic basis and the
#   decomposition stay defined and are computed; the remedy for the rest is
#   the intrinsic Delaunay triangulation of §10); no vector at vertices (the drawings
#   average faces); and the free boundary condition of Eq. 17 is only
#   weakly posed: exact null space of 2 on a flat disk, but λ₃ → 0 with h
#   (section 8.1), because the continuous div–curl energy ignores harmonic
#   fields.

# %%
if DEMO:
    for name in ("spot.obj", "3holes.off", "fertility.off", "eight.off", "kitten.obj"):
        if not have(name, section='§9 ⋆1 signs'):
            continue
        m = TriMesh.from_file(SHARED / name)
        n_bad = int((E.star1(m).diagonal() <= 0).sum())
        print(f"{name:16s} edges with circumcentric ⋆1 <= 0: {n_bad} of {m.n_edges}")
        assert (n_bad == 0) == (name in ("eight.off", "kitten.obj"))   # the Delaunay ones

# %% [markdown]
# ## 10. Non-Delaunay meshes: what is defined, and the intrinsic Delaunay remedy
#
# The circumcentric quantities — $\star_1 = (\cot\alpha + \cot\beta)/2$ (§3), the signed
# Voronoi $\star_0$, and the face dual-edge weights $2/(\cot\alpha + \cot\beta)$ of Part I §6
# — are positive exactly where the mesh is Delaunay, and scanned meshes rarely are (§9). Two
# cases differ, and refimpl treats them differently:
#
# * what is still **defined** is computed. The orthonormal harmonic basis needs only the
#   $k \times k$ Gram matrix $H^\top \star_1 H$ to be positive definite, whatever the signs
#   of single entries of $\star_1$; the Hodge decomposition needs that and the vertex Poisson
#   system (the P1 stiffness matrix), and is computed without $\star_1^{-1}$;
# * what does **not exist** is refused, naming the remedy: with a negative DEC weight on a
#   non-Delaunay edge, the face n-field energy is not bounded below by the smooth one and its
#   "smoothest field" minimizes nothing. Uniform weights are not a remedy: they converge to
#   another energy (errata E51).
#
# The remedy is the **intrinsic Delaunay triangulation** of Bobenko and Springborn (2007):
# the same surface (the same edge-length metric) on the same vertices, re-triangulated by
# flipping edges of the metric until every $\cot\alpha + \cot\beta \ge 0$. Fisher,
# Springborn, Schröder and Bobenko (2007) built DEC on it. `refimpl.intrinsic_delaunay` flips
# batches of independent edges and returns an `IntrinsicTriMesh` that every circumcentric
# operator accepts.

# %%
if DEMO:
    from refimpl import face

if DEMO and have("fertility.off", section="§10 intrinsic Delaunay on fertility.off"):
    from refimpl.intrinsic import intrinsic_delaunay, is_delaunay
    from refimpl.intrinsic import smoothest_field as smoothest_field_intrinsic

    fert = TriMesh.from_file(SHARED / "fertility.off")
    s1_fert = E.star1(fert).diagonal()
    n_nonpos = int((s1_fert <= 0).sum())
    print(f"fertility: {fert.n_faces} faces, genus {fert.genus}; {n_nonpos} entries of ⋆1 <= 0, "
          f"{int((~is_delaunay(fert)).sum())} non-Delaunay edges")
    assert n_nonpos > 0 and fert.genus == 4

    H_fert = E.harmonic_basis(fert)  # circumcentric ⋆1, orthonormal
    G_fert = H_fert.T @ (s1_fert[:, None] * H_fert)
    dec_fert = E.hodge_decomposition(fert, np.random.default_rng(0).normal(size=fert.n_edges))
    h = dec_fert.harmonic
    curl_h = np.abs(E.d1(fert) @ h).max() / np.abs(h).max()
    div_h = np.abs(E.d0(fert).T @ (s1_fert * h)).max() / (np.abs(s1_fert).max() * np.abs(h).max())
    print(f"{H_fert.shape[1]} harmonic forms, ⋆1-orthonormal to "
          f"{np.abs(G_fert - np.eye(len(G_fert))).max():.1e}; harmonic part: relative curl "
          f"{curl_h:.1e}, relative divergence {div_h:.1e}")
    assert H_fert.shape[1] == 2 * fert.genus
    assert np.abs(G_fert - np.eye(len(G_fert))).max() < 1e-10
    assert curl_h < 1e-10 and div_h < 1e-10

# %% [markdown]
# The face smoothest 4-field with DEC weights is refused, with the remedy; the flips give a
# mesh of the same surface (total area and every angle defect unchanged) on which every edge
# is Delaunay, and its smoothest 4-field, read back on the input faces (sampled at their
# centroids, located through the flips), has singularities whose indices sum to χ
# (Poincaré–Hopf).

# %%
if DEMO and have("fertility.off", section="§10 intrinsic Delaunay on fertility.off"):
    try:
        face.smoothest_field(fert, 4)
        refused = False
    except face.FaceConnectionError as exc:
        refused = True
        print("refused:", str(exc)[:160], "...")
    assert refused

    idt, rec = intrinsic_delaunay(fert)
    s1_idt = E.star1(idt).diagonal()
    d_area = abs(idt.face_areas.sum() - fert.face_areas.sum()) / fert.face_areas.sum()
    d_defect = np.abs(idt.angle_defects - fert.angle_defects).max()
    print(f"{rec.n_flips} flips in {rec.n_rounds} rounds, {len(rec.refused)} refused; "
          f"min ⋆1 = {s1_idt.min():.2e}; area changed by {d_area:.1e} (relative), "
          f"angle defects by {d_defect:.1e} rad")
    assert rec.n_flips > 0 and is_delaunay(idt).all()
    assert d_area < 1e-12 and d_defect < 1e-10

    w4, lam4, _, _ = smoothest_field_intrinsic(fert, 4)
    k4 = face.index_numerators(fert, face.from_power(fert, w4, 4, unit=True), 4)
    print(f"λ = {lam4:.4g}; {np.count_nonzero(k4)} singular vertices, index sum "
          f"{k4.sum() / 4:g} = χ = {fert.euler_characteristic}")
    assert k4.sum() == 4 * fert.euler_characteristic

# %% [markdown]
# Why this is the right remedy: on unit spheres whose vertices are jittered tangentially
# (0.3 × the local edge length, about 6 % of the edges non-Delaunay) the smoothest 1-field
# eigenvalue tends to its limit 1 at $O(h^2)$ on the intrinsic Delaunay mesh, while the
# uniform weights stay off by a constant at every level.

# %%
if DEMO:
    from refimpl.intrinsic import intrinsic_delaunay
    from verification.checks.convergence import fit_rate
    from verification.checks.findings import perturbed_sphere

    hs_j, e_idt, e_uni = [], [], []
    for level in (1, 2, 3, 4):
        m0 = families.icosphere(level)
        mj = TriMesh(perturbed_sphere(np.asarray(m0.V), np.asarray(m0.F), level), m0.F)
        idt_j, rec_j = intrinsic_delaunay(mj)
        lam_idt = face.smoothest_field(idt_j, 1, return_all=True)[1][0]
        lam_uni = face.smoothest_field(mj, 1, weights="uniform", return_all=True)[1][0]
        hs_j.append(mj.mean_edge_length)
        e_idt.append(abs(lam_idt - 1.0))
        e_uni.append(abs(lam_uni - 1.0))
        print(f"level {level}: {mj.n_faces:6d} faces, {rec_j.n_flips:5d} flips, "
              f"|λ − 1|: intrinsic Delaunay {e_idt[-1]:.2e}, uniform weights {e_uni[-1]:.2e}")
    rate_idt = fit_rate(np.array(hs_j), np.array(e_idt))[0]
    rate_uni = fit_rate(np.array(hs_j), np.array(e_uni))[0]
    print(f"rates: intrinsic Delaunay {rate_idt:.2f} (theory 2), uniform weights {rate_uni:.2f}")
    assert abs(rate_idt - 2) < 0.15 and abs(rate_uni) < 0.5
    from refimpl import plotting

    plotting.convergence_plot(np.array(hs_j), {"|λ − 1|, intrinsic Delaunay (DEC weights)": (e_idt, 2)},
                              "02_intrinsic_convergence.png",
                              title="Smoothest 1-field on jittered spheres", ylabel="|λ − 1|")
