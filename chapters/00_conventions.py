# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 00 · Conventions
#
# Every later chapter multiplies, transposes and compares matrices built on the
# same meshes. A single flipped sign or a swapped index there does not crash;
# it quietly produces a field that looks plausible and is wrong. This chapter
# therefore pins down, once, every convention refimpl uses, shows each one on
# a mesh small enough to check by hand, and derives the piecewise-linear (P1)
# element matrices from scratch in sympy. The derived expressions are printed
# into `refimpl/_generated/p1.py`, which `refimpl.scalar` uses to assemble the
# cotan Laplacian and the mass matrices.
#
# The course notes cited throughout are *Vector Field Processing on Triangle
# Meshes* (de Goes, Desbrun, Tong; SIGGRAPH Asia 2015 course). Where we cite
# "Eq. n" we mean the notes' equation numbering; errata we found are listed in
# `chapters/errata.md`.
#
# Running this file as a script (`python chapters/00_conventions.py`) executes
# every cell. `tools/regen.py` runs it with `REFIMPL_CODEGEN_ONLY=1`, which
# skips the demonstration cells and keeps only the derivation and the emitter.

# %% [markdown]
# **Learning goals.** The array, edge, sign, frame and unit conventions every later
# chapter uses; the P1 element derived in sympy (mass, cotan stiffness) and the kernels
# emitted from it.
#
# **Prerequisites.** Linear algebra, sparse matrices in scipy; chapter 00 · Primer.
#
# **Time.** Reading about 31 minutes (2468 words of prose at 120 words a minute and 317 lines
# of code at 30 a minute); running it takes about 12 s without the mesh corpus and 15 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** E01 The consistent P1 mass matrix (6 points, §5); E02 The cotan Laplacian
# (positive semi-definite) (8 points, §3); E03 Lumped masses: barycentric, Voronoi and
# mixed dual areas (8 points, §8); E05 Topology: χ, components, boundary loops, genus (8
# points, §2). About 45 minutes each; list and hints in `docs/exercises.md`, grading with
# `python -m verification grade`.

# %%
import sympy as sp

from refimpl.codegen import emit

CHAPTER = "chapters/00_conventions.py"
DEMO = not emit.codegen_only()

if DEMO:
    import numpy as np
    import scipy.sparse as sps

    import refimpl
    from refimpl import TriMesh

    np.set_printoptions(precision=4, suppress=True)

# %% [markdown]
# ## 1. Arrays
#
# * $V$ is an `(nV, 3)` `float64` array of positions; $F$ is an `(nF, 3)`
#   `int64` array of vertex indices. Nothing else is accepted: `TriMesh` copies
#   and converts its input once, then hands out read-only views.
# * The corners of face $f$ are listed **counter-clockwise seen from outside**,
#   so the right-hand rule on `(V[F[f,1]] - V[F[f,0]]) x (V[F[f,2]] - V[F[f,0]])`
#   gives the outward normal, and that cross product has length twice the area.
# * Per-element data is always stacked along the first axis: a per-face
#   scalar is `(nF,)`, a per-face world vector is `(nF, 3)`, a per-corner
#   quantity is `(nF, 3)` with column $k$ belonging to corner $k$, a per-face
#   3x3 element matrix is `(nF, 3, 3)`. Tangent vector fields are `(nF, 3)`
#   (face-based) or `(nV, 3)` (vertex-based) world vectors. We never
#   interleave components into a flat `(2 nF,)` vector inside refimpl; a
#   solver that wants one builds it explicitly at the call site.
# * Sparse operators are `scipy.sparse` CSR matrices (`csr_matrix`) and are
#   applied with `@`; `*` on scipy sparse matrices has meant different things
#   across versions, so refimpl never uses it.

# %% [markdown]
# ## 2. Edges, local numbering and incidence signs
#
# *Global edges.* An undirected edge is stored once, as the pair `(i, j)` with
# `i < j`; the rows of `mesh.edges` are sorted lexicographically. The pair's
# order is the edge's **canonical orientation**: it is what a 1-form value on
# that edge refers to, and `d0[e, j] = +1`, `d0[e, i] = -1`.
#
# *Local edges.* Inside face $f = (v0, v1, v2)$ the local edge $k$ is the one
# **opposite corner k**; it runs from corner `k+1` to corner `k+2` (indices
# mod 3), i.e. local edge 0 is `v1 -> v2`, 1 is `v2 -> v0`, 2 is `v0 -> v1`.
# Quantities indexed by corner and by local edge therefore share the column
# index $k$: the angle at corner $k$, its cotangent, and the edge it weighs.
#
# *Signs.* `face_edges[f, k]` is the global index of local edge $k$, and
# `face_edge_signs[f, k]` is `+1` when the face walks that edge in its
# canonical direction (`F[f,k+1] < F[f,k+2]`) and `-1` otherwise. This is the
# face-edge incidence matrix `d1` of DEC (Part II): `d1[f, face_edges[f,k]] =
# face_edge_signs[f, k]`, and `d1 @ d0 = 0` follows because each vertex of a
# face is entered once and left once.
#
# *Edge-face table.* `edge_faces[e, 0]` is the face that walks `e` canonically
# (sign +1; seen from outside it lies to the left of `i -> j`), `edge_faces[e, 1]`
# the face that walks it backwards; `-1` marks a missing face on the boundary.
#
# Below, two triangles sharing the edge `(1, 2)`; the same square is also
# written with the faces' corners rotated, which changes local numbering but
# none of the global quantities.

# %%
if DEMO:
    V_sq = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    for F_sq in (np.array([[0, 1, 2], [1, 3, 2]]), np.array([[1, 2, 0], [3, 2, 1]])):
        m = TriMesh(V_sq, F_sq)
        print("F =", F_sq.tolist())
        print("  edges           ", m.edges.tolist())
        print("  face_edges      ", m.face_edges.tolist())
        print("  face_edge_signs ", m.face_edge_signs.tolist())
        print("  edge_faces      ", m.edge_faces.tolist())
        print("  cotangents      ", m.cotangents.round(12).tolist())
        # Whatever the corner order: edges are stored low-high and listed once, the diagonal
        # (the one interior edge) is met once with each sign, and the cotangents are those of
        # the corners 90°, 45°, 45°.
        assert (m.edges[:, 0] < m.edges[:, 1]).all() and len(np.unique(m.edges, axis=0)) == 5
        diag = int(np.flatnonzero((m.edge_faces >= 0).all(axis=1))[0])
        assert sorted(m.face_edge_signs[m.face_edges == diag].tolist()) == [-1, 1]
        assert np.allclose(np.sort(m.cotangents, axis=1), [[0, 1, 1], [0, 1, 1]], atol=1e-15)

# %% [markdown]
# ## 3. The sign of the Laplacian
#
# refimpl's Laplacians are **positive semi-definite**: $L$ is the stiffness
# matrix `L_ij = ∫ ∇φ_i · ∇φ_j dA` of the hat functions, which is what the
# notes' Eq. 11 writes (weights `+½(cot α + cot β)` on `f_i − f_j`, so the
# diagonal is positive). The Dirichlet energy is `½ fᵀ L f ≥ 0` and the
# spectrum of the generalized problem $L f = \lambda  M f$ is `0 = λ_0 ≤ λ_1 ≤ …`,
# matching the eigenvalues `l(l+1)` of `−Δ` on the unit sphere.
#
# libigl's `igl.cotmatrix` returns the negative semi-definite matrix (it
# approximates $\Delta$, not `−Δ`). The mapping is simply
#
# `L_refimpl = −igl.cotmatrix(V, F)`,
#
# and the libigl adapter of the verification suite applies it.

# %%
if DEMO:
    import igl

    V_tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F_tri = np.array([[0, 1, 2]])
    # solution of exercise E02: cotan_laplacian (removed in the student notebook)
    ### BEGIN SOLUTION
    L = refimpl.cotan_laplacian(TriMesh(V_tri, F_tri))
    ### END SOLUTION
    print(type(L).__name__, L.toarray(), "\n-igl.cotmatrix:", (-igl.cotmatrix(V_tri, F_tri)).toarray())
    L_hand = np.array([[1, -0.5, -0.5], [-0.5, 0.5, 0], [-0.5, 0, 0.5]])  # ½ cot of the corners 90°, 45°, 45°
    assert np.allclose(L.toarray(), L_hand, atol=1e-15)
    assert np.allclose(-igl.cotmatrix(V_tri, F_tri).toarray(), L_hand, atol=1e-15)

# %% [markdown]
# ## 4. Frames and complex numbers
#
# A tangent vector of face $f$ is stored as a world 3-vector in the plane of
# the face. When a computation wants two coordinates, it uses the **face
# frame** `(e1, e2)` with `e1` the unit vector along local edge 2 (from
# corner 0 to corner 1) and `e2 = n × e1`, `n` the unit outward normal. This is
# the "pick an edge" frame of the notes (Part I §1); the frame is
# right-handed with respect to the outward normal, so the quarter turn
# `J u = n × u` (Part I §2) sends `e1` to `e2`.
#
# The complex encoding identifies $u = a e1 + b e2$ with $z = a + i b$. Then
# `J u = n × u = a e2 − b e1` corresponds to $i z = -b + i a$: **multiplication
# by i is the quarter turn counter-clockwise seen from outside**, and a
# rotation by θ is multiplication by `exp(iθ)` (Part I §1).
#
# Vertex frames follow the same rule with the angle-weighted vertex normal
# `n_v`: `e1` is the unit tangential projection of the edge to the first
# one-ring neighbour, `e2 = n_v × e1`.

# %%
if DEMO:
    m = TriMesh(V_tri, F_tri)
    e1, e2 = m.face_frames[0]
    n = m.face_normals[0]
    u = 2.0 * e1 + 3.0 * e2
    z = u @ e1 + 1j * (u @ e2)
    Ju = np.cross(n, u)
    print("frame", e1, e2, " z =", z, " J u ->", Ju @ e1 + 1j * (Ju @ e2), "= i z =", 1j * z)
    assert abs((Ju @ e1 + 1j * (Ju @ e2)) - 1j * z) < 1e-14          # the quarter turn is i
    assert np.allclose(np.cross(n, e1), e2, atol=1e-15) and n[2] > 0    # right-handed, outward

# %% [markdown]
# ## 5. The P1 element, derived
#
# Take a triangle with corners `p0, p1, p2` (symbols, in R³) and parametrize
# it affinely over the reference triangle `{s ≥ 0, t ≥ 0, s + t ≤ 1}`:
#
# $x(s, t) = p0 + s a + t b$,  $a = p1 - p0$, $b = p2 - p0$.
#
# The hat functions are $\varphi 0 = 1 - s - t$, $\varphi 1 = s$, $\varphi 2 = t$. Everything
# intrinsic about the triangle is in the first fundamental form
# `G = [[a·a, a·b], [a·b, b·b]]`: the area element is `√det G ds dt`, and the
# surface gradient of a function with parameter gradient $g$ is the tangent
# vector `[a b] G⁻¹ g`, so $\nabla \varphi _i \cdot  \nabla \varphi _j = g_i^\top  G^{-1} g_j$. We first derive the
# element integrals in the three symbols `g00, g01, g11` (cheap for sympy),
# then tie them to coordinates.

# %%
s, t = sp.symbols("s t", real=True)
g00, g11 = sp.symbols("g00 g11", positive=True)  # squared lengths of a and b
g01 = sp.Symbol("g01", real=True)  # a·b: negative when the angle at p0 is obtuse
Gsym = sp.Matrix([[g00, g01], [g01, g11]])
detG = Gsym.det()
root = sp.sqrt(detG)  # |a x b| = twice the area
phi = sp.Matrix([1 - s - t, s, t])
grad_ref = phi.jacobian([s, t])  # row i = parameter gradient of phi_i (constant)


def integrate_reference(f):
    """Integral of a polynomial in (s, t) over the reference triangle."""
    return sp.integrate(sp.integrate(f, (t, 0, 1 - s)), (s, 0, 1))


# Galerkin mass: ∫ φ_i φ_j dA; stiffness: ∫ ∇φ_i · ∇φ_j dA.
M_int = sp.Matrix(3, 3, lambda i, j: root * integrate_reference(phi[i] * phi[j]))
Ginv = Gsym.adjugate() / detG
K_int = sp.Matrix(
    3, 3, lambda i, j: root * integrate_reference((grad_ref[i, :] * Ginv * grad_ref[j, :].T)[0])
)
area = root / 2
assert sp.simplify(M_int - area / 12 * (sp.ones(3, 3) + sp.eye(3))) == sp.zeros(3, 3)
M_int

# %% [markdown]
# The mass matrix is `|t|/12 · [[2,1,1],[1,2,1],[1,1,2]]`: each row sums to
# $|t|/3$, so lumping it by rows gives the barycentric mass.
#
# For the stiffness, write the edge opposite corner k as the vector `e_k`
# running from corner k+1 to corner k+2: $e0 = p2 - p1 = b - a$,
# $e1 = p0 - p2 = -b$, $e2 = p1 - p0 = a$. In the (a, b) basis their dot
# products are `uᵀ G v` for coefficient vectors `u, v`. The angle θ_k at
# corner k is spanned by `p_{k+1} − p_k = e_{k+2}` and `p_{k+2} − p_k =
# −e_{k+1}`, hence `cot θ_k = −(e_{k+1} · e_{k+2}) / |a × b|`.

# %%
E_ab = [sp.Matrix([-1, 1]), sp.Matrix([0, -1]), sp.Matrix([1, 0])]  # e_k in the (a, b) basis


def dot_ab(u, v):
    return (u.T * Gsym * v)[0]


cot_int = [-dot_ab(E_ab[(k + 1) % 3], E_ab[(k + 2) % 3]) / root for k in range(3)]
# The corner vectors must really span the corner: check cot θ_0 = a·b / |a × b|.
assert sp.simplify(cot_int[0] - g01 / root) == 0

edge_form = sp.Matrix(3, 3, lambda i, j: dot_ab(E_ab[i], E_ab[j]) / (2 * root))
assert sp.simplify(K_int - edge_form) == sp.zeros(3, 3)
for k in range(3):
    i, j = (k + 1) % 3, (k + 2) % 3
    assert sp.simplify(K_int[i, j] + cot_int[k] / 2) == 0  # off-diagonal: -½ cot θ_k
    assert sp.simplify(K_int[k, k] - (cot_int[i] + cot_int[j]) / 2) == 0
assert sp.simplify(K_int * sp.ones(3, 1)) == sp.zeros(3, 1)  # constants have no energy
K_int

# %% [markdown]
# So the element stiffness is `K_ij = e_i · e_j / (4|t|)`, with off-diagonal
# entries `K_{k+1,k+2} = −½ cot θ_k` and diagonal `K_kk = ½(cot θ_{k+1} +
# cot θ_{k+2})`. Summing the elements of the two faces of an interior edge
# `(i, j)` gives `L_ij = −½(cot α_ij + cot β_ij)` and `L_ii = Σ_j ½(cot α_ij +
# cot β_ij)`: this is Eq. 11 of Part I §3 read as a matrix acting on `f`,
# `(L f)_i = Σ_j ½(cot α + cot β)(f_i − f_j)`, with the positive sign chosen
# in §3 above. The Dirichlet energy of $f$ is `½ fᵀ L f`.
#
# ```eq 11
# tex: (L f)_i = \sum_{j} \tfrac12 \left(\cot\alpha_{ij} + \cot\beta_{ij}\right) (f_i - f_j), \quad L_{ij} = \int_M \nabla\phi_i \cdot \nabla\phi_j \, dA
# code: refimpl.scalar.cotan_laplacian, refimpl._generated.p1.p1_stiffness_from_lengths
# check: identity.laplacian_constant_kernel, identity.laplacian_symmetry, identity.embedding_dirichlet_energy, parity.cotan_laplacian
# test: tests/test_scalar.py::test_dirichlet_energy_of_linear_function, tests/test_scalar.py::test_laplacian_kernel_and_symmetry, tests/test_scalar.py::test_positive_semidefinite_dense, tests/test_conventions.py::test_laplacian_sign_versus_libigl, tests/test_conventions.py::test_single_triangle_operators
# note: positive semi-definite stiffness matrix (minus igl.cotmatrix), assembled per face from the sympy-derived P1 element; the Dirichlet energy is half of f^T L f (errata E5)
# ```
#
# ### Circumcentric (Voronoi) dual areas
#
# The diagonal mass of DEC (the Hodge star on 0-forms, Part II) gives vertex k
# the signed area of the quadrilateral `p_k, m_{k,k+1}, o, m_{k,k+2}`, with
# `m` edge midpoints and $o$ the circumcenter. In parameter coordinates the
# circumcenter solves `G (s, t)ᵀ = ½ (g00, g11)ᵀ` (equal distance to the three
# corners), and signed areas scale by `√det G` from the parameter plane.

# %%
corners_ref = [sp.Matrix([0, 0]), sp.Matrix([1, 0]), sp.Matrix([0, 1])]
o_ref = Gsym.inv() * sp.Matrix([g00 / 2, g11 / 2])


def shoelace(points):
    return sum(
        (points[q][0] * points[(q + 1) % len(points)][1] - points[(q + 1) % len(points)][0] * points[q][1])
        for q in range(len(points))
    ) / 2


vor_int = []
for k in range(3):
    pk, pn, pp = corners_ref[k], corners_ref[(k + 1) % 3], corners_ref[(k + 2) % 3]
    vor_int.append(root * shoelace([pk, (pk + pn) / 2, o_ref, (pk + pp) / 2]))
l2_int = [dot_ab(e, e) for e in E_ab]
for k in range(3):
    i, j = (k + 1) % 3, (k + 2) % 3
    target = (l2_int[i] * cot_int[i] + l2_int[j] * cot_int[j]) / 8
    assert sp.simplify(vor_int[k] - target) == 0
assert sp.simplify(sum(vor_int) - area) == 0  # the three cells tile the triangle
sp.Matrix(vor_int)

# %% [markdown]
# The cell of corner k is `(|e_{k+1}|² cot θ_{k+1} + |e_{k+2}|² cot θ_{k+2}) / 8`.
# It turns negative when the angle opposite one of these edges is obtuse and
# the circumcenter leaves the triangle. Meyer et al. (2003) therefore use a
# *mixed* area: circumcentric on non-obtuse triangles, and on a triangle
# obtuse at corner k, $|t|/2$ to corner k and $|t|/4$ to each other corner.
# libigl's `MASSMATRIX_TYPE_VORONOI` is this mixed area (see
# `include/igl/massmatrix_intrinsic.cpp`: it tests `cos θ_k < 0` and switches),
# so refimpl offers both `mass_matrix(mesh, "circumcentric")` (pure
# circumcentric, the DEC star) and `mass_matrix(mesh, "mixed")` (Meyer, equal to
# libigl's), and uses the word "voronoi" for neither (the dual-area vocabulary
# of `refimpl.geometry`; errata E52).
# The switch is a rule rather than an integral; we still write it as a sympy
# `Piecewise`, so that it is emitted, with the circumcentric branch, as one
# kernel. Obtuseness at corner k is the sign of the corner dot product
# `(p_{k+1} − p_k)·(p_{k+2} − p_k)`; an exact right angle is not obtuse (as in
# libigl). The choice does not matter there: with a right angle at corner k
# the circumcenter is the midpoint of the hypotenuse, and the circumcentric
# cells are exactly $|t|/2$ for k and $|t|/4$ for the other two corners, so
# the mixed area is continuous across the obtuse threshold (the cell below
# checks this).

# %%
corner_dot_int = [-dot_ab(E_ab[(k + 1) % 3], E_ab[(k + 2) % 3]) for k in range(3)]


def mixed_rule(k, dots, circ, tri_area):
    """Meyer et al. 2003: circumcentric unless the face is obtuse somewhere."""
    others = [dots[(k + 1) % 3], dots[(k + 2) % 3]]
    return sp.Piecewise(
        (tri_area / 2, dots[k] < 0),
        (tri_area / 4, sp.Or(others[0] < 0, others[1] < 0)),
        (circ[k], True),
    )


mixed_int = [mixed_rule(k, corner_dot_int, vor_int, area) for k in range(3)]
# Right angle at corner 0 (g01 = 0): the circumcentric cells already follow the obtuse rule.
assert all(sp.simplify(vor_int[k].subs(g01, 0) - area.subs(g01, 0) * w) == 0
           for k, w in enumerate([sp.Rational(1, 2), sp.Rational(1, 4), sp.Rational(1, 4)]))
lumped_int = [sum(M_int[k, :]) for k in range(3)]  # row sums: the lumped Galerkin mass
assert all(sp.simplify(v - area / 3) == 0 for v in lumped_int)

# %% [markdown]
#
# ## 6. From parameters to coordinates
#
# With corner positions as symbols, $G$ is a matrix of dot products, and two
# polynomial identities carry the results over to R³: Lagrange's identity
# `det G = |a × b|²`, and `[a b] adj(G) g_i = (a × b) × e_i`, which makes the
# hat gradient `∇φ_i = (a × b) × e_i / |a × b|² = n × e_i / (2|t|)` — the
# formula the notes quote in Part I §2 (`∇φ_i = n × e_jk / 2|t|` with
# `e_jk` the edge opposite i, oriented by the face).

# %%
P = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"p{k}_{'xyz'[c]}", real=True))
p = [P[k, :].T for k in range(3)]
a_vec, b_vec = p[1] - p[0], p[2] - p[0]
e_vec = [p[(k + 2) % 3] - p[(k + 1) % 3] for k in range(3)]
c_vec = a_vec.cross(b_vec)
Jac = a_vec.row_join(b_vec)
G_xyz = Jac.T * Jac
to_xyz = {g00: G_xyz[0, 0], g01: G_xyz[0, 1], g11: G_xyz[1, 1]}

assert sp.expand(G_xyz.det() - c_vec.dot(c_vec)) == 0
grad_int = []
for i in range(3):
    num = Jac * G_xyz.adjugate() * grad_ref[i, :].T
    assert sp.expand(num - c_vec.cross(e_vec[i])) == sp.zeros(3, 1)
    grad_int.append(num / G_xyz.det())

# %% [markdown]
# ## 7. Emitting the kernels
#
# The integrals above, pulled back to coordinates, are what the kernels must
# compute. We print them in the algebraically equal form that floating point
# prefers: areas from the cross product (not from `det G`, whose two terms
# cancel on thin triangles), stiffness from dot products of edge vectors.
# `DERIVED` keeps the integrals themselves (through $G$), so
# `tests/test_codegen.py` can evaluate both at random triangles and compare.
#
# Kernel input, for all of them: $P$, shape `(nT, 3, 3)`, the corner positions
# `P[t, k] = V[F[t, k]]` (length units).

# %%
# The kernels name the three edge vectors once (e_k = p_{k+2} - p_{k+1}) and
# are written in them; a × b = e2 × (-e1) = e1 × e2.
E = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"e{k}_{'xyz'[c]}", real=True))
ev = [E[k, :].T for k in range(3)]
edge_defs = tuple((E[k, c], e_vec[k][c]) for k in range(3) for c in range(3))
n2 = ev[1].cross(ev[2])  # twice the area times the unit normal
cc = n2.dot(n2)
dbl_area = sp.sqrt(cc)
K_emit = sp.Matrix(3, 3, lambda i, j: ev[i].dot(ev[j]) / (2 * dbl_area))
M_emit = dbl_area / 24 * (sp.ones(3, 3) + sp.eye(3))
G_emit = sp.Matrix(3, 3, lambda i, c: n2.cross(ev[i])[c] / cc)
cot_emit = [-ev[(k + 1) % 3].dot(ev[(k + 2) % 3]) / dbl_area for k in range(3)]
corner_dot_emit = [-ev[(k + 1) % 3].dot(ev[(k + 2) % 3]) for k in range(3)]
V_list = [
    (ev[(k + 1) % 3].dot(ev[(k + 1) % 3]) * cot_emit[(k + 1) % 3]
     + ev[(k + 2) % 3].dot(ev[(k + 2) % 3]) * cot_emit[(k + 2) % 3]) / 8
    for k in range(3)
]
X_emit = sp.Array([mixed_rule(k, corner_dot_emit, V_list, dbl_area / 2) for k in range(3)])
B_emit = sp.Array([dbl_area / 6] * 3)
V_emit = sp.Array(
    [
        (ev[(k + 1) % 3].dot(ev[(k + 1) % 3]) * cot_emit[(k + 1) % 3]
         + ev[(k + 2) % 3].dot(ev[(k + 2) % 3]) * cot_emit[(k + 2) % 3]) / 8
        for k in range(3)
    ]
)

# %% [markdown]
# Each kernel is declared with the docstring a reader of `refimpl/_generated/` sees: what it
# integrates, its shape and units, and the equation of the notes it stands for. `DERIVED`
# keeps the integrals as derived above, for `tests/test_codegen.py`.

# %%
DERIVED = {
    "p1_stiffness": K_int.subs(to_xyz),
    "p1_mass": M_int.subs(to_xyz),
    "p1_hat_gradients": sp.Matrix(3, 3, lambda i, c: grad_int[i][c]),
    "circumcentric_areas": sp.Array([v.subs(to_xyz) for v in vor_int]),
    "mixed_voronoi_areas": sp.Array([v.subs(to_xyz) for v in mixed_int]),
    "p1_lumped_mass": sp.Array([v.subs(to_xyz) for v in lumped_int]),
}

corners = emit.ArrayInput(
    "P", P, "Corner positions, P[t, k] = V[F[t, k]], corners counter-clockwise\n"
    "seen from outside. Length units."
)
KERNELS = [
    emit.Kernel(
        "p1_stiffness", K_emit, (corners,),
        "Element stiffness K[t, i, j] = ∫_t ∇φ_i · ∇φ_j dA of the P1 hat functions\n"
        "(dimensionless). Off-diagonal K[t, k+1, k+2] = -cot(θ_k)/2, diagonal\n"
        "positive; rows sum to 0. Summed over faces it is the positive\n"
        "semi-definite cotan Laplacian of notes Part I Eq. 11.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "p1_mass", M_emit, (corners,),
        "Element Galerkin mass M[t, i, j] = ∫_t φ_i φ_j dA = |t|(1 + δ_ij)/12\n"
        "(area units).",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "p1_hat_gradients", G_emit, (corners,),
        "Gradient of the hat function of corner i, G[t, i] = n × e_i / (2|t|) with\n"
        "e_i = P[t, i+2] - P[t, i+1] (notes Part I §2); world vectors in the\n"
        "plane of t, units 1/length.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "circumcentric_areas", V_emit, (corners,),
        "Signed circumcentric (Voronoi) area of corner k inside t,\n"
        "(|e_{k+1}|² cot θ_{k+1} + |e_{k+2}|² cot θ_{k+2}) / 8 (area units);\n"
        "negative parts appear on obtuse triangles. Row sums equal |t|.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "mixed_voronoi_areas", X_emit, (corners,),
        "Mixed Voronoi area of corner k inside t (Meyer et al. 2003; libigl's\n"
        "MASSMATRIX_TYPE_VORONOI): circumcentric if t has no obtuse angle, else\n"
        "|t|/2 to the obtuse corner and |t|/4 to the others (area units, > 0).\n"
        "Row sums equal |t|.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "p1_lumped_mass", B_emit, (corners,),
        "Row sums of the Galerkin element mass, |t|/3 for each corner: the\n"
        "barycentric (lumped) vertex area inside t (area units).",
        intermediates=edge_defs,
    ),
]

# %% [markdown]
# The stiffness is intrinsic: it depends on the triangle only through its
# metric. With squared edge lengths `ℓ_k = e_k · e_k` and $e0 + e1 + e2 = 0$,
# every dot product is a combination of them, `e_i · e_j = (ℓ_k − ℓ_i − ℓ_j)/2`
# for `{i, j, k} = {0, 1, 2}`, so `K_ij = e_i · e_j / (4|t|)` needs nothing but
# the three `ℓ_k` and the area. This is the form `refimpl.scalar` assembles
# from: the mesh has both arrays cached, so the Laplacian costs a few array
# operations per face instead of a second pass over the corner positions.
# We check the identity on the (a, b) parametrization of §5 (where
# `ℓ_0 = g00 − 2 g01 + g11`, `ℓ_1 = g11`, `ℓ_2 = g00`), and Heron's formula
# `16|t|² = 2(ℓ0ℓ1 + ℓ1ℓ2 + ℓ2ℓ0) − (ℓ0² + ℓ1² + ℓ2²)` along with it.

# %%
L2 = sp.Matrix(1, 3, lambda _, k: sp.Symbol(f"l2_{k}", positive=True))
A_t = sp.Symbol("A", positive=True)


def edot_lengths(i, j):
    """e_i . e_j from squared lengths (e0 + e1 + e2 = 0)."""
    return L2[i] if i == j else (L2[3 - i - j] - L2[i] - L2[j]) / 2


K_len = sp.Matrix(3, 3, lambda i, j: edot_lengths(i, j) / (4 * A_t))
len_ab = {L2[k]: dot_ab(E_ab[k], E_ab[k]) for k in range(3)}
for i in range(3):
    for j in range(3):
        assert sp.expand(edot_lengths(i, j).subs(len_ab) - dot_ab(E_ab[i], E_ab[j])) == 0
heron = 2 * (L2[0] * L2[1] + L2[1] * L2[2] + L2[2] * L2[0]) - sum(x**2 for x in L2)
assert sp.expand(heron.subs(len_ab) - 4 * detG) == 0  # 16|t|^2 = 4 det G
assert sp.simplify(K_len.subs(len_ab).subs(A_t, root / 2) - K_int) == sp.zeros(3, 3)
DERIVED["p1_stiffness_from_lengths"] = K_int.subs(to_xyz)  # same integral, other inputs
KERNELS.append(
    emit.Kernel(
        "p1_stiffness_from_lengths", K_len,
        (emit.ArrayInput("L2", sp.Array([L2[k] for k in range(3)]),
                         "Squared lengths of the edges opposite the corners,\n"
                         "L2[t, k] = |p_{k+2} - p_{k+1}|^2 (length² units)."),
         emit.ArrayInput("area", A_t, "Triangle areas |t| (length² units), e.g. from\n"
                         "the cross product, which stays accurate on thin triangles.")),
        "Element stiffness K[t, i, j] = ∫_t ∇φ_i · ∇φ_j dA from the metric alone:\n"
        "K_ij = e_i · e_j / (4|t|) with e_i · e_j = (ℓ_k − ℓ_i − ℓ_j)/2 (dimensionless).\n"
        "Equal to p1_stiffness on the embedded triangle; summed over faces it is the\n"
        "positive semi-definite cotan Laplacian of notes Part I Eq. 11.",
    )
)

# %% [markdown]
# The dual-area kernels are metric too. The dot product of the two edges that
# leave corner k is `d_k = (p_{k+1} − p_k)·(p_{k+2} − p_k) = −e_{k+1}·e_{k+2}
# = (ℓ_{k+1} + ℓ_{k+2} − ℓ_k)/2` (the law of cosines), its cotangent is
# $d_k / (2|t|)$, so the circumcentric cell of corner k becomes
# `(ℓ_{k+1} d_{k+1} + ℓ_{k+2} d_{k+2}) / (16|t|)`, and the obtuse test of the
# mixed rule is the sign of `d_k`. Feeding `mixed_rule` these pieces gives the
# mixed area of Meyer et al. (2003) from the cached squared lengths and areas,
# with no second gather of corner positions (`refimpl.scalar` uses these two
# kernels for `"circumcentric"` and `"mixed"`). We check the pieces on the (a, b)
# parametrization: the length form of `d_k` equals the corner dot product of
# §5 and the length form of each cell equals the circumcentric integral, so the
# rule, applied to equal arguments, gives equal areas.

# %%
corner_dot_len = [(L2[(k + 1) % 3] + L2[(k + 2) % 3] - L2[k]) / 2 for k in range(3)]
vor_len = [
    (L2[(k + 1) % 3] * corner_dot_len[(k + 1) % 3] + L2[(k + 2) % 3] * corner_dot_len[(k + 2) % 3])
    / (16 * A_t)
    for k in range(3)
]
for k in range(3):
    assert sp.expand(corner_dot_len[k].subs(len_ab) - corner_dot_int[k]) == 0
    assert sp.simplify(vor_len[k].subs(len_ab).subs(A_t, root / 2) - vor_int[k]) == 0
mixed_len = [mixed_rule(k, corner_dot_len, vor_len, A_t) for k in range(3)]
# same integrals as the coordinate kernels, other inputs
DERIVED["circumcentric_areas_from_lengths"] = DERIVED["circumcentric_areas"]
DERIVED["mixed_voronoi_areas_from_lengths"] = DERIVED["mixed_voronoi_areas"]
metric_inputs = (
    emit.ArrayInput("L2", sp.Array([L2[k] for k in range(3)]),
                    "Squared lengths of the edges opposite the corners,\n"
                    "L2[t, k] = |p_{k+2} - p_{k+1}|^2 (length² units)."),
    emit.ArrayInput("area", A_t, "Triangle areas |t| > 0 (length² units), e.g. from\n"
                    "the cross product, which stays accurate on thin triangles."),
)
KERNELS += [
    emit.Kernel(
        "circumcentric_areas_from_lengths", sp.Array(vor_len), metric_inputs,
        "Signed circumcentric (Voronoi) area of corner k inside t from the metric,\n"
        "(ℓ_{k+1} d_{k+1} + ℓ_{k+2} d_{k+2}) / (16|t|) with the corner dot products\n"
        "d_k = (ℓ_{k+1} + ℓ_{k+2} − ℓ_k)/2 (area units); equal to\n"
        "circumcentric_areas on the embedded triangle (the DEC star ⋆0, notes\n"
        "Part II). Negative parts appear on obtuse triangles; rows sum to |t|.",
    ),
    emit.Kernel(
        "mixed_voronoi_areas_from_lengths", sp.Array(mixed_len), metric_inputs,
        "Mixed Voronoi area of corner k inside t from the metric (Meyer et al.\n"
        "2003; libigl's MASSMATRIX_TYPE_VORONOI): circumcentric if no corner dot\n"
        "product d_k = (ℓ_{k+1} + ℓ_{k+2} − ℓ_k)/2 is negative, else |t|/2 to the\n"
        "obtuse corner and |t|/4 to the others (area units, > 0; an exact right\n"
        "angle, d_k = 0, is not obtuse). Equal to mixed_voronoi_areas on the\n"
        "embedded triangle; rows sum to |t|.",
    ),
]

result = emit.publish(
    "p1",
    KERNELS,
    chapter=CHAPTER,
    cell="7. Emitting the kernels",
    doc="P1 (piecewise-linear) element kernels on triangles: stiffness, Galerkin and lumped\n"
    "mass, hat-function gradients, circumcentric and mixed Voronoi areas. Derived in\n"
    "chapters/00_conventions.py §5-6.",
)
print(("wrote " + str(result.path)) if result.written else ("checked refimpl/_generated/" + result.path.name),
      "" if result.written else f"(up to date: {result.up_to_date})")

# %% [markdown]
# ## 8. The kernels at work
#
# The right isosceles triangle `(0,0,0), (1,0,0), (0,1,0)` has cotangents
# `(0, 1, 1)` at its corners, so its Laplacian is
# `[[1, −½, −½], [−½, ½, 0], [−½, 0, ½]]` and its Galerkin mass is
# `(1/24)·[[2,1,1],[1,2,1],[1,1,2]]`. On a real mesh we compare with libigl.

# %%
if DEMO:
    import time
    from pathlib import Path

    from refimpl import scalar

    m = TriMesh(V_tri, F_tri)
    print(refimpl.cotan_laplacian(m).toarray(), "\n", refimpl.mass_matrix(m, "galerkin").toarray() * 24)
    assert np.allclose(refimpl.cotan_laplacian(m).toarray(), L_hand, atol=1e-15)
    assert np.allclose(refimpl.mass_matrix(m, "galerkin").toarray() * 24, np.ones((3, 3)) + np.eye(3), atol=1e-14)

    from refimpl import corpus

    spot = corpus.find("spot.obj")
    if corpus.have("spot.obj", section="spot.obj: comparison with libigl"):
        ms = TriMesh.from_file(spot)
        t0 = time.perf_counter()
        L = refimpl.cotan_laplacian(ms)
        t1 = time.perf_counter()
        L_igl = -igl.cotmatrix(ms.V, ms.F)
        t2 = time.perf_counter()
        print(f"spot: |L + igl.cotmatrix| / |L| = {abs(L - L_igl).max() / abs(L).max():.1e}")
        assert abs(L - L_igl).max() / abs(L).max() < 1e-13   # the same matrix to round-off
        for kind, igl_kind in (("barycentric", igl.MASSMATRIX_TYPE_BARYCENTRIC),
                               ("mixed", igl.MASSMATRIX_TYPE_VORONOI)):
            M = refimpl.mass_matrix(ms, kind)
            M_igl = igl.massmatrix(ms.V, ms.F, igl_kind)
            print(f"  mass {kind:12s} max rel. difference to libigl:",
                  f"{abs(M - M_igl).max() / abs(M).max():.1e}")
            assert abs(M - M_igl).max() / abs(M).max() < 1e-13

# %% [markdown]
# ## 9. A mesh without positions: the flat torus
#
# Everything the cotan Laplacian of Eq. 11 (Part I) and the DEC operators of
# Part II use is *metric*: edge lengths, and from them areas (Heron), angles,
# cotangents and dual areas. §7 emitted the stiffness in that form. So a mesh
# can be handed over as connectivity plus one length per canonical edge,
# `TriMesh.from_lengths(F, lengths)`, with no vertex positions at all. Such an
# intrinsic mesh refuses (with `IntrinsicMeshError`) anything that needs an
# embedding: $V$, normals, world-space frames.
#
# The flat torus, the quotient of the plane by a lattice, needs exactly this:
# it is flat everywhere, so every angle defect is zero, but no simple
# polyhedron in R³ realizes it isometrically. `refimpl.families.flat_torus`
# builds an n × n periodic grid of the lattice spanned by (a, 0) and
# (shear, b), cuts each cell along a diagonal and reads the lengths off the
# lattice. Its Laplace–Beltrami eigenvalues are known in closed form,
# 4π²(k²/a² + l²/b²) for a rectangular lattice, and its harmonic 1-forms
# (Part II, Eq. 19) are the constant forms dx and dy: two of them, as the genus
# is 1. Below, the defects vanish to rounding and the lowest eigenvalues
# approach the exact ones as the grid is refined.

# %%
if DEMO:
    import scipy.sparse.linalg as sla

    from refimpl import edge, families
    from refimpl.errors import IntrinsicMeshError

    from refimpl import plotting

    a, b = 1.0, 0.8
    exact = 4 * np.pi**2 * np.array([1 / a**2, 1 / a**2, 1 / b**2, 1 / b**2])
    hs, errs = [], []
    for n in (8, 16, 32, 64):
        ft = families.flat_torus(n, n, a, b)
        L = refimpl.cotan_laplacian(ft)
        M = refimpl.mass_matrix(ft, "galerkin")
        lam = np.sort(sla.eigsh(L.tocsc(), k=8, M=M.tocsc(), sigma=-1.0,
                                return_eigenvectors=False))[1:5]
        hs.append(ft.mean_edge_length)
        errs.append(np.abs(lam - exact) / exact)
        print(f"n={n:3d} h={ft.mean_edge_length:.4f} max|K|={np.abs(ft.angle_defects).max():.1e}",
              "rel. error of λ1..λ4:", " ".join(f"{e:.2e}" for e in errs[-1]))
        assert np.abs(ft.angle_defects).max() < 1e-13    # flat: every angle defect vanishes
    errs = np.array(errs)
    rates = plotting.convergence_plot(hs, {"λ = 4π²/a² (pair)": (errs[:, :2].max(axis=1), 2),
                                           "λ = 4π²/b² (pair)": (errs[:, 2:].max(axis=1), 2)},
                                      "00_flat_torus.png", title="Flat torus: P1 eigenvalues, exact 4π²(k²/a² + l²/b²)",
                                      ylabel="relative eigenvalue error")
    assert all(abs(r - 2) < 0.15 for r in rates.values()), rates   # P1 eigenvalues: second order
    assert edge.harmonic_dimension(ft) == 2 * ft.genus == 2
    print(ft, "harmonic dimension", edge.harmonic_dimension(ft))
    try:
        ft.V
    except IntrinsicMeshError as exc:
        print("ft.V ->", type(exc).__name__)
