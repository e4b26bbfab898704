# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 03 · Vertex-based fields
#
# Part III of the notes stores one tangent vector per **vertex** and asks for
# an interpolation that is continuous over the whole surface. This chapter
# builds that representation in five steps and checks each one numerically:
#
# 1. a tangent plane per vertex, obtained by flattening its fan of triangles
#    with the angle rescaling of Eq. 21;
# 2. a discrete connection between those planes (the transports $\rho _{ij}$ of
#    §2.2, Eq. 25) and its curvature per face;
# 3. the basis `Ψ_i` of §2.3, its covariant derivative (§3.1) — derived here in
#    sympy from the definition and compared with the closed form printed in the
#    notes — and the element integrals `∫⟨Ψ_i, Ψ_j⟩`, `∫⟨∇Ψ_i, ∇Ψ_j⟩` that give
#    the mass matrix and the Bochner Laplacian (Eq. 26, §3.3);
# 4. the n-th power of the connection for n-direction fields (§4) and the
#    smoothest field as a generalized eigenproblem (§4.3), measured against the
#    exact spectrum of the sphere;
# 5. singularity indices per face and Poincaré–Hopf.
#
# The integrals of step 3 are printed by the emitter into
# `refimpl/_generated/vertex_integrals.py`; `refimpl.vertex` assembles them.
# Everything below is written in the *component* convention: a transition or a
# transport is the complex number that multiplies the coordinates of a vector.
# The notes write the same angles as rotations of the *frames*, hence with the
# opposite sign; `chapters/errata.md` (E14) records the translation.
#
# `REFIMPL_CODEGEN_ONLY=1` (what `tools/regen.py` sets) skips every cell that
# does not feed the emitter.

# %% [markdown]
# **Learning goals.** Vertex tangent planes and the simplicial connection, curvature per
# face, the basis Ψ and its element integrals, the Bochner Laplacian and its sphere
# spectrum, smoothest n-direction fields with singularities and strokes.
#
# **Prerequisites.** Chapters 00 and 01 · face connections; notes Part III.
#
# **Time.** Reading about 51 minutes (4264 words of prose at 120 words a minute and 472 lines
# of code at 30 a minute); running it takes about 21 s without the mesh corpus and 78 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** E13 The simplicial connection: curvature and connection Laplacian (8
# points, §2); E14 A Bochner element integral: the vertex Galerkin mass (6 points, §3);
# E15 The smoothest vertex n-direction field and its singularities (6 points, §7). About
# 45 minutes each; list and hints in `docs/exercises.md`, grading with `python -m
# verification grade`.

# %%
import sympy as sp

from refimpl.codegen import emit

CHAPTER = "chapters/03_vertex_based.py"
DEMO = not emit.codegen_only()

if DEMO:
    import numpy as np

    import refimpl
    from refimpl import families, vertex

    np.set_printoptions(precision=5, suppress=True)

# %% [markdown]
# ## 1. A tangent plane per vertex (Eq. 21)
#
# Around an interior vertex $v$ the corner angles add up to $2\pi  - \kappa _v$, where
# $\kappa _v$ is the angle defect. Multiplying each of them by
# `r_v = 2π / Σ α` makes the fan close up exactly once: we get a flat chart of
# the one-ring in which every edge leaving $v$ is a straight ray at a *polar
# angle* $\theta _{vw}$. Polar angle 0 is the ray to the first neighbour of the
# one-ring (the same edge that fixes `e1` of `mesh.vertex_frames`), and angles
# grow counter-clockwise seen from outside. A tangent vector at $v$ is then one
# complex number whose argument is measured in that chart.
#
# *Boundary vertices* keep $r_v = 1$. Stretching their fan to a half-plane
# would disguise the turning of the boundary as curvature of the surface; with
# $r_v = 1$ a flat disk carries a flat connection and a constant field has zero
# energy.
#
# ```eq 21
# tex: r_v = \frac{2\pi}{\sum_{t \ni v} \alpha_{v,t}} = \frac{2\pi}{2\pi - \kappa_v} \quad (v \notin \partial M), \qquad r_v = 1 \quad (v \in \partial M), \qquad \theta_{v w_{l+1}} = \theta_{v w_l} + r_v\, \alpha_{v, t_l}, \quad \theta_{v w_0} = 0
# code: refimpl.vertex.rescale_factors, refimpl.vertex.corner_edge_angles, refimpl.vertex.world_to_vertex, refimpl.vertex.vertex_to_world
# check: vertex.curvature_gauss_bonnet
# test: tests/test_vertex_connection.py::test_rescale_factors_close_every_interior_fan, tests/test_vertex_connection.py::test_boundary_vertices_are_not_rescaled, tests/test_vertex_connection.py::test_transport_hand_computed_on_a_cone_apex, tests/test_vertex_connection.py::test_world_vertex_roundtrip_and_flat_identity
# note: interior vertices only: boundary vertices keep r = 1 (errata E19); theta is the rescaled polar angle of the edge to the l-th one-ring neighbour w_l (t_l the fan face between w_l and w_l+1), 0 at the first neighbour, counter-clockwise seen from outside
# ```

# %%
if DEMO:
    m = families.icosphere(1)
    r = vertex.rescale_factors(m)
    print("icosphere(1): r_v ranges over", r.min(), r.max(),
          "; κ_v = 2π(1 − 1/r_v) sums to", (2 * np.pi * (1 - 1 / r)).sum() / np.pi, "π")

# %% [markdown]
# ## 2. Transport along edges and curvature per face (§2.2, Eq. 25)
#
# A vector at $i$ that makes the angle $\beta$ with the edge `i → j` should arrive
# at $j$ making the same angle with that edge, which at $j$ points in the
# direction $\theta _{ji} + \pi$. In coordinates:
#
# `z_j = exp(i ρ_ij) z_i`,  $\rho _{ij} = \theta _{ji} + \pi  - \theta _{ij}$,  $\rho _{ji} = -\rho _{ij}$.
#
# Around a counter-clockwise face `(i, j, k)` the three transports compose to
# `exp(i(ρ_ij + ρ_jk + ρ_ki))`. The sum telescopes to `4π + Σ_v (r_v − 1) α_v`
# because at each corner the two rays of the face are `r_v α_v` apart in the
# chart. So the **curvature of the face** has the exact real lift
#
# `K_t = Σ_{v ∈ t} (r_v − 1) α_v`,
#
# which hands each vertex's defect to its faces in proportion to their corner
# angles. Summed over the mesh it gives `Σ_v κ_v` over interior vertices:
# $2\pi \chi$ on a closed surface (Gauss–Bonnet), and $2\pi \chi$ minus the boundary's
# turning `Σ(π − Σα)` with boundary. Note that only the *holonomy*
# `exp(i(ρ_ij + ρ_jk + ρ_ki))` is defined by the transports; reading it as an
# angle in `(−π, π]` recovers `K_t` only while $|K_t| < \pi$, which is why the
# code uses the lift. For n-direction fields in the power representation
# (`z ↦ z^n`) every angle is multiplied by `n`: transport `exp(i n ρ_ij)`,
# curvature `n K_t`.

# %%
if DEMO:
    for name, mesh in [("icosphere(2)", families.icosphere(2)),
                       ("torus", families.torus(1.0, 0.4, 24, 12)),
                       ("flat disk", families.flat_disk(6))]:
        # solution of exercise E13: vertex_face_curvature (removed in the student notebook)
        ### BEGIN SOLUTION
        K = vertex.face_curvature(mesh)
        ### END SOLUTION
        rho = vertex.half_edge_transport(mesh)
        gap = np.abs(vertex.wrap_angle(rho.sum(axis=1) - K)).max()
        print(f"{name:13s} Σ K_t / 2π = {K.sum() / (2 * np.pi):+.12f}  (χ = {mesh.euler_characteristic})",
              f"  max |holonomy − K_t| = {gap:.1e}")
        assert gap < 1e-12                    # the lift K_t is the holonomy of the face
        # Gauss–Bonnet: 2πχ when closed; the flat disk has no interior curvature at all
        want = mesh.euler_characteristic if mesh.n_boundary_loops == 0 else 0.0
        assert abs(K.sum() / (2 * np.pi) - want) < 1e-10

# %% [markdown]
# ### Face frames and the connection inside a face
#
# §2.2 lets each face carry its own frame and a connection 1-form written
# with Whitney forms, `η_t = τ_0 φ_12 + τ_1 φ_20 + τ_2 φ_01` (local corners
# 0, 1, 2; $\tau _k$ is the value on the half-edge opposite corner $k$), plus a
# transition `a_v` from each corner's vertex frame into the face frame. The
# conditions of §2.2 say that going from $i$ to $j$ through the face must
# agree with the edge transport: $\tau _{ij} = \rho _{ij} + a_j - a_i$ (mod 2π), so
# $\tau _0 + \tau _1 + \tau _2 = K_t$: the circulation of `η_t` is the face's curvature.
#
# Following `docs/ground_truth.md` we spread the curvature uniformly: $\tau _k = K_t / 3$ (for
# the n-th power, `n K_t / 3`). The transitions `a_v` are then fixed up to one
# constant per face (the face frame's own phase). Energies and matrices do not
# depend on it, but a field *read in the face frame* (an orientation, a
# singularity's direction) does: refimpl picks the constant symmetrically in
# the three corners, the one that best maps each corner's direction of its
# next edge onto that edge's direction in the face frame (exact at every
# corner of a flat face). Anchoring it at corner 0 instead made orientations
# turn with the choice of the face's first corner, by up to 0.05 rad per face
# on a jittered icosphere(2) and 0.99 rad on decimated-knight
# (`tests/test_relabeling.py`).
#
# Transporting the value of vertex $i$ to a point $p$ of the face along the
# straight ray from `p_i` multiplies it by `exp(i a_i + i ∫_{p_i→p} η_t)`. We
# compute that ray integral in barycentric coordinates for general $\tau$.
#
# ```eq 25
# tex: \rho_{ij} = \theta_{ji} + \pi - \theta_{ij} = -\rho_{ji}, \qquad \epsilon_{ij} = \rho_{ij} + a_{j \to e_{ij}} - a_{i \to e_{ij}} = 0, \qquad \tau_{ij,k} = \rho_{ij} + a_{j \to t_{ijk}} - a_{i \to t_{ijk}} \; (\mathrm{mod}\ 2\pi), \qquad \tau_{ij,k} + \tau_{jk,i} + \tau_{ki,j} = K_t = \sum_{v \in t} (r_v - 1)\, \alpha_{v,t}
# code: refimpl.vertex.half_edge_transport, refimpl.vertex.edge_transport, refimpl.vertex.face_curvature, refimpl.vertex.basis.face_transitions, refimpl.vertex.basis.edge_jump
# check: vertex.curvature_gauss_bonnet
# test: tests/test_vertex_connection.py::test_transport_hand_computed_on_a_cone_apex, tests/test_vertex_connection.py::test_edge_transport_is_consistent_between_the_two_faces_of_an_edge, tests/test_vertex_connection.py::test_face_holonomy_equals_lifted_curvature_and_gauss_bonnet, tests/test_vertex_connection.py::test_curvature_sums_to_2pi_chi_on_closed_shared_meshes, tests/test_vertex_operators.py::test_kernels_match_first_principles_quadrature, tests/test_vertex_basis.py::test_continuous_across_every_edge
# note: component convention: the notes' rho, epsilon, tau and transition angles are the negatives of these (errata E14); the printed left side r_ij,k is the half-edge value tau_ij,k (errata E15); the edge frame runs along the edge (a_i->e = -theta_ij, a_j->e = -theta_ji - pi), so epsilon = 0, and tau = K_t/3 on every half-edge (n K_t/3 for the n-th power)
# ```

# %% [markdown]
# The notes draw these angles in their Fig. 13. Our version, on one face:
# each vertex frame reaches the edge frame and the face frame by a transition
# angle; inside the face the half-edge angles $\tau$ carry the connection,
# and their circulation around the face is its curvature $K_t$ (the values
# printed are those of a face of icosphere(1), where $\tau = K_t/3$).
#
# ```fig 13
# note: the simplicial connection on one face: vertex-to-edge and vertex-to-face transitions, the edge angle (0 here) and the three half-edge angles whose circulation is K_t; refimpl's signs are the notes' negated (errata E14)
# image: 03_fig13_simplicial_connection.png
# ```

# %%
if DEMO:
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch

    from refimpl import plotting

    ico1 = families.icosphere(1)
    K1 = vertex.face_curvature(ico1)
    rho1 = vertex.half_edge_transport(ico1)
    t0_ = 0
    print(f"face {t0_} of icosphere(1): K_t = {K1[t0_]:.6f}, τ = K_t/3 = {K1[t0_] / 3:.6f} on each half-edge,"
          f" holonomy of the three edge transports {vertex.wrap_angle(rho1[t0_].sum()):.6f}")
    assert abs(vertex.wrap_angle(rho1[t0_].sum()) - K1[t0_]) < 1e-12

# %% [markdown]
# The figure draws the same connection on one face: the transitions from a vertex frame to
# the edge and face frames, the half-edge angles $\tau$, and their circulation $K_t$.

# %%
if DEMO:
    def simplicial_connection_figure(name, K_t):
        P = np.array([[0.0, 0.0], [1.0, 0.0], [0.42, 0.8]])
        c = P.mean(axis=0)
        labels = ["$v_i$", "$v_j$", "$v_k$"]
        fig, axes = plt.subplots(1, 3, figsize=(11.5, 3.9), dpi=100)

        def arrow(ax, a, b, color, rad=0.0, lw=1.6):
            ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=12, color=color, lw=lw,
                                         connectionstyle=f"arc3,rad={rad}"))

        for ax in axes:
            ax.fill(*P.T, color="#f3f3f3", zorder=0)
            ax.plot(*np.vstack([P, P[:1]]).T, color="0.4", lw=1.2)
            for p_, lab, off in zip(P, labels, [(-0.09, -0.05), (0.03, -0.05), (0.0, 0.04)]):
                ax.text(p_[0] + off[0], p_[1] + off[1], lab, fontsize=11)
            ax.set_aspect("equal")
            ax.set_xlim(-0.2, 1.2)
            ax.set_ylim(-0.15, 0.95)
            ax.axis("off")
        ax = axes[0]
        for p_, ang in zip(P, (0.3, 2.2, 4.4)):   # a frame per vertex, in no relation to the face
            d = 0.16 * np.array([np.cos(ang), np.sin(ang)])
            arrow(ax, p_, p_ + d, "k")
            arrow(ax, p_, p_ + np.array([-d[1], d[0]]), "0.55")
        mij = 0.5 * (P[0] + P[1])
        arrow(ax, P[0] + [0.05, 0.02], mij + [0, 0.02], "#d95f02", rad=-0.3)
        ax.text(mij[0] - 0.25, mij[1] + 0.09, r"$\rho_{v_i \to e_{ij}}$", color="#d95f02", fontsize=10)
        arrow(ax, P[0] + [0.04, 0.04], c, "#7570b3", rad=0.25)
        ax.text(c[0] - 0.02, c[1] + 0.05, r"$\rho_{v_i \to t_{ijk}}$", color="#7570b3", fontsize=10)
        ax.set_title("transitions: vertex → edge, vertex → face", fontsize=10)
        ax = axes[1]
        arrow(ax, P[0] + [0.1, -0.04], P[1] + [-0.1, -0.04], "#1b9e77")
        ax.text(0.42, -0.12, r"$\epsilon_{ij}$ (0: the edge frame runs along the edge)", color="#1b9e77",
                fontsize=9, ha="center")
        for a, b in ((0, 1), (1, 2), (2, 0)):
            pa, pb = P[a] + 0.18 * (c - P[a]), P[b] + 0.18 * (c - P[b])
            arrow(ax, pa, pb, "#e7298a", rad=0.15)
        ax.text(c[0] - 0.07, c[1] - 0.02, r"$\tau_{ij,k}$", color="#e7298a", fontsize=11)
        ax.set_title("half-edge angles τ inside the face", fontsize=10)
        ax = axes[2]
        th = np.linspace(0.2, 2 * np.pi - 0.3, 60)
        ring = c + 0.16 * np.stack([np.cos(th), np.sin(th)], 1)
        ax.plot(*ring.T, color="#e7298a", lw=1.6)
        arrow(ax, ring[-2], ring[-1], "#e7298a")
        ax.text(c[0], c[1] - 0.3, r"$\tau_{ij,k} + \tau_{jk,i} + \tau_{ki,j} = K_t$" + f"\n= {K_t:.4f} here",
                ha="center", fontsize=10)
        ax.set_title("curvature = circulation of the connection", fontsize=10)
        fig.tight_layout()
        fig.savefig(plotting.figures_dir() / name)
        plt.close(fig)

    simplicial_connection_figure("03_fig13_simplicial_connection.png", K1[t0_])

# %%
s, t = sp.symbols("s t", real=True)  # barycentric φ1 = s, φ2 = t on the reference triangle
phi = [1 - s - t, s, t]
tau = sp.symbols("tau0 tau1 tau2", real=True)
lam = sp.Symbol("lam", positive=True)


def unit(a):
    v = sp.zeros(3, 1)
    v[a] = 1
    return v


def dphi_st(a):
    """The 1-form dφ_a as its (ds, dt) components."""
    return sp.Matrix([[sp.diff(phi[a], s), sp.diff(phi[a], t)]])


def whitney_st(a, b):
    return phi[a] * dphi_st(b) - phi[b] * dphi_st(a)


eta_st = tau[0] * whitney_st(1, 2) + tau[1] * whitney_st(2, 0) + tau[2] * whitney_st(0, 1)


def ray_integral(a):
    """∫ η_t along the straight segment from corner a to the point (s, t)."""
    corner = [sp.Integer(int(c == a)) for c in range(3)]
    S = corner[1] + lam * (phi[1] - corner[1])
    T = corner[2] + lam * (phi[2] - corner[2])
    on_ray = {s: S, t: T}
    integrand = (eta_st[0].subs(on_ray, simultaneous=True) * (phi[1] - corner[1])
                 + eta_st[1].subs(on_ray, simultaneous=True) * (phi[2] - corner[2]))
    return sp.expand(sp.integrate(integrand, (lam, 0, 1)))


ray = [ray_integral(a) for a in range(3)]
for a in range(3):
    b, c = (a + 1) % 3, (a + 2) % 3
    # ∫_{p_a→p} η = τ_(a→b) φ_b − τ_(c→a) φ_c ; the half-edge a→b is opposite corner c
    assert sp.expand(ray[a] - (tau[c] * phi[b] - tau[b] * phi[c])) == 0
ray

# %% [markdown]
# So `∫_{p_i→p} η_t = τ_ij φ_j − τ_ki φ_k`; with the uniform choice
# $(K_t/3)(\varphi _j - \varphi _k)$, which is the phase of `docs/ground_truth.md`.
#
# ## 3. The basis Ψ_i and its covariant derivative (§2.3, §3.1)
#
# In the face frame the basis function of corner $i$ is
# `Ψ_i = φ_i exp(i a_i + i g_i)`, `g_i = ∫_{p_i→p} η_t`. The covariant
# derivative of a face-frame component function `u` is `∇u = du − i η_t u`
# (the derivative that vanishes on fields transported by `η_t`). The notes
# state the closed form `∇Ψ_i = Φ_i dφ_i − i K Ψ_i φ_jk` with $\varphi _{jk}$ the
# Whitney form of the opposite edge. We check it for general $\tau$, i.e. for any
# way of spreading the curvature inside the face: the derivative depends on
# the connection only through `K_t = Σ τ`.

# %%
K_sym = sum(tau)
for a in range(3):
    b, c = (a + 1) % 3, (a + 2) % 3
    psi = phi[a] * sp.exp(sp.I * ray[a])
    cov = sp.Matrix([[sp.diff(psi, s), sp.diff(psi, t)]]) - sp.I * eta_st * psi
    closed = sp.exp(sp.I * ray[a]) * dphi_st(a) - sp.I * K_sym * psi * whitney_st(b, c)
    assert sp.simplify(cov - closed) == sp.zeros(1, 2)
print("∇Ψ_i = Φ_i dφ_i − i K_t Ψ_i φ_jk holds for every τ")

# %% [markdown]
# ### Continuity
#
# On the edge `i → j` of face $t$ ($\varphi _k = 0$) the face-frame value of
# `u = Σ Ψ_v u_v` is
# `exp(i a_i + i τ_ij φ_j) [φ_i u_i + φ_j exp(−i ρ_ij) u_j]`: the bracket only
# involves the vertices and the edge, and the prefactor is the transition from
# the edge into the face. The neighbouring face produces the same bracket
# with its own prefactor, so `u` is continuous across the edge once both sides
# are expressed in the edge's frame (`z_e = exp(−i θ_ij) z_i` at `p_i`, which
# makes the edge connection `ε_ij = 0`). `refimpl.vertex.edge_jump` measures
# this to round-off below. (In the *hinge* sense — unfold one face onto the
# other and compare world vectors — the jump is of order `K_t`, i.e. it
# vanishes under refinement but is not zero: the connection of §2 is not the
# unfolding map.)
#
# ### Element integrals (§3.3)
#
# With `Y_ab = exp(−i(a_b − a_a)) ∫_t conj(Ψ_a) Ψ_b dA` (the frame-independent
# part of the mass entry) and the same for $\nabla$, the vertex-frame entries are
# `M_ij = exp(−i ρ_ij) Y_ij` and `A_ij = exp(−i ρ_ij) Y^∇_ij` for the
# counter-clockwise half-edge `i → j` of the face; the diagonal has no phase.
# All exponentials reduce to `exp(i K φ_k)` ($k$ the third corner), which is
# where Knöppel et al. 2013's closed forms come from. Inner products of
# 1-forms use the Gram matrix `⟨dφ_a, dφ_b⟩ |t| = Q_ab` of the P1 stiffness:
# `Q_{k+1,k+2} = −cot θ_k / 2`, `Q_kk = (cot θ_{k+1} + cot θ_{k+2})/2`.
#
# `Ω` below is the curvature of the bundle being discretized: `K_t` for
# vector fields, `n K_t` for the n-th power. It is declared positive only so
# that sympy returns one analytic expression without case splits; the
# expression is an entire function of `Ω`, valid for every real `Ω ≠ 0`.
#
# ```eq 26
# tex: \langle \Delta_B \mathbf{u}, \mathbf{v} \rangle = \tfrac12 \left( \langle \operatorname{div} \mathbf{u}, \operatorname{div} \mathbf{v} \rangle + \langle \operatorname{curl} \mathbf{u}, \operatorname{curl} \mathbf{v} \rangle + \langle \operatorname{div} F\mathbf{u}, \operatorname{div} F\mathbf{v} \rangle + \langle \operatorname{curl} F\mathbf{u}, \operatorname{curl} F\mathbf{v} \rangle \right) = \langle \nabla_{\mathbf{e}} \mathbf{u}, \nabla_{\mathbf{e}} \mathbf{v} \rangle + \langle \nabla_{\mathbf{e}^{\perp}} \mathbf{u}, \nabla_{\mathbf{e}^{\perp}} \mathbf{v} \rangle = v^{\mathsf{H}} A\, u,
# tex: \qquad A_{ij} = \int_M \langle \nabla \Psi_i, \nabla \Psi_j \rangle \, dA = \sum_{t \supset e_{ij}} e^{-\mathrm{i} n \rho_{ij}}\, Y^{\nabla}_{t,ij}
# code: refimpl.vertex.connection_laplacian, refimpl.vertex.element_integrals, refimpl._generated.vertex_integrals.vertex_stiffness_closed, refimpl._generated.vertex_integrals.vertex_stiffness_series, refimpl.vertex.basis.covariant_derivative, refimpl.vertex.basis.derivative_parts
# check: vertex.hermitian, vertex.laplacian_psd, vertex.sphere_spectrum
# test: tests/test_vertex_operators.py::test_kernels_match_first_principles_quadrature, tests/test_vertex_operators.py::test_series_and_closed_form_agree_at_the_switch, tests/test_vertex_operators.py::test_hermitian_psd_and_sparsity, tests/test_vertex_operators.py::test_n0_reduces_to_p1, tests/test_vertex_operators.py::test_mass_sums_to_area_for_parallel_field_on_flat_mesh, tests/test_vertex_operators.py::test_sphere_spectrum_converges_at_rate_two, tests/test_vertex_basis.py::test_energies_eq5_and_eq6_on_a_closed_surface
# note: weak form, u and v the vertex values in the vertex frames; Y^nabla is the phase-stripped element integral of the kernels (closed form for |n K_t| >= 0.5, series below), the diagonal has no phase; curls counter-clockwise (errata E17), so div F u and curl F u are the reflected operators of section 3.1; n = 0 gives the cotan Laplacian
# ```

# %%
W = sp.Symbol("Omega", positive=True)
A_sym = sp.Symbol("A", positive=True)
cot = sp.symbols("c0 c1 c2", real=True)
Q = sp.zeros(3, 3)
for k in range(3):
    i, j = (k + 1) % 3, (k + 2) % 3
    Q[i, j] = Q[j, i] = -cot[k] / 2
    Q[k, k] = (cot[i] + cot[j]) / 2
uniform = {tau[0]: W / 3, tau[1]: W / 3, tau[2]: W / 3}
g = [r_.subs(uniform) for r_ in ray]


def whitney(a, b):
    """φ_a dφ_b − φ_b dφ_a as coefficients on (dφ_0, dφ_1, dφ_2)."""
    return phi[a] * unit(b) - phi[b] * unit(a)


def cov_coeffs(a):
    """exp(−i g_a) ∇Ψ_a without the transition, on (dφ_0, dφ_1, dφ_2)."""
    return unit(a) - sp.I * W * phi[a] * whitney((a + 1) % 3, (a + 2) % 3)


def reference_integral(expr, oscillating=False):
    """∫ over the reference triangle (s, t ≥ 0, s + t ≤ 1) of a polynomial in (s, t) —
    times exp(iΩt) if ``oscillating``. Exact, by monomials: ∫ s^a t^b = a! b! / (a+b+2)!,
    and for the oscillating case ∫_0^{1-t} s^a ds = (1-t)^(a+1)/(a+1) followed by
    I_k = ∫_0^1 t^k e^{iΩt} dt = (e^{iΩ} − k I_{k−1}) / (iΩ), I_0 = (e^{iΩ} − 1)/(iΩ)
    (integration by parts; much faster than sp.integrate on these long polynomials)."""
    poly = sp.Poly(sp.expand(expr), s, t)
    if not oscillating:
        return sp.expand(sum(c * sp.factorial(a) * sp.factorial(b) / sp.factorial(a + b + 2)
                             for (a, b), c in poly.terms()))
    in_t = sp.Poly(sp.expand(sum(c * (1 - t) ** (a + 1) / (a + 1) * t**b
                                 for (a, b), c in poly.terms())), t)
    E1 = sp.exp(sp.I * W)
    moments = [(E1 - 1) / (sp.I * W)]
    for k in range(1, in_t.degree() + 1):
        moments.append((E1 - k * moments[-1]) / (sp.I * W))
    return sum(c * moments[k] for (k,), c in in_t.terms())


# the phase of the pair (0, 1) after removing a_1 − a_0 = Ω/3 − ρ_01 is exp(i Ω φ_2)
assert sp.expand(g[1] - g[0] + W / 3 - W * phi[2]) == 0
mass_density_01 = 2 * A_sym * phi[0] * phi[1]          # dA = 2|t| ds dt
stiff_density_01 = 2 * sp.expand((cov_coeffs(0).conjugate().T * Q * cov_coeffs(1))[0])
stiff_density_00 = 2 * sp.expand((cov_coeffs(0).conjugate().T * Q * cov_coeffs(0))[0])
Y_mass_01 = sp.simplify(reference_integral(mass_density_01, oscillating=True))
Y_stiff_01 = sp.collect(sp.expand(reference_integral(stiff_density_01, oscillating=True)), cot)
Y_stiff_00 = sp.expand(reference_integral(stiff_density_00))
F_end = sp.simplify(Y_stiff_01.coeff(cot[0]))   # weight of the cotangents at the edge's ends
F_mid = sp.simplify(Y_stiff_01.coeff(cot[2]))   # weight of the cotangent opposite the edge
assert sp.simplify(Y_stiff_01.coeff(cot[1]) - F_end) == 0
assert sp.expand(Y_stiff_01 - F_end * (cot[0] + cot[1]) - F_mid * cot[2]) == 0
m_off = sp.simplify(Y_mass_01 / A_sym)
Y_mass_01, F_end, F_mid, Y_stiff_00

# %% [markdown]
# Three universal functions of `Ω` carry everything:
#
# * mass, off-diagonal: `|t| m(Ω)`, `m(Ω) = (iΩ³ + 3Ω² − 6iΩ + 6e^{iΩ} − 6)/(3Ω⁴)`;
#   diagonal $|t|/6$;
# * stiffness, off-diagonal on the edge opposite corner $k$:
#   `F_end(Ω)(cot θ_{k+1} + cot θ_{k+2}) + F_mid(Ω) cot θ_k`;
# * stiffness, diagonal at corner $k$: `(½ + Ω²/180)(cot θ_{k+1} + cot θ_{k+2}) + Ω²/60 · cot θ_k`
#   (a polynomial: no phase survives on the diagonal).
#
# At `Ω = 0` they reduce to the P1 element ($m = 1/12$, `F_end = 0`,
# `F_mid = −½`). The closed forms divide by `Ω⁴` while `Ω = O(h²)`: on fine
# meshes they cancel catastrophically. The series branch integrates the
# Taylor polynomial of `exp(iΩt)` exactly, to degree `SERIES_DEGREE`; the
# kernels switch at `|Ω| = OMEGA_SWITCH`, where the series' truncation error
# is below 1e-22 and the closed form has lost at most ~1e-13 (relative).

# %%
SERIES_DEGREE = 16
OMEGA_SWITCH = 0.5
taylor = sum((sp.I * W * t) ** q / sp.factorial(q) for q in range(SERIES_DEGREE + 1))
m_series = sp.expand(reference_integral(mass_density_01 * taylor) / A_sym)
stiff_series = sp.collect(sp.expand(reference_integral(stiff_density_01 * taylor)), cot)
F_end_series = sp.expand(stiff_series.coeff(cot[0]))
F_mid_series = sp.expand(stiff_series.coeff(cot[2]))


def taylor_coefficients(closed, order):
    """First ``order`` Taylor coefficients in Ω of a closed form N(Ω, e^{iΩ}) / (c Ω^m):
    replace e^{iΩ} by enough of its series and divide the numerator by the monomial."""
    num, den = sp.fraction(sp.together(closed))
    den = sp.Poly(den, W)
    assert len(den.terms()) == 1, "denominator must be a monomial c·Ω^m"
    (m,), c0 = den.terms()[0]
    e_series = sum((sp.I * W) ** q / sp.factorial(q) for q in range(order + m + 1))
    num = sp.Poly(sp.expand(num.subs(sp.exp(sp.I * W), e_series)), W)
    assert all(num.coeff_monomial(W**j) == 0 for j in range(m)), "closed form is singular at 0"
    return [sp.nsimplify(num.coeff_monomial(W ** (j + m)) / c0) for j in range(order)]


# the series are the Taylor polynomials of the closed forms (checked to order 8)
for closed, series in ((m_off, m_series), (F_end, F_end_series), (F_mid, F_mid_series)):
    low = taylor_coefficients(closed, 8)
    assert all(sp.expand(low[q] - series.coeff(W, q)) == 0 for q in range(8))
assert m_series.subs(W, 0) == sp.Rational(1, 12)
assert F_end_series.subs(W, 0) == 0 and F_mid_series.subs(W, 0) == -sp.Rational(1, 2)
(m_series.coeff(W, 1), F_end_series.coeff(W, 1), F_mid_series.coeff(W, 1))

# %% [markdown]
# ### The ∂ / ∂̄ split of the element (§3.1, §4.1)
#
# §4.1 needs the holomorphic part `∂u` and the Cauchy–Riemann part `∂̄u`
# separately (they carry the `+1/n` and `−1/n` singularities). For a complex
# 1-form α, `∂α = ½(α(e1) − iα(e2))` and `∂̄α = ½(α(e1) + iα(e2))`, so
#
# `conj(∂α) ∂β = ¼⟨α, β⟩ − (i/4)(conj α ∧ β)(e1, e2)`,
# `conj(∂̄α) ∂̄β = ¼⟨α, β⟩ + (i/4)(conj α ∧ β)(e1, e2)`.
#
# The first term is the Bochner element already derived (so the two parts add
# up to `½|∇u|²`, Eq. 26); the second needs the wedge Gram matrix of the hat
# gradients, `(dφ_a ∧ dφ_b)(e1, e2) = ±1/(2|t|)` (`+` for `(a, b)` cyclic,
# counter-clockwise face), which — unlike the cotangent Gram matrix $Q$ — does
# not depend on the shape of the triangle. The wedge element is therefore a
# function of `Ω` alone.

# %%
Wedge = sp.zeros(3, 3)
for k in range(3):
    Wedge[k, (k + 1) % 3] = sp.Rational(1, 2)
    Wedge[(k + 1) % 3, k] = -sp.Rational(1, 2)
wedge_density_01 = 2 * sp.expand((cov_coeffs(0).conjugate().T * Wedge * cov_coeffs(1))[0])
wedge_density_00 = 2 * sp.expand((cov_coeffs(0).conjugate().T * Wedge * cov_coeffs(0))[0])
Y_wedge_01 = sp.simplify(reference_integral(wedge_density_01, oscillating=True))
Y_wedge_00 = sp.simplify(reference_integral(wedge_density_00))
wedge_series = sp.expand(reference_integral(wedge_density_01 * taylor))
low = taylor_coefficients(Y_wedge_01, 8)
assert all(sp.expand(low[q] - wedge_series.coeff(W, q)) == 0 for q in range(8))
# the diagonal is purely imaginary (conj(c)ᵀ Wedge c with Wedge real antisymmetric), so the
# ∂ and ∂̄ diagonals stay real; at Ω = 0 the off-diagonal wedge entry is ∫ dφ_0 ∧ dφ_1 = |t| / (2|t|)
assert sp.simplify(Y_wedge_00 + sp.conjugate(Y_wedge_00)) == 0
assert wedge_series.subs(W, 0) == sp.Rational(1, 2)
Y_wedge_01, Y_wedge_00, wedge_series.coeff(W, 1)

# %% [markdown]
# ### Emitting the kernels
#
# Inputs: $P$ (nT, 3, 3), the corner positions (as in chapter 00), and `curvature`
# (nT,) (the symbol `Omega`), the bundle curvature of the face in radians. Output (nT, 2, 3)
# complex: row 0 the diagonal entries at corners 0, 1, 2; row 1 the entry
# `Y_{k+1,k+2}` of the counter-clockwise half-edge opposite corner $k$
# (the local edge $k$ of the conventions). The phases `exp(−i n ρ)` are applied
# by `refimpl.vertex` during assembly.

# %%
P = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"p{k}_{'xyz'[c]}", real=True))
Om = sp.Symbol("Omega", real=True)
E = sp.Matrix(3, 3, lambda k, c: sp.Symbol(f"e{k}_{'xyz'[c]}", real=True))
ev = [E[k, :].T for k in range(3)]
edge_defs = tuple((E[k, c], P[(k + 2) % 3, c] - P[(k + 1) % 3, c]) for k in range(3) for c in range(3))
n2 = ev[1].cross(ev[2])
dbl_area = sp.sqrt(n2.dot(n2))
cot_emit = [-ev[(k + 1) % 3].dot(ev[(k + 2) % 3]) / dbl_area for k in range(3)]
area_emit = dbl_area / 2
to_real_omega = {W: Om}


def element(m_fun, end_fun, mid_fun, kind, wedge_fun=None):
    m_fun, end_fun, mid_fun = (f.subs(to_real_omega) for f in (m_fun, end_fun, mid_fun))
    rows = []
    if kind == "mass":
        rows.append([area_emit / 6] * 3)
        rows.append([area_emit * m_fun] * 3)
        return sp.Array(rows)
    diag = Y_stiff_00.subs(to_real_omega)
    rows.append([diag.subs({cot[0]: cot_emit[k], cot[1]: cot_emit[(k + 1) % 3],
                            cot[2]: cot_emit[(k + 2) % 3]}, simultaneous=True)
                 for k in range(3)])
    rows.append([end_fun * (cot_emit[(k + 1) % 3] + cot_emit[(k + 2) % 3]) + mid_fun * cot_emit[k]
                 for k in range(3)])
    if kind == "stiffness":
        return sp.Array(rows)
    # ∂ (kind "dz") or ∂̄ ("dzbar"): ¼ Bochner ∓ (i/4) wedge; the wedge is shape-independent
    sign = -1 if kind == "dz" else 1
    wd, wo = (sp.expand(sp.I * sign * f.subs(to_real_omega) / 4) for f in (Y_wedge_00, wedge_fun))
    return sp.Array([[rows[0][k] / 4 + wd for k in range(3)],
                     [rows[1][k] / 4 + wo for k in range(3)]])


# %% [markdown]
# Four kinds (mass, Dirichlet, and the $\partial$ / $\bar\partial$ parts) times two branches
# (closed form, and the series near $\Omega = 0$ where the closed form cancels) give the eight
# kernels of `refimpl/_generated/vertex_integrals.py`, each documented with its role and branch.

# %%
corners_in = emit.ArrayInput(
    "P", P, "Corner positions, P[t, k] = V[F[t, k]], counter-clockwise seen from\noutside. Length units.")
omega_in = emit.ArrayInput(
    "curvature", Om, "Curvature of the bundle over the face in radians: K_t for vector\n"
    "fields, n K_t for the n-th power (n-direction fields).")
ROLE = {
    "mass": "Vertex-based mass element, Y[t, 0, k] = ∫_t |Ψ_k|² dA = |t|/6 and\n"
            "Y[t, 1, k] = ∫_t φ_{k+1} φ_{k+2} exp(i Ω φ_k) dA (area units),",
    "stiffness": "Vertex-based Dirichlet element, Y[t, 0, k] = ∫_t |∇Ψ_k|² dA and\n"
                 "Y[t, 1, k] = phase-stripped ∫_t ⟨∇Ψ_{k+1}, ∇Ψ_{k+2}⟩ dA (dimensionless),",
    "dz": "Holomorphic part, Y[t, 0, k] = ∫_t |∂Ψ_k|² dA and Y[t, 1, k] = phase-stripped\n"
          "∫_t conj(∂Ψ_{k+1}) ∂Ψ_{k+2} dA, ∂ = ½(∇_e1 − i∇_e2) (dimensionless),",
    "dzbar": "Cauchy–Riemann part, Y[t, 0, k] = ∫_t |∂̄Ψ_k|² dA and Y[t, 1, k] = phase-\n"
             "stripped ∫_t conj(∂̄Ψ_{k+1}) ∂̄Ψ_{k+2} dA, ∂̄ = ½(∇_e1 + i∇_e2) (dimensionless),",
}
BRANCH = {
    "closed": f"closed form (Knöppel et al. 2013); use for |curvature| >= {OMEGA_SWITCH}.",
    "series": f"Taylor series of degree {SERIES_DEGREE} in the curvature; use for |curvature| < {OMEGA_SWITCH}.",
}
FUNCS = {
    "closed": (m_off, F_end, F_mid),
    "series": (m_series, F_end_series, F_mid_series),
}
WEDGE = {"closed": Y_wedge_01, "series": wedge_series}
KERNELS = [
    emit.Kernel(
        f"vertex_{kind}_{branch}", element(*FUNCS[branch], kind, WEDGE[branch]),
        (corners_in, omega_in),
        ROLE[kind] + "\n" + BRANCH[branch] + "\n"
        "Connection curvature spread uniformly over the face (chapter 03 §2-3); the\n"
        "vertex-frame entry of half-edge i -> j is exp(-i n rho_ij) Y[t, 1, k].",
        dtype="complex128", intermediates=edge_defs,
    )
    for kind in ("mass", "stiffness", "dz", "dzbar") for branch in ("closed", "series")
]
DERIVED = {"m": m_off, "F_end": F_end, "F_mid": F_mid, "diag": Y_stiff_00,
           "Omega": W, "cot": cot}

result = emit.publish(
    "vertex_integrals",
    KERNELS,
    chapter=CHAPTER,
    cell="3. Emitting the kernels",
    doc="Vertex-based (Part III) element integrals of the connection-transported basis:\n"
    "mass and Dirichlet (Bochner) elements and its holomorphic / Cauchy–Riemann parts,\n"
    "closed form and small-curvature series.\n"
    "Derived in chapters/03_vertex_based.py §2-3.",
)
print(("wrote " + str(result.path)) if result.written else ("checked refimpl/_generated/" + result.path.name),
      "" if result.written else f"(up to date: {result.up_to_date})")

# %% [markdown]
# Two more facts from the derivation, checked here because they justify how the
# code is organized: the element integrals **do not depend on how the curvature
# is spread inside the face** (only on `K_t = Σ τ`, as §3.3 says), and the phase
# between two corners collapses to `exp(−i ρ_ij) exp(i K φ_k)`.

# %%
for a in range(3):
    b, c = (a + 1) % 3, (a + 2) % 3
    # transition difference a_b − a_a = τ_(a→b) − ρ_ab, with τ_(a→b) opposite corner c
    rel = sp.expand(ray[b] - ray[a] + tau[c])
    assert sp.expand(rel - K_sym * phi[c]) == 0
print("phase of (a, a+1): exp(−iρ) · exp(i K φ_(a+2)) for every τ")

# %% [markdown]
# ## 4. The sphere spectrum (§4.3, `docs/ground_truth.md`)
#
# On the unit sphere the Bochner Laplacian of the n-th power of the tangent
# bundle has eigenvalues $l(l+1) - n^2$ for $l \geq  n$, each with complex
# multiplicity `2l+1`; the smoothest n-direction field therefore has
# eigenvalue `n`. We solve $A u = \lambda  M u$ on icospheres and fit the rate of
# the relative error of each cluster mean against the mean edge length.

# %%
if DEMO:
    import scipy.sparse.linalg as sla

    def clusters(m, n, lmax, lumped=False, mass=None):
        A = vertex.connection_laplacian(m, n)
        M = vertex.mass_matrix(m, n, lumped=lumped) if mass is None else mass
        ls = range(n, lmax + 1)
        k = sum(2 * l + 1 for l in ls)
        v0 = np.random.default_rng(0).standard_normal(m.n_vertices).astype(complex)
        w = np.sort(sla.eigsh(A.tocsc(), k=min(k + 2 * lmax + 3, m.n_vertices - 2), M=M.tocsc(),
                              sigma=-1.0, v0=v0, return_eigenvectors=False).real)[:k]
        out, i = [], 0
        for l in ls:
            out.append(w[i:i + 2 * l + 1].mean())
            i += 2 * l + 1
        return np.array(out)

    from refimpl import plotting

    LEVELS = (1, 2, 3, 4)
    series = {}
    for n in (1, 2, 4):
        ex = np.array([l * (l + 1) - n * n for l in range(n, n + 3)], float)
        hs, rows = [], []
        for L in LEVELS:
            m = families.icosphere(L)
            hs.append(m.mean_edge_length)
            rows.append(clusters(m, n, n + 2))
        err = np.abs(np.array(rows) - ex) / ex
        rates = [plotting.fitted_rate(hs, err[:, j]) for j in range(3)]
        print(f"n = {n}: exact {ex}")
        for L, h, r in zip(LEVELS, hs, rows):
            print(f"   level {L}  h = {h:.4f}  λ̄ = {np.round(r, 5)}")
        print("   fitted rates:", np.round(rates, 3))
        assert all(abs(r - 2) < 0.15 for r in rates), (n, rates)   # second order, every cluster
        series[f"n = {n}, l = {n} (λ = {ex[0]:g})"] = (err[:, 0], 2)
        series[f"n = {n}, l = {n + 2} (λ = {ex[2]:g})"] = (err[:, 2], 2)
    plotting.convergence_plot(hs, series, "03_sphere_spectrum.png", ylabel="relative error of the cluster mean",
                              title="Bochner spectrum of n-direction fields on icospheres")

# %% [markdown]
# The rates are 2 for every cluster and every n. The warning of `docs/ground_truth.md` is
# easy to reproduce: with the plain real P1 mass (no transport phase) the same
# Laplacian gives a smallest eigenvalue that does not converge to `n`.

# %%
if DEMO:
    m = families.icosphere(4)
    wrong = refimpl.mass_matrix(m, "galerkin").astype(complex)
    lam_phase, lam_plain = clusters(m, 1, 1)[0], clusters(m, 1, 1, mass=wrong)[0]
    lam_lumped = clusters(m, 1, 1, lumped=True)[0]
    print("n = 1, icosphere(4): λ_min with phase-carrying mass", round(lam_phase, 5),
          "; with the plain P1 mass", round(lam_plain, 5), "; lumped", round(lam_lumped, 5))
    # exact value 1; level 4 is within 1 % with either consistent mass, the plain mass is far off
    assert abs(lam_phase - 1) < 0.01 and abs(lam_lumped - 1) < 0.01 and abs(lam_plain - 1) > 0.5

# %% [markdown]
# ## 5. Continuity of Ψ versus the interpolation of Zhang et al. (§1.2–1.3, §2.3)
#
# `edge_jump` expresses the field at points of every interior edge from both
# faces in the edge's frame. For Ψ the jump is round-off. Unfolding one face
# onto the other (the "hinge" comparison of world vectors) shows a jump of the
# order of the face curvature instead: the simplicial connection is a different
# connection than the unfolding, and it converges to the same Levi-Civita
# limit. Zhang et al.'s interpolation (Eq. 22–24) is the opposite: it agrees
# across edges after unfolding, but near a curved vertex it has no limit —
# inside one face the two edges of a corner lead to vectors that differ by
# `|r_v − 1| α`, so its covariant derivative grows like 1/distance.
#
# ```eq 22
# tex: \mathbf{u}(\mathbf{p}) = u_s\, T_{\mathbf{p}_i \to \mathbf{p}}(\mathbf{e}_s)\, \phi_i(\mathbf{p}) + u_t\, T_{\mathbf{p}_i \to \mathbf{p}}(\mathbf{e}_t)\, \phi_i(\mathbf{p}), \qquad T_{\mathbf{p}_i \to \mathbf{p}}(u) = |u|\, R_{\operatorname{arg} u - \alpha}\, \frac{\mathbf{p} - \mathbf{p}_i}{|\mathbf{p} - \mathbf{p}_i|}, \quad \alpha = \theta_{ij} + r_i\, \beta
# code: refimpl.vertex.basis.zhang_evaluate, refimpl.vertex.rescale_factors, refimpl.vertex.corner_edge_angles
# test: tests/test_vertex_basis.py::test_zhang_interpolation_is_hinge_continuous_but_not_at_curved_vertices
# note: Zhang et al. 2006, n = 1 only, for comparison: u_i in the geodesic polar chart of Eq. 21, alpha the chart angle of the ray from p_i to p (beta its angle in the face from the edge i -> j), R a rotation about the face normal; the ray has no direction at p_i itself
# ```
#
# ```eq 23
# tex: \Psi_i(\mathbf{p}) = \left( T_{\mathbf{p}_i \to \mathbf{p}}(\mathbf{e}_s)\, \phi_i(\mathbf{p}),\; T_{\mathbf{p}_i \to \mathbf{p}}(\mathbf{e}_t)\, \phi_i(\mathbf{p}) \right)
# code: refimpl.vertex.basis.zhang_evaluate
# test: tests/test_vertex_basis.py::test_zhang_interpolation_is_hinge_continuous_but_not_at_curved_vertices
# note: this basis is not stored: zhang_evaluate applies it to the vertex value directly (T is linear, so T(u_i) = u_s T(e_s) + u_t T(e_t)); not to be confused with the continuous basis Psi_i of section 2.3 used everywhere else in this chapter
# ```
#
# ```eq 24
# tex: \mathbf{u}(\mathbf{p}) = \sum_{v_i \in V} \Psi_i(\mathbf{p})\, \mathbf{u}_i = \sum_{c \in t} \phi_c(\mathbf{p})\, T_{\mathbf{p}_c \to \mathbf{p}}(u_c) \quad (\mathbf{p} \in t)
# code: refimpl.vertex.basis.zhang_evaluate, refimpl.vertex.basis.corner_limit_spread
# test: tests/test_vertex_basis.py::test_zhang_interpolation_is_hinge_continuous_but_not_at_curved_vertices
# note: continuous across edges after unfolding, but discontinuous at curved vertices: inside one face the limits along the two edges of a corner differ by |r_v - 1| alpha (errata E20); corner_limit_spread measures it, and Psi of section 2.3 has spread at round-off
# ```

# %%
if DEMO:
    from refimpl.vertex import basis

    hinge = []
    for L in (1, 2, 3):
        m = families.icosphere(L)
        u, _ = vertex.smoothest_field(m, 1)
        j = basis.edge_jump(m, u, 1)
        z = basis.corner_limit_spread(m, u, method="zhang").max()
        p = basis.corner_limit_spread(m, u, method="psi").max()
        print(f"icosphere({L}): Ψ jump (connection) {j['connection']:.1e}, Ψ jump (hinge)"
              f" {j['hinge']:.2e}; corner-limit spread: Zhang {z:.2e} rad, Ψ {p:.1e} rad")
        assert j["connection"] < 1e-12          # Ψ is continuous in the connection's sense
        # Ψ has one limit per corner (what is left is the closed form's series switch); Zhang's
        # interpolation has |r_v - 1| α, a thousand times more at least
        assert p < 1e-7 and z > 1e3 * p
        hinge.append(j["hinge"])
    # the hinge jump is the O(h²) difference between two connections with the same limit
    assert hinge[0] > 3 * hinge[1] > 9 * hinge[2]

# %% [markdown]
# ## 6. First-order operators and the energies of Eq. 5–6
#
# `basis.derivative_parts` returns div, curl, the reflected parts and the
# complex `∂u`, `∂̄u` inside every face. On a closed surface the integration by
# parts of the primer (Eq. 6) holds *exactly* for the discrete field — the
# boundary terms of neighbouring faces cancel because Ψ is continuous in the
# connection's sense — and it fixes the sign that errata E4 left open (E18):
# `E_A − E_H = +∫ κ |u|²`, $\kappa$ the curvature density $n K_t / |t|$ of the bundle.
#
# ```eq 5
# tex: E_D(\mathbf{u}) = \tfrac12 \int_M |\nabla\mathbf{u}|^2 dA = \tfrac12\, u^{\mathsf{H}} A\, u = \tfrac12 (E_A + E_H), \quad E_A = \tfrac12 \int_M \left[(\operatorname{div}\mathbf{u})^2 + (\operatorname{curl}\mathbf{u})^2\right] dA = 2 \int_M |\partial_z u|^2 dA,
# tex: \quad E_H = \tfrac12 \int_M \left[(\operatorname{div} F\mathbf{u})^2 + (\operatorname{curl} F\mathbf{u})^2\right] dA = 2 \int_M |\partial_{\bar z} u|^2 dA
# code: refimpl.vertex.basis.energies, refimpl.vertex.basis.derivative_parts, refimpl.vertex.basis.covariant_derivative, refimpl.vertex.basis.quadrature_points
# check: vertex.laplacian_psd
# test: tests/test_vertex_basis.py::test_energies_eq5_and_eq6_on_a_closed_surface, tests/test_vertex_basis.py::test_div_curl_of_planar_fields, tests/test_vertex_basis.py::test_frame_rotation_covariance
# note: on curved surfaces, for vertex-based n-fields, by quadrature of the closed-form covariant derivative inside each face; constants as in errata E3, counter-clockwise curls (errata E17); E_D is half the Bochner form of Eq. 26 to round-off
# ```
#
# ```eq 6
# tex: E_A(\mathbf{u}) - E_H(\mathbf{u}) = \int_M \kappa\, |\mathbf{u}|^2 \, dA \quad (\partial M = \emptyset), \qquad \kappa|_t = \frac{n K_t}{|t|}
# code: refimpl.vertex.basis.energies, refimpl.vertex.face_curvature
# test: tests/test_vertex_basis.py::test_energies_eq5_and_eq6_on_a_closed_surface
# note: the curvature term enters with the plus sign (errata E18, settling what E4 left open); exact for the discrete field because Psi is continuous in the connection's sense, so the per-face boundary terms cancel; closed surfaces only, the boundary term of E4 is not exercised here
# ```

# %%
if DEMO:
    m = families.delaunay_sphere(400, seed=1)
    for n in (1, 2, 4):
        u, lam = vertex.smoothest_field(m, n)
        E = basis.energies(m, u, n, order=9)
        print(f"n = {n}: E_D = {E['dirichlet']:.6f} = ½(E_A + E_H) = "
              f"{0.5 * (E['antiholomorphic'] + E['holomorphic']):.6f};  E_A − E_H = "
              f"{E['antiholomorphic'] - E['holomorphic']:.6f},  ∫κ|u|² = {E['curvature']:.6f}")
        assert abs(E["dirichlet"] - 0.5 * (E["antiholomorphic"] + E["holomorphic"])) < 1e-10 * E["dirichlet"]
        assert abs(E["antiholomorphic"] - E["holomorphic"] - E["curvature"]) < 1e-10 * E["antiholomorphic"]

# %% [markdown]
# ## 7. Singularities, strokes and the eigen-design of §4 (Figs. 14–15)
#
# `singularity_index` measures, per face, how far the field turns against the
# transport around the face, plus the face's curvature: a multiple of `1/n`.
# Interior edges cancel between neighbours, so the indices of any field that
# vanishes at no vertex sum to χ (Poincaré–Hopf). `design` prescribes
# singularities with a *trivial connection* (Crane, Desbrun, Schröder 2010):
# the smallest edge adjustment $\xi$ of the n-th power connection whose holonomy
# is `2π n · index` around every face — the curvature is moved into the chosen
# faces — **and** a multiple of 2π around every homology generator. The field
# is then the parallel section of `nρ + ξ` (transported along a spanning
# tree), and face $t$ shows exactly the prescribed index as long as
# `|ξ_e| < π` on every edge. Strokes are a soft penalty. The four situations of
# Fig. 15:

# %%
if DEMO:
    from fractions import Fraction

    from refimpl import TriMesh
    from pathlib import Path

    def near_face(m, p):
        return int(np.argmax(m.V[m.F].mean(axis=1) @ (np.asarray(p) / np.linalg.norm(p))))

    vertex_path = vertex.vertex_path  # shortest edge path, start to end

    def summary(m, u, n):
        idx = vertex.singularity_index(m, u, n)
        nz = [x for x in idx if x != 0]
        return f"{len(nz)} singular faces, indices {sorted(set(nz))}, Σ = {sum(nz, Fraction(0))}"

    S = families.icosphere(4)
    stroke = [vertex_path(S, int(np.argmax(S.V @ [1, 0, 0.3])), int(np.argmax(S.V @ [0, 1, -0.3])))]
    sing = {near_face(S, (0, 0, 1)): 1, near_face(S, (0, 0, -1)): 1,
            near_face(S, (1, 0, 0)): 1, near_face(S, (-1, 0, 0)): -1}
    cases = {
        "a smoothest": vertex.design(S, 1),
        "b stroke": vertex.design(S, 1, strokes=stroke),
        "c singularities": vertex.design(S, 1, singularities=sing),
        "d both": vertex.design(S, 1, strokes=stroke, singularities=sing),
    }
    for name, u in cases.items():
        err = np.degrees(vertex.stroke_alignment_error(S, u, 1, stroke))
        print(f"Fig. 15 {name:16s}: {summary(S, u, 1)}; stroke alignment max {err.max():.2f}°")
        idx = vertex.singularity_index(S, u, 1)
        assert sum(idx, Fraction(0)) == S.euler_characteristic            # Poincaré–Hopf
        if "singularities" in name or "both" in name:
            assert {int(f): idx[f] for f in np.flatnonzero(idx != 0)} == sing  # exactly as prescribed
        if "stroke" in name:
            assert err.max() < 5.0       # the stroke is followed to a few degrees

# %% [markdown]
# ### Handles: the generator rows
#
# On a surface of genus g the face rows alone do not fix the holonomy around
# the 2g non-contractible loops. `homology_generators` builds them by
# tree–cotree (a BFS tree of vertices, a spanning tree of faces on the other
# edges; each leftover edge closes one loop). Only the holonomy *mod 2π* is
# prescribed, so each loop keeps an integer $j$: with `ξ₀` the least-norm
# solution of the face rows and `Σ = Zᵀ(I − P)Z` the Schur complement of the
# loop rows, `‖ξ‖² = ‖ξ₀‖² + δᵀΣ⁻¹δ` (δ the change of the loop sums), and the
# code takes the $j$ that minimizes it among the 3^{2g} lattice points around
# the rounded one. Without these rows no parallel field exists: the old
# (face-rows-only) field has to twist, its energy is positive and, when the
# twist is strong, it picks up extra singularity pairs. Measured below on the
# shared genus-1 to genus-4 meshes (singularities at well-shaped faces far
# apart; `|hol|` is the largest handle holonomy left, wrapped to (−π, π]):

# %%
if DEMO:
    from refimpl.sampling import spread_faces  # well-shaped faces, far apart
    from refimpl.vertex.design import _adjusted_operators, smoothest_field_operators

    from refimpl.corpus import folder, have

    MESHES = folder()  # the mesh corpus, wherever refimpl.corpus finds each file

    def prescribe(m, n, seed=0):
        chi = m.euler_characteristic
        fs = spread_faces(m, n * abs(chi) + 2, seed=seed)
        s = {f: Fraction(1 if chi >= 0 else -1, n) for f in fs[:-2]}
        s[fs[-2]], s[fs[-1]] = Fraction(1, n), Fraction(-1, n)
        return s

    def exact(m, u, n, s):
        idx = vertex.singularity_index(m, u, n)
        return {int(f): idx[f] for f in np.flatnonzero(idx != 0)} == s

    print(f"{'mesh':14s} {'g':>2s} {'n':>2s} {'#sing':>5s} | {'|hol| free':>10s} {'λ·area free':>11s} "
          f"{'exact free':>10s} | {'|hol|':>7s} {'max|ξ|':>6s} {'exact':>5s}  Σ index")
    for name, ns in (("kitten.obj", (1, 4)), ("eight.off", (1, 4)), ("3holes.off", (1, 4)),
                     ("fertility.off", (1, 2))):
        if not have(name, section=f"§7 singularities on {name}"):
            continue
        m = TriMesh.from_file(MESHES / name)
        area = m.face_areas.sum()
        for n in ns:
            s = prescribe(m, n)
            free = vertex.trivial_connection(m, s, n, generators=False)
            A0, M0 = _adjusted_operators(m, n, free.xi)
            u0, lam0 = smoothest_field_operators(A0, M0, area)
            tc = vertex.trivial_connection(m, s, n)
            u = vertex.design(m, n, singularities=s)
            tot = sum(vertex.singularity_index(m, u, n), Fraction(0))
            print(f"{name:14s} {(2 - m.euler_characteristic) // 2:2d} {n:2d} {len(s):5d} | "
                  f"{np.abs(free.holonomy).max():10.3f} {lam0[0] * area:11.3g} {str(exact(m, u0, n, s)):>10s} | "
                  f"{np.abs(tc.holonomy).max():7.1e} {tc.max_abs:6.3f} {str(exact(m, u, n, s)):>5s}  {tot}")
            # with the generator rows: trivial holonomy, representable (|ξ| < π), exact indices
            assert np.abs(tc.holonomy).max() < 1e-10 and tc.max_abs < np.pi and exact(m, u, n, s)
            assert tot == m.euler_characteristic and np.abs(free.holonomy).max() > 0.1

# %% [markdown]
# fertility with a cross field (26 singularities) is the failure case: the
# adjustment exceeds π on some edge for every placement we tried (3.2–3.7 rad),
# the face curvature `4K_t` of this coarse mesh reaching 1.07; `design` raises
# `UnrepresentableSingularityError` there instead of returning wrong indices.
#
# ### Orientation of one singularity (§4.1, Fig. 14)
#
# Near a singularity of index `+1/n` the field is, to first order, `c w` with
# `c = ∂u` (an (n−1)-field), near `−1/n` it is `c w̄` with `c = ∂̄u` (an
# (n+1)-field); `w` is the position in the face frame. Turning the picture of
# the singularity by θ multiplies `c` by `exp(i(n ∓ 1)θ)`, so we call θ with
# `arg c = (n ∓ 1)θ` its orientation (defined modulo `2π/(n ∓ 1)`; a `+1`
# vector singularity has none: $n - 1 = 0$). `design(mesh, n,
# {face: (index, angle)})` keeps the trivial connection and changes its gauge:
# `ξ' = ξ + d0α` leaves every holonomy, hence every index, unchanged; α is
# constant on a disc around each oriented face (radius 0.4 × the distance to
# the nearest other singularity), which turns that part of the field rigidly,
# and harmonic in between — the least-norm choice, since `ξ ⊥ im d0`. Two
# independent measurements of the result: `∂u`/`∂̄u` at the face centroid
# (`singularity_orientation`) and the field's phase along the loop of one-ring
# vertices around the face, taken in world coordinates.

# %%
if DEMO:
    def loop_orientation(m, u, n, f, index):
        own = set(m.F[f])
        ring = np.array(sorted(set(m.F[np.isin(m.F, list(own)).any(axis=1)].ravel()) - own))
        e1, e2 = m.face_frames[f]
        rel = m.V[ring] - m.V[m.F[f]].mean(axis=0)
        phi = np.angle(rel @ e1 + 1j * (rel @ e2))
        d = u ** (1.0 / n)
        W = vertex.vertex_to_world(m, d / np.abs(d))[ring]
        z = (W @ e1 + 1j * (W @ e2)) ** n
        sg = 1 if index > 0 else -1
        return np.angle(np.sum(z / np.abs(z) * np.exp(-1j * sg * phi))) / (n - sg)

    def circ(a, b, per):
        return abs(np.angle(np.exp(1j * (a - b) * 2 * np.pi / per))) * per / (2 * np.pi)

    fig14 = {}
    for n, base, target in ((1, {near_face(S, (0, 0, 1)): 1, near_face(S, (0, 0, -1)): 1,
                                 near_face(S, (1, 0, 0)): 1}, (near_face(S, (-1, 0, 0)), -1)),
                            (2, {near_face(S, p): Fraction(1, 2) for p in
                                 [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0, 1, 0), (0, -1, 0)]},
                             (near_face(S, (-1, 0, 0)), Fraction(-1, 2)))):
        f, q = target
        per = 2 * np.pi / (n + 1)
        for theta in (0.0, 0.4, 0.8):
            u = vertex.design(S, n, singularities={**base, f: (q, theta)})
            fig14[n, theta] = u
            got = vertex.singularity_orientation(S, u, n, [f], [q])[0]
            loop = loop_orientation(S, u, n, f, q)
            print(f"n = {n}, index {str(q):>4s}, θ = {theta:.1f}: ∂̄u at the centroid "
                  f"{np.degrees(circ(got, theta, per)):.1e}° off, "
                  f"one-ring loop {np.degrees(circ(loop, theta, per)):.2f}° off; "
                  f"indices exact: {exact(S, u, n, {**base, f: Fraction(q)})}")
            assert np.degrees(circ(got, theta, per)) < 1e-9 and exact(S, u, n, {**base, f: Fraction(q)})
            assert np.degrees(circ(loop, theta, per)) < 5.0   # the mesh-scale offset discussed below

# %% [markdown]
# The centroid measurement matches to round-off by construction of the gauge
# (the three corners are multiplied by one phase). The one-ring loop is a
# world-geometry check that does not use `refimpl.vertex.basis`; its ≈1–3°
# offset is the mesh-scale structure of a face-centred singularity (it stays
# put under self-similar refinement: 2.77°, 2.69°, 2.67° in `arg c` on
# icosphere levels 3–5 for one face). Requested orientations also work on
# genus > 0 (`tests/test_vertex_design_genus.py`).
#
# ```fig 14
# note: icosphere(3), seen from the singular face; (a, c) a saddle (index -1) among three +1 singularities, requested orientation 0 and 0.8 rad; (b, d) a trisector (index -1/2) of a 2-field among five +1/2, orientation 0 and 0.8 rad; positions and indices unchanged, orientation set by a gauge change of the trivial connection (refimpl.vertex.design)
# image: 03_fig14.png
# ```
#
# ### The notes' own eigen-design (§4.1–4.3)
#
# The notes instead add the constraints to the eigenproblem: for each
# singular face remove the smoothness penalty of the part that must be
# singular (`2∫_s|∂u|²` for `+1/n`, `2∫_s|∂̄u|²` for `−1/n`; the Bochner
# energy splits as `|∇u|² = 2|∂u|² + 2|∂̄u|²`), reward the projection of `∂u`
# or `∂̄u` on the requested orientation in B, and for strokes penalize the
# derivative of the normal part along the stroke in A and reward the aligned
# part in B. The rewards single out a phase, so `refimpl.vertex.eigen_design`
# solves the real `2nV × 2nV` problem; `∫_s|∂u|²` and `∫_s|∂̄u|²` are the
# generated `vertex_dz_*` / `vertex_dzbar_*` kernels of §3 (they match Gauss
# quadrature of the pointwise closed-form ∂, ∂̄ to 1e-12 and add up to half the
# Bochner element). Side by side with the trivial-connection
# route on the Fig. 15 cases (icosphere(4); "exact" counts prescribed faces
# showing their index; "dist" the largest distance from a prescribed face to
# the nearest measured singularity, in units of the mean edge length):

# %%
if DEMO:
    from refimpl.vertex.eigen_design import eigen_design

    C = S.V[S.F].mean(axis=1)
    h = S.edge_lengths.mean()

    def row(u, n, sing, strokes):
        """The table entry, and (number of singular faces, prescribed faces hit, prescribed)."""
        idx = vertex.singularity_index(S, u, n)
        got = {int(f): idx[f] for f in np.flatnonzero(idx != 0)}
        out, hit, want = f"{len(got):2d} sing.", 0, {}
        if sing:
            want = {f: Fraction(x[0] if isinstance(x, tuple) else x) for f, x in sing.items()}
            hit = sum(got.get(f) == q for f, q in want.items())
            d = max(np.linalg.norm(C[list(got)] - C[f], axis=1).min() for f in want) / h
            out += f", exact {hit}/{len(want)}, dist {d:5.1f}h"
        if strokes:
            e = np.degrees(vertex.stroke_alignment_error(S, u, n, strokes))
            out += f", stroke {e.mean():.1f}° mean / {e.max():.1f}° max"
        return out, (len(got), hit, len(want))

    s1 = dict(sing)
    s1[near_face(S, (-1, 0, 0))] = (-1, 0.5)
    s2 = {near_face(S, p): Fraction(1, 2) for p in [(0, 0, 1), (0, 0, -1), (1, 0, 0), (-1, 0, 0)]}
    for n, sg in ((1, s1), (2, s2)):
        for case, (st_, sg_) in {"a": ((), None), "b": (stroke, None), "c": ((), sg),
                                 "d": (stroke, sg)}.items():
            # the trivial-connection route refuses orientations together with strokes (the
            # strokes fix the phase), so case d gives it the indices only
            sg_t = {f: (x[0] if isinstance(x, tuple) else x) for f, x in sg_.items()} \
                if (sg_ and len(st_)) else sg_
            ut = vertex.design(S, n, strokes=st_, singularities=sg_t)
            ue = eigen_design(S, n, strokes=st_, singularities=sg_)
            (t_txt, t_num), (e_txt, e_num) = row(ut, n, sg_, st_), row(ue, n, sg_, st_)
            print(f"n = {n} Fig. 15 {case}:  trivial connection: {t_txt:48s} |  eigen (notes): {e_txt}")
            assert t_num[1] == t_num[2]     # the trivial connection hits every prescribed face
            if n == 1:
                assert e_num[0] == 2        # the soft eigen-design keeps the two singularities of S²

# %% [markdown]
# What this shows. The soft eigen-design keeps the singularity *count* of the
# smoothest field: on the sphere a vector field keeps its two singularities
# and never creates the extra (+1, −1) pair that Fig. 15 c asks for, whatever
# the reward weight (at large weights the eigenvector simply localizes at the
# rewarded faces; `tests/test_vertex_eigen_design.py`). Where the count is
# right (four +1/2 for a 2-field) removing the penalty pulls the singularities
# onto or next to the requested faces (3 of 4 exactly, the last one face away).
# Strokes align to a few degrees, less tightly than the trivial-connection
# stroke solve at its default weight. The rewards are quadratic, so they fix an
# orientation only up to a sign of `c` (θ modulo π/(n ∓ 1)). The trivial
# connection is exact in every case it can represent and says so when it
# cannot (errata E40).

# %% [markdown]
# ### Smoothest 1-, 2-, 4- and 6-direction fields on shared meshes

# %%
if DEMO:
    from refimpl.corpus import folder, have

    MESHES = folder()  # the mesh corpus, wherever refimpl.corpus finds each file
    smooth = {}
    for name in ("spot.obj", "eight.off"):
        if not have(name, section=f"§7 smoothest fields on {name}"):
            continue
        m = TriMesh.from_file(MESHES / name)
        for n in ((1, 2, 4, 6) if name == "spot.obj" else (1, 2)):  # genus 2: keep the book fast
            u, lam = vertex.smoothest_field(m, n)
            smooth[name, n] = (m, u)
            print(f"{name:11s} χ = {m.euler_characteristic:+d}  n = {n}:  λ = {lam:.5g};  {summary(m, u, n)}")
            assert sum(vertex.singularity_index(m, u, n), Fraction(0)) == m.euler_characteristic and lam > 0

# %% [markdown]
# ### Pictures
#
# Every field is drawn by line integral convolution with `refimpl.plotting`
# (an n-field shows all its n directions), singular faces as spheres coloured
# by their measured index, strokes as green tubes; off screen into
# `REFIMPL_FIGURES` (default `./figures`). Skipped in codegen-only mode, like
# every demonstration cell.
#
# ```fig 15
# note: design on icosphere(3), n = 1: (a) smoothest, (b) one stroke, (c) prescribed singularities +1, +1, +1, -1, (d) both; surface LIC, measured singularities marked by index, the stroke drawn; singularities come from a trivial connection with generator rows (exact indices); the notes' own eigen formulation (refimpl.vertex.eigen_design) is compared in the table of section 7
# image: 03_fig15.png
# ```

# %%
if DEMO:
    from refimpl import plotting

    def direction_world(m, u, n):
        """One unit direction of a power-represented n-field at each vertex (world)."""
        return vertex.vertex_to_world(m, np.exp(1j * np.angle(u) / n))

    def marks(m, u, n):
        """The measured singularities of u: face centroids and indices."""
        idx = vertex.singularity_index(m, u, n)
        return plotting.singularities_at(m, {int(f): idx[f] for f in np.flatnonzero(idx != 0)}, on="face")

    def draw(m, fields, titles, name, strokes=(), camera=None):
        return plotting.draw_fields(m, [direction_world(m, u, n) for u, n in fields], titles, name,
                                    n=[n for _, n in fields], singularities=[marks(m, u, n) for u, n in fields],
                                    strokes=strokes, camera=camera)

    S2 = families.icosphere(3)
    st2 = [vertex_path(S2, int(np.argmax(S2.V @ [1, 0, 0.3])), int(np.argmax(S2.V @ [0, 1, -0.3])))]
    sg2 = {near_face(S2, (0, 0, 1)): 1, near_face(S2, (0, 0, -1)): 1,
           near_face(S2, (1, 0, 0)): 1, near_face(S2, (-1, 0, 0)): -1}
    fig15 = [(vertex.design(S2, 1), 1), (vertex.design(S2, 1, strokes=st2), 1),
             (vertex.design(S2, 1, singularities=sg2), 1), (vertex.design(S2, 1, strokes=st2, singularities=sg2), 1)]
    for k, (u, _) in enumerate(fig15):
        assert sum(vertex.singularity_index(S2, u, 1), Fraction(0)) == 2
    # seen from the side of the stroke and of the +1 at (1, 0, 0), z up
    cam15 = [(3.2, 2.2, 1.5), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    draw(S2, fig15, ["a smoothest", "b stroke", "c singularities", "d both"], "03_fig15.png",
         strokes=[[], [S2.V[p_] for p_ in st2], [], [S2.V[p_] for p_ in st2]], camera=cam15)
    f1 = near_face(S2, (-1, 0, 0))
    b1 = {near_face(S2, (0, 0, 1)): 1, near_face(S2, (0, 0, -1)): 1, near_face(S2, (1, 0, 0)): 1}
    b2 = {near_face(S2, p): Fraction(1, 2) for p in [(0, 0, 1), (0, 0, -1), (1, 0, 0), (0, 1, 0), (0, -1, 0)]}
    pics = [(vertex.design(S2, 1, singularities={**b1, f1: (-1, th)}), 1) if n == 1 else
            (vertex.design(S2, 2, singularities={**b2, f1: (Fraction(-1, 2), th)}), 2)
            for th, n in ((0.0, 1), (0.0, 2), (0.8, 1), (0.8, 2))]
    draw(S2, pics, ["a saddle, θ = 0", "b trisector, θ = 0", "c saddle, θ = 0.8 rad", "d trisector, θ = 0.8 rad"],
         "03_fig14.png", camera=[(-4.6, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
    if ("spot.obj", 1) in smooth:
        m = smooth["spot.obj", 1][0]
        draw(m, [(smooth["spot.obj", n][1], n) for n in (1, 2, 4, 6)],
             [f"spot, n = {n}" for n in (1, 2, 4, 6)], "03_spot_smoothest.png")

# %% [markdown]
# ## 8. What the vertex representation buys, measured
#
# * **Continuity**: Ψ is continuous across every edge to round-off (§5 above)
#   and has one value per vertex; the covariant derivative is finite everywhere
#   and given in closed form per face. The naive parallel-transport
#   interpolation has direction jumps of `|r_v − 1| α` at curved vertices.
# * **Accuracy**: the Bochner spectrum converges at rate 2 for n = 1, 2, 4,
#   with the Galerkin (phase-carrying) mass and with the lumped mass.
# * **n-fields for free**: the n-th power only multiplies angles by n.
# * **Exact topology control**: singularity indices are integers / n by
#   construction and satisfy Poincaré–Hopf exactly; prescribed singularities are
#   reproduced exactly on every genus once the generator holonomies are
#   trivial (shared meshes of genus 1–4 above), with a per-singularity
#   orientation for index ±1/n.
# * **Costs**: a frame per vertex (and, for evaluation, per face), transition
#   angles and a per-face curvature must be stored; there is no Hodge
#   decomposition in this representation (notes §5); a singularity sits in a
#   face and needs a turn of `2π n · index` over its three edges, so needle
#   faces and coarse curved meshes (fertility with a cross field) cannot carry
#   every configuration exactly; the notes' soft eigen-design does not create
#   singularity pairs.
