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
#    value per edge midpoint), with the quarter turn `J` and the averaging
#    operator `A` between them;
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
    here = globals().get("__file__")
    MESHES = (Path(here).resolve().parents[2] / "shared" / "meshes") if here else Path("../../shared/meshes")

# %% [markdown]
# ## 1. One vector per face
#
# refimpl keeps a face field as an `(nF, 3)` array of world vectors lying in the
# planes of their faces. Two coordinates are enough to describe such a vector
# once a frame is fixed; we use the frame of chapter 00 (`e1` along the edge
# from corner 0 to corner 1, `e2 = n × e1`), and the complex number
# `z = ⟨u, e1⟩ + i ⟨u, e2⟩`. Multiplying by `exp(iθ)` turns the vector by `θ`
# counter-clockwise seen from outside (the display after "Vectors as complex
# numbers" in §1), and the quarter turn `J u = n × u` is multiplication by `i`.
#
# Fields are compared with the inner product of Eq. 7: the face-wise dot
# product weighted by the face area, `⟨⟨u, v⟩⟩ = Σ_t |t| ⟨u_t, v_t⟩`. As a
# matrix on the flattened `(3 nF,)` layout (row `3 f + c` holds component `c`
# of face `f`) it is `M_F = diag(|t|, |t|, |t|, …)`: `face.face_mass(mesh)`.

# %%
if DEMO:
    m = families.icosphere(1)
    rng = np.random.default_rng(0)
    u = face.tangent_projection(m, rng.normal(size=(m.n_faces, 3)))
    z = face.to_complex(m, u)
    back = face.from_complex(m, 1j * z)
    print("J u == from_complex(i z):", np.abs(back - face.rotate(m, u)).max())
    print("<<u, u>> =", face.inner_product(m, u, u), "=", u.ravel() @ (face.face_mass(m) @ u.ravel()))

# %% [markdown]
# ## 2. Two scalar spaces and their gradients
#
# **Hats.** A vertex function is interpolated linearly with the hat functions
# `φ_i`; its gradient is constant per face, `∇φ_i = n × e_i / (2|t|)` with `e_i`
# the edge opposite `i`, oriented by the face (chapter 00 derived it). Values at
# shared edges agree from both sides: the space is *conforming*.
#
# **Crouzeix–Raviart (CR).** An edge function stores the value at each edge
# midpoint and is linear per face. Inside triangle `t`, the basis function of
# local edge `k` (opposite corner `k`) is `ψ_k = 1 − 2 φ_k`: it is 1 at the
# midpoint of edge `k` and 0 at the two other midpoints. Neighbouring faces
# agree only at the midpoint, so the space is *non-conforming*. Its gradient is
# `∇ψ_k = −2 ∇φ_k` — the identity `∇φ_i = −½ ∇ψ_jk` of §2.
#
# We derive the CR element from the reference triangle exactly as chapter 00
# did for P1: first in terms of the first fundamental form `G`, then in edge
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
# Two facts fall out. The CR mass matrix is **diagonal**, `|t|/3` per edge and
# face, so summed over the two faces of an edge it is exactly the lumped edge
# area `a_ij` of the Notations (one third of the incident areas). And the CR
# stiffness is `4 ×` the P1 stiffness: its off-diagonal entry between local
# edges `a` and `b` is `−2 cot θ_c`, `c` the corner where they meet, which is
# Eq. 10 read as a matrix (positive semi-definite, like Eq. 11).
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
print(("wrote " if result.written else "checked ") + str(result.path),
      "" if result.written else f"(up to date: {result.up_to_date})")
