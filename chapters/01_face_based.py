# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 01 · Face-based vector fields (Part I, §1–§4)
#
# The simplest discrete tangent field stores one vector per triangle. Inside a
# flat triangle "tangent" is unambiguous, so nothing has to be interpolated
# across the hinges of the surface. The price is that the field jumps from one
# face to the next, and every derivative must be read in a weak (integrated)
# sense. This chapter builds, in order,
#
# 1. the encoding of a face vector (world vector, frame coordinates, complex
#    number) and the area-weighted inner product of Eq. 7;
# 2. two scalar spaces whose gradients are face fields: vertex hats (conforming,
#    one value per vertex) and Crouzeix–Raviart functions (non-conforming, one
#    value per edge midpoint), with the quarter turn $J$ and the averaging
#    operator $A$ between them;
# 3. divergence and curl per edge (Eq. 8) and per vertex (Eq. 9), the two
#    Laplacians (Eq. 10, 11) and the relations of Eq. 12;
# 4. the Hodge–Helmholtz decomposition with *mixed* elements (Eq. 13, 14), the
#    harmonic fields, boundary conditions, the "unified bases" pitfall and the
#    de Rham vector Laplacian (Eq. 15).
#
# Equation numbers refer to the course notes *Vector Field Processing on
# Triangle Meshes* (de Goes, Desbrun, Tong, SIGGRAPH Asia 2015); the factor and
# sign decisions we had to make are in `chapters/errata.md` (E1, E1b, E6–E9).
# Implementation: `refimpl/face/`; tests: `tests/test_face_*.py`; suite checks:
# `verification/checks/face.py`.
#
# `tools/regen.py` runs this file with `REFIMPL_CODEGEN_ONLY=1`: then only the
# derivation of the Crouzeix–Raviart element (§2) and the emitter run.

# %% [markdown]
# **Learning goals.** Piecewise-constant face fields, the P1 and Crouzeix–Raviart
# gradients, divergence and curl, the Hodge–Helmholtz decomposition with mixed elements
# and the harmonic dimension 2g.
#
# **Prerequisites.** Chapter 00 · Conventions (P1 element, cotan Laplacian); notes Part I
# §1–4.
#
# **Time.** Reading about 34 minutes (2839 words of prose at 120 words a minute and 319 lines
# of code at 30 a minute); running it takes about 22 s without the mesh corpus and 45 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** E06 The P1 gradient, constant per face (8 points, §2); E07 The
# Crouzeix–Raviart gradient and the Hodge–Helmholtz decomposition (8 points, §4); E08
# Crouzeix–Raviart stiffness and mass (Eq. 10) (6 points, §3). About 45 minutes each; list
# and hints in `docs/exercises.md`, grading with `python -m verification grade`.

# %%
import sympy as sp

from refimpl.codegen import emit

CHAPTER = "chapters/01_face_based.py"
DEMO = not emit.codegen_only()

if DEMO:
    import time
    from pathlib import Path

    import numpy as np

    import refimpl
    from refimpl import TriMesh, families
    from refimpl import face

    np.set_printoptions(precision=4, suppress=True)
    from refimpl.corpus import folder, have

    MESHES = folder()  # the mesh corpus, wherever refimpl.corpus finds each file

# %% [markdown]
# ## 1. One vector per face
#
# refimpl keeps a face field as an `(nF, 3)` array of world vectors lying in the
# planes of their faces. Two coordinates are enough to describe such a vector
# once a frame is fixed; we use the frame of chapter 00 (`e1` along the edge
# from corner 0 to corner 1, `e2 = n × e1`), and the complex number
# `z = ⟨u, e1⟩ + i ⟨u, e2⟩`. Multiplying by `exp(iθ)` turns the vector by $\theta$
# counter-clockwise seen from outside (the display after "Vectors as complex
# numbers" in §1), and the quarter turn `J u = n × u` is multiplication by $i$.
#
# Fields are compared with the inner product of Eq. 7: the face-wise dot
# product weighted by the face area, `⟨⟨u, v⟩⟩ = Σ_t |t| ⟨u_t, v_t⟩`. As a
# matrix on the flattened `(3 nF,)` layout (row `3 f + c` holds component `c`
# of face $f$) it is `M_F = diag(|t|, |t|, |t|, …)`: `face.face_mass(mesh)`.
#
# ```eq 7
# tex: \langle\langle \mathbf{u}, \mathbf{v} \rangle\rangle = \sum_t \langle \mathbf{u}_t, \mathbf{v}_t \rangle \, |t| = \mathbf{u}^\top M_F \mathbf{v}
# code: refimpl.face.inner_product, refimpl.face.face_mass, refimpl.face.frame_mass
# test: tests/test_face_frames.py::test_sparse_layouts_agree_with_arrays
# note: area-weighted L2 inner product of face fields; M_F acts on the flattened (3 nF,) layout, frame_mass on 2 nF frame coordinates
# ```

# %%
if DEMO:
    m = families.icosphere(1)
    rng = np.random.default_rng(0)
    u = face.tangent_projection(m, rng.normal(size=(m.n_faces, 3)))
    z = face.to_complex(m, u)
    back = face.from_complex(m, 1j * z)
    err_J = np.abs(back - face.rotate(m, u)).max()
    uu, uMu = face.inner_product(m, u, u), u.ravel() @ (face.face_mass(m) @ u.ravel())
    print("J u == from_complex(i z):", f"{err_J:.1e}", f"\n<<u, u>> = {uu:.12f} = {uMu:.12f}")
    assert err_J < 50 * np.finfo(float).eps * np.abs(u).max()    # i z is the quarter turn n x u
    assert abs(uu - uMu) < 50 * np.finfo(float).eps * uu         # Eq. 7 is the matrix M_F

# %% [markdown]
# ## 2. Two scalar spaces and their gradients
#
# **Hats.** A vertex function is interpolated linearly with the hat functions
# $\varphi _i$; its gradient is constant per face, `∇φ_i = n × e_i / (2|t|)` with `e_i`
# the edge opposite $i$, oriented by the face (chapter 00 derived it). Values at
# shared edges agree from both sides: the space is *conforming*.
#
# **Crouzeix–Raviart (CR).** An edge function stores the value at each edge
# midpoint and is linear per face. Inside triangle $t$, the basis function of
# local edge $k$ (opposite corner $k$) is `ψ_k = 1 − 2 φ_k`: it is 1 at the
# midpoint of edge $k$ and 0 at the two other midpoints. Neighbouring faces
# agree only at the midpoint, so the space is *non-conforming*. Its gradient is
# `∇ψ_k = −2 ∇φ_k` — the identity `∇φ_i = −½ ∇ψ_jk` of §2.
#
# We derive the CR element from the reference triangle exactly as chapter 00
# did for P1: first in terms of the first fundamental form $G$, then in edge
# vectors for the emitted kernels.

# %%
s, t = sp.symbols("s t", real=True)
g00, g01, g11 = sp.symbols("g00 g01 g11", positive=True)
Gsym = sp.Matrix([[g00, g01], [g01, g11]])
detG = Gsym.det()
root = sp.sqrt(detG)  # |a × b| = twice the area
phi = sp.Matrix([1 - s - t, s, t])
psi = sp.Matrix([1 - 2 * phi[k] for k in range(3)])  # CR basis of local edge k (opposite corner k)
grad_phi_ref = phi.jacobian([s, t])
grad_psi_ref = psi.jacobian([s, t])
Ginv = Gsym.adjugate() / detG


def integrate_reference(f):
    """Integral of a polynomial in (s, t) over the reference triangle."""
    return sp.integrate(sp.integrate(f, (t, 0, 1 - s)), (s, 0, 1))


# ψ_k is 1 at the midpoint of edge k and 0 at the other two midpoints.
corners_ref = [sp.Matrix([0, 0]), sp.Matrix([1, 0]), sp.Matrix([0, 1])]
mid = [(corners_ref[(k + 1) % 3] + corners_ref[(k + 2) % 3]) / 2 for k in range(3)]
for k in range(3):
    for j in range(3):
        assert psi[k].subs({s: mid[j][0], t: mid[j][1]}) == (1 if j == k else 0)
# ψ_ij = φ_i + φ_j − φ_k, and ∇φ_k = −½ ∇ψ_k (the identity of §2)
for k in range(3):
    i, j = (k + 1) % 3, (k + 2) % 3
    assert sp.expand(psi[k] - (phi[i] + phi[j] - phi[k])) == 0
    assert grad_phi_ref[k, :] == -grad_psi_ref[k, :] / 2

M_cr_int = sp.Matrix(3, 3, lambda a, b: root * integrate_reference(psi[a] * psi[b]))
K_cr_int = sp.Matrix(
    3, 3, lambda a, b: root * integrate_reference((grad_psi_ref[a, :] * Ginv * grad_psi_ref[b, :].T)[0])
)
K_p1_int = sp.Matrix(
    3, 3, lambda a, b: root * integrate_reference((grad_phi_ref[a, :] * Ginv * grad_phi_ref[b, :].T)[0])
)
area = root / 2
# The CR mass is diagonal: the midpoint rule is exact for quadratics on a triangle.
assert sp.simplify(M_cr_int - area / 3 * sp.eye(3)) == sp.zeros(3, 3)
# ... and the stiffness is four times the P1 stiffness (∇ψ = −2∇φ).
assert sp.simplify(K_cr_int - 4 * K_p1_int) == sp.zeros(3, 3)
# ∫_t ψ_k dA = |t|/3: the "lumped edge area" a_ij of the Notations is the CR row sum.
assert sp.simplify(root * integrate_reference(psi[0]) - area / 3) == 0
M_cr_int

# %% [markdown]
# Two facts fall out. The CR mass matrix is **diagonal**, $|t|/3$ per edge and
# face, so summed over the two faces of an edge it is exactly the lumped edge
# area `a_ij` of the Notations (one third of the incident areas). And the CR
# stiffness is `4 ×` the P1 stiffness: its off-diagonal entry between local
# edges $a$ and $b$ is `−2 cot θ_c`, `c` the corner where they meet, which is
# Eq. 10 read as a matrix (positive semi-definite, like Eq. 11).
#
# ```eq 10
# tex: [\Delta f]_{ij} = \sum_{t_{ijk} \supset e_{ij}} 2\cot\alpha_{ijk}\,(f_{ij} - f_{jk}) + 2\cot\alpha_{kij}\,(f_{ij} - f_{ki}), \quad L_e = G_{cr}^\top M_F G_{cr}
# code: refimpl.face.cr_laplacian, refimpl._generated.cr.cr_stiffness, refimpl.face.cr_gradient_operator
# check: face.cr_laplacian_galerkin, parity.cr_laplacian, face.cr_sphere_spectrum
# test: tests/test_face_operators.py::test_laplacians_eq10_eq11_eq12, tests/test_face_operators.py::test_libigl_parity, tests/test_face_codegen.py::test_cr_kernels_hand_values
# note: Crouzeix-Raviart stiffness, positive semi-definite; four times the P1 element stiffness since the CR gradient is -2 times the hat gradient
# ```
#
# In edge vectors `e_k = p_{k+2} − p_{k+1}` (chapter 00): `K_ab = e_a·e_b / |t|`,
# `M_ab = |t| δ_ab / 3`, `∇ψ_k = −(a × b) × e_k / |a × b|² · 2 = −n × e_k / |t|`.

# %%
P = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"p{k}_{'xyz'[c]}", real=True))
p = [P[k, :].T for k in range(3)]
a_vec, b_vec = p[1] - p[0], p[2] - p[0]
e_vec = [p[(k + 2) % 3] - p[(k + 1) % 3] for k in range(3)]
Jac = a_vec.row_join(b_vec)
G_xyz = Jac.T * Jac
to_xyz = {g00: G_xyz[0, 0], g01: G_xyz[0, 1], g11: G_xyz[1, 1]}
c_vec = a_vec.cross(b_vec)
grad_psi_int = []
for k in range(3):
    num = Jac * G_xyz.adjugate() * grad_psi_ref[k, :].T
    assert sp.expand(num + 2 * c_vec.cross(e_vec[k])) == sp.zeros(3, 1)
    grad_psi_int.append(num / G_xyz.det())

E = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"e{k}_{'xyz'[c]}", real=True))
ev = [E[k, :].T for k in range(3)]
edge_defs = tuple((E[k, c], e_vec[k][c]) for k in range(3) for c in range(3))
n2 = ev[1].cross(ev[2])  # = a × b: twice the area times the unit normal
cc = n2.dot(n2)
dbl_area = sp.sqrt(cc)
K_emit = sp.Matrix(3, 3, lambda a, b: 2 * ev[a].dot(ev[b]) / dbl_area)
M_emit = dbl_area / 6 * sp.eye(3)
G_emit = sp.Matrix(3, 3, lambda k, c: -2 * n2.cross(ev[k])[c] / cc)

# %% [markdown]
# The three CR kernels as the emitter prints them, each with its docstring (shape, units,
# equation); `DERIVED` keeps the integrals from the reference triangle for the tests.

# %%
DERIVED = {
    "cr_stiffness": K_cr_int.subs(to_xyz),
    "cr_mass": M_cr_int.subs(to_xyz),
    "cr_gradients": sp.Matrix(3, 3, lambda k, c: grad_psi_int[k][c]),
}

corners = emit.ArrayInput(
    "P", P, "Corner positions, P[t, k] = V[F[t, k]], corners counter-clockwise\n"
    "seen from outside. Length units."
)
KERNELS = [
    emit.Kernel(
        "cr_stiffness", K_emit, (corners,),
        "Crouzeix-Raviart element stiffness K[t, a, b] = ∫_t ∇ψ_a · ∇ψ_b dA\n"
        "(dimensionless), ψ_k = 1 - 2φ_k the basis of local edge k (opposite\n"
        "corner k). Off-diagonal K[t, a, b] = -2 cot θ_c (c the corner where edges\n"
        "a and b meet); rows sum to 0. Summed over faces it is the positive\n"
        "semi-definite edge Laplacian of notes Part I Eq. 10.",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "cr_mass", M_emit, (corners,),
        "Crouzeix-Raviart element mass M[t, a, b] = ∫_t ψ_a ψ_b dA = |t| δ_ab / 3\n"
        "(area units; diagonal).",
        intermediates=edge_defs,
    ),
    emit.Kernel(
        "cr_gradients", G_emit, (corners,),
        "Gradient of the Crouzeix-Raviart basis of local edge k,\n"
        "G[t, k] = ∇ψ_k = -2 ∇φ_k = -n × e_k / |t| with e_k = P[t, k+2] - P[t, k+1]\n"
        "(notes Part I §2, ∇φ_i = -½ ∇ψ_jk); world vectors in the plane of t,\n"
        "units 1/length.",
        intermediates=edge_defs,
    ),
]

result = emit.publish(
    "cr",
    KERNELS,
    chapter=CHAPTER,
    cell="2. Two scalar spaces and their gradients",
    doc="Crouzeix-Raviart (edge-midpoint, non-conforming P1) element kernels on triangles:\n"
    "stiffness, mass and basis gradients. Derived in chapters/01_face_based.py §2.",
)
print(("wrote " + str(result.path)) if result.written else ("checked refimpl/_generated/" + result.path.name),
      "" if result.written else f"(up to date: {result.up_to_date})")

# %% [markdown]
# The kernels at work, against hand values and libigl. On the right isosceles
# triangle (legs 1) the three CR gradients are `(2, 2, 0)`, `(−2, 0, 0)`,
# `(0, −2, 0)` (edges opposite corners 0, 1, 2), the mass is `I/6` and the
# stiffness has `−2 cot 45° = −2` between the two legs' neighbours. libigl's
# `crouzeix_raviart_cotmatrix` numbers edges its own way (`igl.unique_edge_map`);
# after mapping its edges to our canonical ones it agrees to round-off — and,
# unlike `igl.cotmatrix`, it is already positive semi-definite, so it is *not*
# negated. `igl.grad` stacks the x, y, z blocks (row `c·nF + f`); we use row
# `3f + c`, the layout of `u.ravel()` for an `(nF, 3)` field.

# %%
if DEMO:
    import igl
    import scipy.sparse as sps

    P_tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    from refimpl._generated import cr as cr_kernels

    gpsi, Kcr = cr_kernels.cr_gradients(P_tri)[0], cr_kernels.cr_stiffness(P_tri)[0]
    print("grad psi:\n", gpsi, "\nCR stiffness:\n", Kcr)
    # By hand on the unit right triangle: psi of the edge opposite corner i is 1 - 2 phi_i, so its
    # gradient is -2 grad phi_i, and the stiffness is |t| <grad psi_a, grad psi_b> with |t| = 1/2.
    grad_phi = np.array([[-1.0, -1, 0], [1, 0, 0], [0, 1, 0]])
    assert np.allclose(gpsi, -2 * grad_phi, atol=1e-14)
    assert np.allclose(Kcr, 0.5 * (2 * grad_phi) @ (2 * grad_phi).T, atol=1e-14)

    def igl_edge_map(m, uE):
        s_ = np.sort(uE, axis=1)
        key = s_[:, 0] * m.n_vertices + s_[:, 1]
        perm = np.searchsorted(m.edges[:, 0] * m.n_vertices + m.edges[:, 1], key)
        return sps.csr_matrix((np.ones(len(perm)), (perm, np.arange(len(perm)))), shape=(m.n_edges,) * 2)

    rows_par = []
    for name in ("decimated-knight.off", "kitten.obj", "eight.off", "camelhead.off"):
        if not have(name, section='§2 parity with libigl'):
            continue
        m = TriMesh.from_file(MESHES / name)
        V_, F_ = np.array(m.V), np.array(m.F)
        _, uE, EMAP = igl.unique_edge_map(F_)[:3]
        Pm = igl_edge_map(m, uE)
        Le, Me = face.cr_laplacian(m), face.cr_mass_matrix(m)
        Li = Pm @ igl.crouzeix_raviart_cotmatrix(V_, F_, uE, EMAP) @ Pm.T
        Mi = Pm @ igl.crouzeix_raviart_massmatrix(V_, F_, uE, EMAP) @ Pm.T
        nF_ = m.n_faces
        Gi = igl.grad(V_, F_).tocsr()[(np.arange(3 * nF_) % 3) * nF_ + np.arange(3 * nF_) // 3]
        G = face.gradient_operator(m)
        rows_par.append((name, abs(G - Gi).max() / abs(G).max(), abs(Le - Li).max() / abs(Le).max(),
                         abs(Me - Mi).max() / abs(Me).max()))
    print(f"{'mesh':22s} {'grad':>9s} {'CR lap':>9s} {'CR mass':>9s}   (max rel. difference to libigl)")
    for r_ in rows_par:
        print(f"{r_[0]:22s} {r_[1]:9.1e} {r_[2]:9.1e} {r_[3]:9.1e}")
    # Same matrices up to round-off: relative differences a few hundred ulps at most (the CR
    # Laplacian of camelhead sums cotangents of needle triangles, hence its larger residue).
    assert not rows_par or max(max(r_[1:]) for r_ in rows_par) < 1e-11  # none: all skipped above

# %% [markdown]
# **Averaging.** A vertex function $f$ and the edge function `(f_i + f_j)/2`
# are the *same* piecewise-linear function: on each face the two linear
# interpolants agree at the three midpoints. So the averaging operator has
# entries ½ (errata E1 — the notes print 1), and `G_cr A = G` holds exactly.
#
# **J and rotated gradients.** `J u = n × u` turns a face vector a quarter turn
# counter-clockwise. Rotated gradients $J\nabla f$ are the level-set-following
# "stream" fields; for a conforming $f$ they are tangent to the level lines.

# %%
if DEMO and have('kitten.obj', section='§2 G_cr A = G on kitten'):
    m = TriMesh.from_file(MESHES / "kitten.obj")
    G, Gcr, A = face.gradient_operator(m), face.cr_gradient_operator(m), face.averaging_operator(m)
    e_avg = abs(Gcr @ A - G).max() / abs(G).max()
    e_half = np.abs(face.hat_gradients(m) + 0.5 * face.cr_gradients(m)).max() / np.abs(face.hat_gradients(m)).max()
    print(f"max|G_cr A - G| / max|G| = {e_avg:.1e}\nmax|grad phi + grad psi / 2| / max|grad phi| = {e_half:.1e}")
    assert e_avg < 1e-13 and e_half < 1e-13

# %% [markdown]
# ## 3. Divergence, curl and the Laplacians (Eq. 8–12)
#
# A face field is discontinuous, so divergence and curl are measured as
# *integrated* fluxes and circulations over small cells (Fig. 2 of the notes).
# The cell below draws the two cells on a flat patch with a face field, and
# checks the two stencils by hand against refimpl's operators: the edge
# divergence is the jump of the normal component across $e_{ij}$, the vertex
# divergence half the outward flux through the edges opposite $v_i$ in its
# one-ring.
#
# ```fig 2
# note: a face field on a flat patch; left the edge cell of e_ij (flux across it, circulation along it: Eq. 8), right the one-ring of v_i with the outward normals of the opposite edges (Eq. 9); both stencils asserted against face.divergence_edge and face.divergence_vertex
# image: 01_fig2_flux_circulation.png
# ```

# %%
if DEMO:
    import matplotlib.pyplot as plt

    from refimpl import plotting

    patch = families.flat_disk(3)
    cc = patch.V[patch.F].mean(axis=1)
    u_p = np.stack([0.8 + cc[:, 0], 0.3 - 0.6 * cc[:, 1] + cc[:, 0], 0 * cc[:, 0]], 1)
    interior = ~patch.is_boundary_vertex
    v_p = int(np.flatnonzero(interior)[np.argmin(np.linalg.norm(patch.V[interior], axis=1))])
    e_p = int(np.flatnonzero((patch.edges == v_p).any(axis=1))[0])
    i_p, j_p = patch.edges[e_p]
    # Eq. 8 by hand: the face that walks i -> j minus the other one, normal components
    walks = [f for f in patch.edge_faces[e_p] if any(patch.F[f, k] == i_p and patch.F[f, (k + 1) % 3] == j_p
                                                     for k in range(3))]
    f_l, f_r = walks[0], next(f for f in patch.edge_faces[e_p] if f != walks[0])
    t_p = patch.V[j_p] - patch.V[i_p]
    n_t = np.cross([0, 0, 1.0], t_p)
    div_e_hand = u_p[f_l] @ n_t - u_p[f_r] @ n_t
    # Eq. 9 (with its ½, errata E1b) by hand: half the outward flux through the opposite edges
    ring = np.flatnonzero((patch.F == v_p).any(axis=1))
    opp = [patch.V[patch.F[f, (int(np.flatnonzero(patch.F[f] == v_p)[0]) + 2) % 3]]
           - patch.V[patch.F[f, (int(np.flatnonzero(patch.F[f] == v_p)[0]) + 1) % 3]] for f in ring]
    div_v_hand = -0.5 * sum(u_p[f] @ np.cross([0, 0, 1.0], ejk) for f, ejk in zip(ring, opp))
    div_e = (face.divergence_edge(patch) @ u_p.ravel())[e_p]
    div_v = (face.divergence_vertex(patch) @ u_p.ravel())[v_p]
    print(f"edge {e_p}: Eq. 8 by hand {div_e_hand:+.12f}, refimpl {div_e:+.12f}\n"
          f"vertex {v_p}: Eq. 9 by hand {div_v_hand:+.12f}, refimpl {div_v:+.12f}")
    assert abs(div_e - div_e_hand) < 1e-12 and abs(div_v - div_v_hand) < 1e-12

# %% [markdown]
# Fig. 2 draws the two stencils just evaluated: the edge cell of $e_{ij}$ with the flux and
# circulation directions of Eq. 8, and the one-ring of $v_i$ with the outward normals of Eq. 9.

# %%
if DEMO:
    def flux_figure(m, u, e, v, name):
        """Fig. 2: the edge cell of e (Eq. 8) and the one-ring of v (Eq. 9), with the face field u."""
        cen = m.V[m.F].mean(axis=1)
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), dpi=100)
        for ax, faces_, title in ((axes[0], m.edge_faces[e], "edge cell of $e_{ij}$: Eq. 8"),
                                  (axes[1], np.flatnonzero((m.F == v).any(axis=1)), "one-ring of $v_i$: Eq. 9")):
            ax.triplot(m.V[:, 0], m.V[:, 1], m.F, color="0.85", linewidth=0.6)
            ax.tripcolor(m.V[:, 0], m.V[:, 1], m.F[faces_], np.ones(len(faces_)), cmap="Greys", vmin=0, vmax=6)
            ax.quiver(cen[faces_, 0], cen[faces_, 1], u[faces_, 0], u[faces_, 1], color="crimson",
                      angles="xy", scale_units="xy", scale=np.abs(u).max() / (0.4 * m.mean_edge_length))
            ax.set_aspect("equal")
            ax.axis("off")
            ax.set_title(title, fontsize=11)
        i, j = m.edges[e]
        t = m.V[j] - m.V[i]
        mid = 0.5 * (m.V[i] + m.V[j])
        nt = np.array([-t[1], t[0], 0.0])
        axes[0].plot(*m.V[[i, j]][:, :2].T, color="royalblue", linewidth=3)
        axes[0].annotate("", mid[:2] + 0.45 * nt[:2], mid[:2] - 0.45 * nt[:2],
                         arrowprops=dict(arrowstyle="-|>", color="#1b7837", lw=2))
        axes[0].annotate("", mid[:2] + 0.3 * t[:2], mid[:2] - 0.3 * t[:2],
                         arrowprops=dict(arrowstyle="-|>", color="#762a83", lw=2))
        axes[0].text(*(mid[:2] + 0.5 * nt[:2]), "flux: n × e", color="#1b7837", fontsize=10, ha="right")
        axes[0].text(*(mid[:2] + 0.32 * t[:2] - 0.12 * nt[:2]), "circulation: e", color="#762a83", fontsize=10)
        ring = np.flatnonzero((m.F == v).any(axis=1))
        for f in ring:
            k = int(np.flatnonzero(m.F[f] == v)[0])
            a, b = m.F[f, (k + 1) % 3], m.F[f, (k + 2) % 3]      # the edge opposite v, walked by the face
            ej = m.V[b] - m.V[a]
            out = -np.array([-ej[1], ej[0], 0.0])                 # outward: minus n × e_jk
            mj = 0.5 * (m.V[a] + m.V[b])
            axes[1].plot(*m.V[[a, b]][:, :2].T, color="royalblue", linewidth=2)
            axes[1].annotate("", mj[:2] + 0.35 * out[:2], mj[:2], arrowprops=dict(arrowstyle="-|>", color="#1b7837", lw=1.6))
        axes[1].plot(*m.V[v, :2], "ko", markersize=5)
        for ax, c0, r in ((axes[0], mid, 1.3), (axes[1], m.V[v], 2.0)):
            ax.set_xlim(c0[0] - r * m.mean_edge_length, c0[0] + r * m.mean_edge_length)
            ax.set_ylim(c0[1] - 0.9 * r * m.mean_edge_length, c0[1] + 0.9 * r * m.mean_edge_length)
        fig.tight_layout()
        fig.subplots_adjust(top=0.9)
        fig.savefig(plotting.figures_dir() / name)
        plt.close(fig)

    flux_figure(patch, u_p, e_p, v_p, "01_fig2_flux_circulation.png")

# %% [markdown]
# *Per edge (Eq. 8).* For the edge `e_ij` with its two faces `t_ijk` (the one
# that walks `i → j`) and `t_jil`, the divergence is the jump of the normal
# component `⟨u, n × e_ij⟩` across the edge and the curl the jump of the
# tangential component `⟨u, e_ij⟩` along it. Written with the CR basis these
# are exactly the weak (Galerkin) operators: `div_e = −G_crᵀ M_F` and
# `curl_e = G_crᵀ M_F J`, because `|t| ∇ψ = ∓ n × e_ij` on the two sides.
#
# *Per vertex (Eq. 9).* The same construction with the hat basis gives
# `div_v = −Gᵀ M_F`, i.e. `−Σ_t |t|⟨u, ∇φ_i⟩ = −½ Σ_t ⟨u, n × e_jk⟩`. The notes
# print the sum *without* the ½; with it, `−div_v ∘ G` is the cotan Laplacian
# of Eq. 11 instead of twice it (errata E1b). We use the Galerkin version.
#
# *Laplacians (Eq. 10, 11).* Minus divergence of gradient, for each space:
# `L_e = G_crᵀ M_F G_cr` (off-diagonal `−2 cot θ`, Eq. 10) and
# $L = G^\top  M_F G$ (Eq. 11). Both positive semi-definite.
#
# *Eq. 12.* Since `G_cr A = G`, pre-multiplying by `Aᵀ` turns edge operators into
# vertex operators: $A^\top  L_e A = L$, `Aᵀ div_e = div_v`, `Aᵀ curl_e = curl_v` —
# exactly as printed once `A = ½` and Eq. 9 carries its ½ (errata E6).
#
# ```eq 8
# tex: [\nabla\cdot\mathbf{u}]_{ij} = \langle \mathbf{u}_{ijk}, \mathbf{n}_{ijk}\times\mathbf{e}_{ij} \rangle - \langle \mathbf{u}_{jil}, \mathbf{n}_{jil}\times\mathbf{e}_{ij} \rangle = -(G_{cr}^\top M_F \mathbf{u})_{ij}, \quad [\nabla\times\mathbf{u}]_{ij} = \langle \mathbf{u}_{jil}, \mathbf{e}_{ij} \rangle - \langle \mathbf{u}_{ijk}, \mathbf{e}_{ij} \rangle = (G_{cr}^\top M_F J \mathbf{u})_{ij}
# code: refimpl.face.divergence_edge, refimpl.face.curl_edge
# check: face.cr_laplacian_galerkin, face.mixed_curl_free
# test: tests/test_face_operators.py::test_eq8_exact_and_eq9_twice_galerkin, tests/test_face_operators.py::test_single_triangle_literals, tests/test_face_operators.py::test_identities_closed_mesh_machine_precision
# note: edge divergence and curl exactly as printed; they equal the weak (Galerkin) CR operators; a boundary edge keeps its one existing term
# ```
#
# ```eq 9
# tex: [\nabla\cdot\mathbf{u}]_i = -\tfrac12 \sum_{ijk \ni i} \langle \mathbf{u}_{ijk}, \mathbf{n}_{ijk}\times\mathbf{e}_{jk} \rangle = -(G^\top M_F \mathbf{u})_i, \quad [\nabla\times\mathbf{u}]_i = \tfrac12 \sum_{ijk \ni i} \langle \mathbf{u}_{ijk}, \mathbf{e}_{jk} \rangle = (G^\top M_F J \mathbf{u})_i
# code: refimpl.face.divergence_vertex, refimpl.face.curl_vertex
# check: face.mixed_curl_free
# test: tests/test_face_operators.py::test_eq8_exact_and_eq9_twice_galerkin, tests/test_conventions.py::test_E1b_vertex_divergence_factor
# note: corrected by the factor 1/2 (errata E1b): the Galerkin vertex operators, half of Eq. 9 as printed, so that minus div_v of the hat gradient is the cotan Laplacian of Eq. 11
# ```
#
# ```eq 11
# tex: [\Delta f]_i = \sum_{e_{ij} \ni v_i} \tfrac12 \left(\cot\alpha_{jki} + \cot\alpha_{ilj}\right) (f_i - f_j), \quad L = G^\top M_F G
# code: refimpl.scalar.cotan_laplacian, refimpl.face.gradient_operator, refimpl.face.divergence_vertex
# check: identity.laplacian_constant_kernel, identity.embedding_dirichlet_energy, parity.cotan_laplacian
# test: tests/test_face_operators.py::test_laplacians_eq10_eq11_eq12, tests/test_scalar.py::test_dirichlet_energy_of_linear_function
# note: positive semi-definite (minus libigl's cotmatrix); equals minus the Galerkin vertex divergence of the hat gradient (errata E1b)
# ```
#
# ```eq 12
# tex: [\nabla\times\mathbf{u}]_v = A^\top [\nabla\times\mathbf{u}]_e, \quad [\nabla\cdot\mathbf{u}]_v = A^\top [\nabla\cdot\mathbf{u}]_e, \quad L = A^\top L_e A, \quad A_{ij,i} = A_{ij,j} = \tfrac12
# code: refimpl.face.averaging_operator, refimpl.face.cr_laplacian, refimpl.face.divergence_edge, refimpl.face.curl_edge
# check: face.eq12_laplacian, face.cr_averaging
# test: tests/test_face_operators.py::test_laplacians_eq10_eq11_eq12, tests/test_conventions.py::test_E1_averaging_operator_is_one_half
# note: with the averaging operator A of entries 1/2 (errata E1; the notes print 1) and the Galerkin vertex operators, all three lines hold exactly as printed (errata E6)
# ```
#
# *What is curl-free?* The notes state `∇ × ∇f = ∇·(J∇f) = 0` "for either"
# kind of $f$. What holds is the mixed statement the Hodge decomposition needs:
# a conforming gradient has a continuous tangential component across every
# edge, so its **edge** curl vanishes, while a CR gradient has zero **vertex**
# curl (and the rotated versions are divergence-free in the same pairing). The
# edge curl of a CR gradient is not zero: two edges of one triangle couple with
# `±2` (errata E7). The table is computed live, residuals relative to the
# operator scale.

# %%
if DEMO:
    def rel(X, scale):
        return abs(X).max() / scale

    print(f"{'mesh':14s} {'curl_e G':>9s} {'curl_v Gcr':>10s} {'div_v J Gcr':>11s} {'A^T Le A-L':>10s}"
          f" {'A^T div_e-div_v':>15s} {'max|Gcr^T M J Gcr|':>19s}")
    for name in ("kitten.obj", "eight.off", "fertility.off", "circle.obj"):
        if not have(name, section='§3 identities'):
            continue
        m = TriMesh.from_file(MESHES / name)
        G, Gcr, J, A = (face.gradient_operator(m), face.cr_gradient_operator(m),
                        face.rotation_operator(m), face.averaging_operator(m))
        Mf = face.face_mass(m)
        sc = abs(G).max() * abs(Gcr).max() * m.face_areas.max()
        L, Le = refimpl.cotan_laplacian(m), face.cr_laplacian(m)
        Dv, De = face.divergence_vertex(m), face.divergence_edge(m)
        print(f"{name:14s} {rel(face.curl_edge(m) @ G, sc):9.1e} {rel(face.curl_vertex(m) @ Gcr, sc):10.1e}"
              f" {rel(Dv @ J @ Gcr, sc):11.1e} {rel(A.T @ Le @ A - L, abs(L).max()):10.1e}"
              f" {rel(A.T @ De - Dv, abs(Dv).max()):15.1e} {abs(Gcr.T @ Mf @ J @ Gcr).max():19.3f}")
        closed = m.n_boundary_loops == 0
        mixed = [rel(face.curl_edge(m) @ G, sc), rel(face.curl_vertex(m) @ Gcr, sc), rel(Dv @ J @ Gcr, sc)]
        # closed: the mixed identities hold to round-off; with a boundary the one-sided terms stay
        assert (max(mixed) < 1e-12) if closed else (min(mixed) > 1e-3)
        assert rel(A.T @ Le @ A - L, abs(L).max()) < 1e-12 and rel(A.T @ De - Dv, abs(Dv).max()) < 1e-12
        assert abs(abs(Gcr.T @ Mf @ J @ Gcr).max() - 2) < 1e-9   # the CR-CR pairing is +-2, errata E7

# %% [markdown]
# On the closed meshes every mixed identity is at round-off; on the disk
# (`circle.obj`) the edge curl of a conforming gradient keeps the one-sided
# terms of the boundary edges, `−(f_j − f_i)`: these are the terms a boundary
# condition has to remove (§4 below). The last column is the CR–CR pairing,
# exactly 2 on every mesh.
#
# ## 4. Hodge–Helmholtz decomposition with mixed elements (Eq. 13, 14)
#
# *Why mixed.* With one scalar space for both potentials the counting cannot
# work. Hats for both: $\nabla V$ and $J\nabla V$ are orthogonal on a closed mesh but only
# $2(|V| - 1)$ dimensional, so $2(|F| - |V| + 1) = |F| - 2 + 4g$ directions are
# left over — far more than the `2g` of the smooth theory. CR for both:
# $2(|E| - 1) > 2|F|$ directions that cannot be independent — the two spaces
# *overlap* in $|F| - 2$ dimensions and are not orthogonal (the ±2 above). The
# mixed choice, hats for $f$ and CR for $g$, gives $(|V| - 1) + (|E| - 1)$
# orthogonal directions, and Euler's formula with $3|F| = 2|E|$ leaves exactly
# $2|F| - |V| - |E| + 2 = 2g$.

# %%
if DEMO:
    m = families.torus(1.0, 0.4, 12, 6)
    print(f"torus: |V|={m.n_vertices} |E|={m.n_edges} |F|={m.n_faces} g={m.genus}")
    for b_ in ("conforming", "nonconforming", "mixed"):
        r_ = face.unified_bases_leftover_dimension(m, b_)
        print(f"  {b_:14s} rank {r_['rank']:4d}  leftover {r_['leftover']:4d}  overlap {r_['overlap']:4d}")
    print("  2(|F|-|V|+1) =", 2 * (m.n_faces - m.n_vertices + 1), "  |F|-2 =", m.n_faces - 2)
    ub = {b_: face.unified_bases_leftover_dimension(m, b_) for b_ in ("conforming", "nonconforming", "mixed")}
    assert ub["conforming"]["leftover"] == 2 * (m.n_faces - m.n_vertices + 1)
    assert ub["nonconforming"]["overlap"] == m.n_faces - 2
    assert ub["mixed"]["leftover"] == 2 * m.genus and ub["mixed"]["overlap"] == 0

# %% [markdown]
# *The solves.* The gradient part is the L2-closest conforming gradient:
# minimizing `⟨⟨∇f − u, ∇f − u⟩⟩` gives the normal equations
# $G^\top  M_F G f = G^\top  M_F u$, i.e. `L f = −div_v u` (Eq. 13). The rotated part is
# the closest $J\nabla g$ with $g$ in CR; since $J^\top  M_F J = M_F$ the normal equations
# are `L_e g = −curl_e u` (Eq. 14). Both matrices are singular (constants), so
# refimpl **pins** the lowest-index unknown of every component to 0, factors the
# reduced SPD matrix once (`refimpl.linalg.spd_factor`: a sparse Cholesky from
# CHOLMOD when scikit-sparse is installed, otherwise SuperLU in symmetric mode with
# a minimum-degree ordering) and then shifts the potential to zero area-weighted
# mean. The
# right-hand sides are consistent (`1ᵀ div_v u = 0`), so pinning changes only the
# constant. $h = u - \nabla f - J\nabla g$ is what is left.
#
# ```eq 13
# tex: [\Delta f]_i = -[\nabla\cdot\mathbf{u}]_i \iff G^\top M_F G\, f = G^\top M_F \mathbf{u}
# code: refimpl.face.hodge_decomposition, refimpl.face.gradient_operator, refimpl.scalar.cotan_laplacian
# check: face.sphere_decomposition_rate, face.mixed_curl_free
# test: tests/test_face_hodge.py::test_decomposition_orthogonal_and_exact_on_closed_mesh, tests/test_face_hodge.py::test_sphere_decomposition_converges_first_order, tests/test_face_hodge.py::test_boundary_conditions_annulus
# note: vertex Poisson problem for the conforming potential f (normal equations of the L2 fit); pinned per component, f shifted to zero area-weighted mean; boundary='normal' fixes f = 0 on the boundary (errata E9)
# ```
#
# ```eq 14
# tex: [\Delta g]_{ij} = -[\nabla\times\mathbf{u}]_{ij} \iff G_{cr}^\top M_F G_{cr}\, g = -G_{cr}^\top M_F J \mathbf{u}, \quad \mathbf{h} = \mathbf{u} - \nabla f - J\nabla g
# code: refimpl.face.hodge_decomposition, refimpl.face.cr_laplacian, refimpl.face.curl_edge
# check: face.sphere_decomposition_rate, face.torus_harmonic_rate, face.harmonic_dimension
# test: tests/test_face_hodge.py::test_decomposition_orthogonal_and_exact_on_closed_mesh, tests/test_face_hodge.py::test_torus_harmonic_part_converges_first_order, tests/test_face_hodge.py::test_harmonic_dimension_with_boundary
# note: edge (CR) Poisson problem for the rotated part, mixed elements; the harmonic part h is the remainder, of dimension 2g closed and 2g + b - 1 with either boundary condition (errata E7, E9)
# ```
#
# *How many harmonic fields?* On a closed mesh `2g`, by the count above. With
# boundary the mixed pairing `⟨⟨∇f, J∇g⟩⟩` leaves the one-sided boundary terms
# `±Σ_{e ∈ ∂} g_e (f_j − f_i)`, so one of the potentials must be constrained on
# the boundary:
#
# * `"tangential"`: $g = 0$ on boundary edges ($J\nabla g$ has no flux through `∂`);
#   the harmonic part is then orthogonal to *every* conforming gradient, i.e.
#   divergence-free up to the boundary: it is tangent to `∂`.
# * `"normal"`: $f = 0$ on boundary vertices (`∇f ⟂ ∂`); the harmonic part is
#   curl-free at every edge and normal to `∂`.
#
# Counting for a connected mesh with $b \geq  1$ boundary loops, `|E_∂| = |V_∂|`
# boundary edges/vertices, `3|F| = 2|E| − |E_∂|` and $\chi  = |V| - |E| + |F|$:
# tangential leaves `2|F| − (|V| − 1) − (|E| − |E_∂|) = 3|F| − 2|E| + |E_∂| − χ + 1
# = 1 − χ`, normal leaves `2|F| − (|V| − |V_∂|) − (|E| − 1)`, the same `1 − χ`.
# With $\chi  = 2 - 2g - b$ both are **`2g + b − 1`**: 0 for a disk, 1 for an annulus,
# `b − 1` for a sphere with $b$ holes (errata E9 records how the notes phrase it).
# Constraining neither potential loses orthogonality; constraining both leaves
# `|E_∂| − χ`, which depends on the mesh, not on the topology. All computed live:

# %%
if DEMO:
    for m_, label in ((families.flat_disk(5), "disk"), (families.annulus(0.5, 1.0, 4), "annulus")):
        B_ = face.frame_basis(m_)
        X = (B_.T @ face.gradient_operator(m_)).toarray()
        Y = (B_.T @ face.rotation_operator(m_) @ face.cr_gradient_operator(m_)).toarray()
        bv, be = m_.is_boundary_vertex, m_.is_boundary_edge
        W = np.diag(np.repeat(m_.face_areas, 2))
        for bc_, (Xs, Ys) in {"neither fixed": (X, Y), "tangential": (X, Y[:, ~be]),
                              "normal": (X[:, ~bv], Y), "both fixed": (X[:, ~bv], Y[:, ~be])}.items():
            leftover = 2 * m_.n_faces - np.linalg.matrix_rank(np.hstack([Xs, Ys]))
            cross = np.abs(Xs.T @ W @ Ys).max()
            print(f"{label:8s} {bc_:14s} leftover {leftover:3d}   max|<<grad, J grad>>| {cross:.1e}"
                  f"   (|E_b| - chi = {be.sum() - m_.euler_characteristic})")
            g_b = 2 * m_.genus + m_.n_boundary_loops - 1
            want = {"neither fixed": 0, "tangential": g_b, "normal": g_b,
                    "both fixed": be.sum() - m_.euler_characteristic}[bc_]
            assert leftover == want, (label, bc_, leftover, want)
            # orthogonal exactly when one potential is constrained at the boundary
            assert (cross > 1e-3) if bc_ == "neither fixed" else (cross < 1e-12)

# %% [markdown]
# And on the shared corpus, by the sampling count of
# `refimpl.face.measured_harmonic_dimension` (random fields projected twice onto the
# harmonic space; eigenvalues of their Gram matrix above `1e-10` × the sample
# energy — the gap to the next one is 10+ orders of magnitude):

# %%
if DEMO:
    corpus = [("spot.obj", {}), ("kitten.obj", {}), ("eight.off", {}), ("3holes.off", {}),
              ("fertility.off", {}), ("circle.obj", {}), ("annulus.obj", {}), ("camelhead.off", {}),
              ("lionstatue.obj", {"repair_orientation": True}),
              ("stanford-bunny.obj", {"remove_unreferenced": True})]
    print(f"{'mesh':20s} {'g':>2s} {'b':>2s} {'expected':>8s} {'tangential':>10s} {'normal':>7s} {'next/last':>9s}")
    for name, kw in corpus:
        if not have(name, section='§4 harmonic dimensions'):
            continue
        m = TriMesh.from_file(MESHES / name, **kw)
        found = []
        for bc_ in ("tangential", "normal"):
            d_, ev_ = face.measured_harmonic_dimension(m, bc_)
            found.append((d_, ev_))
        gap = found[0][1][found[0][0]] / found[0][1][found[0][0] - 1] if found[0][0] else 0.0
        print(f"{name:20s} {m.genus:2d} {m.n_boundary_loops:2d} {face.harmonic_dimension(m):8d}"
              f" {found[0][0]:10d} {found[1][0]:7d} {gap:9.1e}")
        assert found[0][0] == found[1][0] == face.harmonic_dimension(m), name
        assert gap < 1e-8, name    # the harmonic space is separated from the rest by many decades

# %% [markdown]
# (On closed meshes the boundary condition is irrelevant and both columns are
# the closed-mesh count `2g`.)
#
# ### The analogue of the notes' Fig. 3
#
# A smooth field on `spot.obj` (genus 0) split into its parts, drawn as the
# notes draw it: by line integral convolution (LIC) of the field over the
# surface, coloured by the field's magnitude. `refimpl.plotting` draws every
# field of the book this way (one module, one palette); the pictures go to the
# folder `REFIMPL_FIGURES` (default `./figures`).
#
# ```fig 3
# note: a smooth field on spot.obj (genus 0) split into curl-free and divergence-free parts, surface LIC coloured by magnitude
# image: 01_fig3_spot.png
# ```

# %%
if DEMO:
    from refimpl import plotting

if DEMO and have('spot.obj', section='§4 Fig. 3 on spot'):
    spot = TriMesh.from_file(MESHES / "spot.obj")
    c = spot.V[spot.F].mean(axis=1)
    u_spot = face.tangent_projection(spot, np.stack([np.cos(4 * c[:, 2]), np.sin(3 * c[:, 0]), c[:, 1]], 1))
    d_spot = face.hodge_decomposition(spot, u_spot)
    parts = [face.norm(spot, x) / face.norm(spot, u_spot)
             for x in (d_spot.gradient, d_spot.rotated_gradient, d_spot.harmonic)]
    print("spot: |grad|, |rot|, |harmonic| / |u| =", np.round(parts, 4))
    # genus 0: no harmonic part, and the two others are orthogonal (Pythagoras in Eq. 7)
    assert parts[2] < 1e-10 and abs(parts[0] ** 2 + parts[1] ** 2 - 1) < 1e-10
    fields = [u_spot, d_spot.gradient, d_spot.rotated_gradient]
    plotting.draw_fields(spot, fields, ["u", "∇f (curl-free)", "J∇g (divergence-free)"], "01_fig3_spot.png",
                         scalars=[np.linalg.norm(f_, axis=1) for f_ in fields], scalar_label="|u| per face")

# %% [markdown]
# ### Harmonic fields of a genus-2 surface
#
# `eight.off` has genus 2, so `harmonic_basis` returns four fields, orthonormal
# in Eq. 7. They circulate around the two handles and through the two holes.

# %%
if DEMO and have('eight.off', section='§4 harmonic fields of a genus-2 surface'):
    eight = TriMesh.from_file(MESHES / "eight.off")
    H8 = face.harmonic_basis(eight)
    gram = np.einsum("afc,bfc,f->ab", H8, H8, eight.face_areas)
    div_h = np.abs(face.divergence_vertex(eight) @ H8.reshape(len(H8), -1).T).max()
    curl_h = np.abs(face.curl_edge(eight) @ H8.reshape(len(H8), -1).T).max()
    print("basis shape", H8.shape, f" max|Gram - I| = {np.abs(gram - np.eye(len(H8))).max():.1e}",
          f"\nmax|div_v h| = {div_h:.1e}, max|curl_e h| = {curl_h:.1e}")
    assert len(H8) == 2 * eight.genus and np.abs(gram - np.eye(len(H8))).max() < 1e-12
    # scale of the operators applied to a unit field: |∇φ| ~ 1/h times an area ~ h², i.e. h
    assert max(div_h, curl_h) < 1e-12 * eight.mean_edge_length
    # Each harmonic field has zeros, and by Poincaré–Hopf their indices sum to χ = −2: the
    # figure marks them (the saddles of index −1).
    marks8, found8 = [], []
    for h_ in H8:
        ind8 = face.singularity_index(eight, h_, 1)
        assert sum(ind8) == eight.euler_characteristic
        found8.append({v: x for v, x in enumerate(ind8) if x != 0})
        marks8.append(plotting.singularities_at(eight, found8[-1]))
    print("singularity indices per field:", [sorted(str(x) for x in f_.values()) for f_ in found8])
    plotting.draw_fields(eight, list(H8), [f"h{k}" for k in range(len(H8))], "01_harmonic_eight.png",
                         singularities=marks8)

# %% [markdown]
# ## 5. The de Rham vector Laplacian (Eq. 15)
#
# Penalizing the vertex divergence and the edge curl, each squared and divided
# by its lumped area, gives a quadratic form on the $2|F|$ frame coordinates:
# `L_dR = D_vᵀ diag(1/a_i) D_v + C_eᵀ diag(1/a_ij) C_e`. Its kernel is exactly
# the space of fields that are divergence-free per vertex and curl-free per
# edge — the harmonic space (`2g` on closed meshes). With our Galerkin
# divergence, Eq. 15 tends to `∫ div² + ∫ curl²`, twice the `E_A` of Eq. 5
# (errata E8): for $\nabla z$ on the unit sphere it tends to `∫ (2z)² = 16π/3`.
#
# ```eq 15
# tex: E_A(\mathbf{u}) = \sum_i \frac{[\nabla\cdot\mathbf{u}]_i^2}{a_i} + \sum_{ij} \frac{[\nabla\times\mathbf{u}]_{ij}^2}{a_{ij}} = \mathbf{u}^\top L_{dR}\, \mathbf{u}, \quad L_{dR} = D_v^\top \operatorname{diag}(1/a_i) D_v + C_e^\top \operatorname{diag}(1/a_{ij}) C_e
# code: refimpl.face.de_rham_laplacian, refimpl.face.de_rham_energy, refimpl.face.vertex_areas, refimpl.face.edge_areas
# test: tests/test_face_hodge.py::test_de_rham_energy_is_twice_E_A_errata_E8, tests/test_face_hodge.py::test_de_rham_laplacian_kernel_is_harmonic_space, tests/test_face_hodge.py::test_de_rham_laplacian_kernel_with_boundary
# note: with the Galerkin vertex divergence (errata E1b) this approximates twice the E_A of Eq. 5 (errata E8); D_v and C_e are div_v and curl_e on 2 nF frame coordinates, a_i and a_ij the lumped areas
# ```

# %%
if DEMO:
    from scipy.sparse.linalg import eigsh

    from refimpl.linalg import shift_invert_operator

    m = families.torus(1.0, 0.4, 24, 12)
    Ld, Md = face.de_rham_laplacian(m), face.frame_mass(m)
    op, _ = shift_invert_operator(Ld, Md, -0.5)  # one factorization of Ld + 0.5 Md
    w = np.sort(eigsh(Ld.tocsc(), k=6, M=Md.tocsc(), sigma=-0.5, which="LM", OPinv=op,
                      return_eigenvectors=False))
    print("torus de Rham spectrum (smallest):", w.round(6))
    # kernel = harmonic space, dimension 2g = 2, then a gap (the first non-harmonic mode is O(1))
    assert np.all(np.abs(w[:2]) < 1e-8) and w[2] > 0.5
    hs, ratio = [], []
    for level in (3, 4, 5):
        s_ = families.icosphere(level)
        gz = face.gradient(s_, s_.V[:, 2])
        hs.append(s_.mean_edge_length)
        ratio.append(face.de_rham_energy(s_, gz) / (16 * np.pi / 3))
        print(f"icosphere({level}): Eq. 15 of grad z / (16 pi / 3) = {ratio[-1]:.6f}")
    # ∇z is smooth and the energy a quadrature of it: the ratio tends to 1 at second order
    r15 = plotting.fitted_rate(hs, np.abs(1 - np.array(ratio)))
    print(f"rate of |1 - ratio|: {r15:.2f} (theory 2)")
    assert abs(r15 - 2) < 0.15 and abs(1 - ratio[-1]) < 1e-3

# %% [markdown]
# ## 6. Convergence, measured live
#
# * Sphere: $u = \nabla z + J\nabla (xy)$ (surface fields sampled at face centroids and
#   projected to the face planes); the recovered parts converge in the Eq. 7
#   norm at rate 1, the expected order for piecewise-constant fields; the
#   harmonic part is zero at every level.
# * Torus of revolution: $\nabla \varphi  = (-y, x, 0)/\rho ^2$ and $J\nabla \varphi$ span the harmonic fields;
#   with `u = ∇z + 0.7∇φ − 0.3J∇φ` the recovered harmonic part converges at rate 1.
# * CR Laplacian spectrum on icospheres: clusters $l = 2, 3$ converge to `l(l+1)`
#   at rate 2.
#
# The same studies run in `verification` (`face.sphere_decomposition_rate`,
# `face.torus_harmonic_rate`, `face.cr_sphere_spectrum`) and in
# `tests/test_face_hodge.py`.

# %%
if DEMO:
    def plane(m, w):
        n = m.face_normals
        return w - np.einsum("fi,fi->f", w, n)[:, None] * n

    def sphere_study(levels):
        """Relative errors of the recovered parts of u = ∇z + J∇(xy) on icospheres."""
        hs, eg, er, eh = [], [], [], []
        for level in levels:
            s_ = families.icosphere(level)
            cc = s_.V[s_.F].mean(axis=1)
            cc /= np.linalg.norm(cc, axis=1)[:, None]
            tang = lambda v: v - np.einsum("fi,fi->f", v, cc)[:, None] * cc  # noqa: E731
            gr = plane(s_, tang(np.tile([0.0, 0, 1], (s_.n_faces, 1))))
            ro = plane(s_, np.cross(cc, tang(np.stack([cc[:, 1], cc[:, 0], 0 * cc[:, 0]], 1))))
            d_ = face.hodge_decomposition(s_, gr + ro)
            hs.append(s_.mean_edge_length)
            eg.append(face.norm(s_, d_.gradient - gr) / face.norm(s_, gr))
            er.append(face.norm(s_, d_.rotated_gradient - ro) / face.norm(s_, ro))
            eh.append(face.norm(s_, d_.harmonic) / face.norm(s_, gr + ro))
        return hs, eg, er, eh

    def torus_study(ns):
        """Relative error of the recovered harmonic part 0.7∇φ − 0.3J∇φ on tori of revolution."""
        hs, eh = [], []
        for n_ in ns:
            t_ = families.torus(1.0, 0.4, 2 * n_, n_)
            cc = t_.V[t_.F].mean(axis=1)
            rho2 = cc[:, 0] ** 2 + cc[:, 1] ** 2
            dphi = np.stack([-cc[:, 1], cc[:, 0], 0 * rho2], 1) / rho2[:, None]
            ring = np.stack([cc[:, 0], cc[:, 1], 0 * rho2], 1) * (1.0 / np.sqrt(rho2))[:, None]
            ns_ = (cc - ring) / np.linalg.norm(cc - ring, axis=1)[:, None]
            hx = plane(t_, 0.7 * dphi - 0.3 * np.cross(ns_, dphi))
            d_ = face.hodge_decomposition(t_, plane(t_, np.tile([0.0, 0, 1], (t_.n_faces, 1))) + hx)
            hs.append(t_.mean_edge_length)
            eh.append(face.norm(t_, d_.harmonic - hx) / face.norm(t_, hx))
        return hs, eh

# %% [markdown]
# The third study is spectral: the $l = 2, 3$ eigenvalue clusters $6$ and $12$ of the CR
# Laplacian on icospheres. Then all five are run over four levels, plotted against their
# theoretical slopes and asserted.

# %%
if DEMO:
    def cr_spectrum_study(levels):
        """Relative errors of the l = 2, 3 eigenvalue clusters of the CR Laplacian on icospheres."""
        # The eigen-solve with the suite's guard: ARPACK can miss a member of a nearly degenerate
        # multiplet, so the count below the cut is verified by Sylvester inertia (verification).
        from verification.checks.convergence import sphere_spectrum

        hs, e2, e3 = [], [], []
        for level in levels:
            s_ = families.icosphere(level)
            w, _ = sphere_spectrum(face.cr_laplacian(s_), face.cr_mass_matrix(s_), 3)
            hs.append(s_.mean_edge_length)
            e2.append(abs(w[4:9].mean() - 6) / 6)
            e3.append(abs(w[9:16].mean() - 12) / 12)
        return hs, e2, e3

    hs_s, eg, er, eh_s = sphere_study((3, 4, 5, 6))
    hs_t, eh_t = torus_study((12, 24, 48, 96))
    hs_c, e2, e3 = cr_spectrum_study((2, 3, 4, 5))
    rates = plotting.convergence_plot(
        {"∇f (sphere)": hs_s, "J∇g (sphere)": hs_s, "harmonic (torus)": hs_t,
         "CR λ, l=2": hs_c, "CR λ, l=3": hs_c},
        {"∇f (sphere)": (eg, 1), "J∇g (sphere)": (er, 1), "harmonic (torus)": (eh_t, 1),
         "CR λ, l=2": (e2, 2), "CR λ, l=3": (e3, 2)},
        "01_convergence.png", title="Face-based Hodge decomposition and CR spectrum")
    print("fitted rates:", {k: round(v, 3) for k, v in rates.items()}, "\nsphere |h| / |u| <=", f"{max(eh_s):.1e}")
    for k, (_, theory) in {"∇f (sphere)": (0, 1), "J∇g (sphere)": (0, 1), "harmonic (torus)": (0, 1),
                            "CR λ, l=2": (0, 2), "CR λ, l=3": (0, 2)}.items():
        assert abs(rates[k] - theory) < 0.15, (k, rates[k], theory)
    assert max(eh_s) < 1e-10      # genus 0: the harmonic part vanishes at every level
