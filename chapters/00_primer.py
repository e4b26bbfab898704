# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 00 · Primer: the four parts of a covariant derivative
#
# The Introduction of the notes (§3.4) splits the covariant derivative of a
# tangent field into four pieces (Eq. 4), regroups them into a holomorphic and
# an anti-holomorphic part, and from there writes the Dirichlet energy as a sum
# of two energies (Eq. 5) whose difference is a boundary term plus a curvature
# term (Eq. 6). Later chapters discretize every one of these objects, so their
# constants and signs have to be right. Here we check them where nothing can
# hide: in the flat plane, where the Levi-Civita derivative of a field is its
# ordinary Jacobian and Gaussian curvature vanishes, for polynomial fields with
# *symbolic* coefficients — so each identity is proved for a whole family of
# fields, not sampled at a few.
#
# Our reading of the symbols, fixed once:
#
# * $u = (u1, u2)$, and $\nabla u$ is the matrix $G$ with `G[r, c] = ∂u_r/∂x_c`, so
#   that the directional derivative is $\nabla _w u = G w$;
# * `div u = ∂x u1 + ∂y u2` and `curl u = ∂x u2 − ∂y u1` (counter-clockwise
#   positive: the rotation field `(−y, x)` has curl `+2`);
# * `J = [[0, −1], [1, 0]]` (quarter turn), `F = [[1, 0], [0, −1]]` (reflection).
#
# What we find is collected in `chapters/errata.md` (entries E2–E4); the
# assertions below are the proofs, and `tests/test_conventions.py` re-runs this
# chapter.

# %% [markdown]
# **Learning goals.** The four parts of the covariant derivative (Eq. 4), the holomorphic
# and anti-holomorphic split, the energy identities of Eq. 5–6, each checked symbolically
# in the plane.
#
# **Prerequisites.** Multivariable calculus, complex numbers; Introduction §3 of the
# notes.
#
# **Time.** Reading about 12 minutes (1095 words of prose at 120 words a minute and 94 lines of
# code at 30 a minute); running it takes about 22 s without the mesh corpus and 14 s with it,
# as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** none graded in this chapter (see `docs/exercises.md`).

# %%
import itertools

import sympy as sp

from refimpl.codegen import emit

CHECKS = not emit.codegen_only()  # nothing here feeds the emitter

x, y = sp.symbols("x y", real=True)
I2, J, Fm = sp.eye(2), sp.Matrix([[0, -1], [1, 0]]), sp.Matrix([[1, 0], [0, -1]])


def poly_field(degree, name):
    """A planar field whose components are general polynomials of `degree`."""
    comps = []
    for c in (1, 2):
        coeffs = [sp.Symbol(f"{name}{c}_{i}{j}", real=True)
                  for i in range(degree + 1) for j in range(degree + 1 - i)]
        monos = [x**i * y**j for i in range(degree + 1) for j in range(degree + 1 - i)]
        comps.append(sum(a * m for a, m in zip(coeffs, monos)))
    return sp.Matrix(comps)


def jac(u):
    return u.jacobian([x, y])


def div(u):
    return sp.diff(u[0], x) + sp.diff(u[1], y)


def curl(u, sign=1):
    return sign * (sp.diff(u[1], x) - sp.diff(u[0], y))


def is_zero(m):
    return sp.expand(m) == (sp.zeros(*m.shape) if hasattr(m, "shape") else 0)


# %% [markdown]
# ## Tangent vectors, frames and transport (Eq. 1–2, Fig. 1)
#
# Before derivatives, the objects. The notes (§3.1) call two curves through a
# point $\mathbf{p}$ *tangent* when their images in a chart $\mathbf{x}$ have the same
# velocity there, Eq. 1: $(\mathbf{x}\circ c_1)'(0) = (\mathbf{x}\circ c_2)'(0)$; a
# tangent vector is a class of such curves. The definition names a chart,
# but the relation does not depend on it: a change of chart multiplies both
# velocities by the same Jacobian. With a frame $(\mathbf{e}_1, \mathbf{e}_2)$ a vector
# has two components, Eq. 2: $\mathbf{u} = u^1 \mathbf{e}_1 + u^2 \mathbf{e}_2$. Below,
# sympy checks both on the unit sphere with two different charts (spherical
# angles and stereographic coordinates): two curves with the same velocity in
# one chart have the same velocity in the other, and the same 3-D tangent
# vector, whose components in the coordinate frame of either chart rebuild it.
#
# ```eq 1
# tex: (\mathbf{x} \circ c_1)'(0) = (\mathbf{x} \circ c_2)'(0)
# cell: next
# note: tangency of curves, checked symbolically to be independent of the chart (spherical angles versus stereographic coordinates on the unit sphere)
# ```
#
# ```eq 2
# tex: \mathbf{u} = u^1 \mathbf{e}_1 + u^2 \mathbf{e}_2
# code: refimpl.face.to_complex, refimpl.face.from_complex
# cell: next
# note: components in a frame; refimpl's face and vertex frames write them as one complex number u^1 + i u^2 (chapter 00_conventions section 4)
# ```

# %%
if CHECKS:
    s_, a_, b_, c_, d_ = sp.symbols("s a b c d", real=True)
    th0, ph0 = sp.Rational(7, 10), sp.Rational(3, 10)          # the point p, in spherical angles

    def sph(th, ph):                                             # chart 1 (inverse): angles -> R^3
        return sp.Matrix([sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph), sp.cos(th)])

    def stereo(X):                                               # chart 2: R^3 -> plane, from the north pole
        return sp.Matrix([X[0] / (1 - X[2]), X[1] / (1 - X[2])])

    # two curves through p with the same chart-1 velocity (a, b) but different accelerations
    c1 = sph(th0 + a_ * s_, ph0 + b_ * s_)
    c2 = sph(th0 + a_ * s_ + c_ * s_**2, ph0 + b_ * s_ + d_ * s_**3)
    v1 = [sp.diff(stereo(c), s_).subs(s_, 0) for c in (c1, c2)]
    assert is_zero(sp.simplify(v1[0] - v1[1]))                  # Eq. 1 holds in chart 2 too
    u3 = [sp.diff(c, s_).subs(s_, 0) for c in (c1, c2)]
    assert is_zero(sp.simplify(u3[0] - u3[1]))                  # the same vector of R^3
    e1, e2 = (sp.diff(sph(sp.Symbol("T"), sp.Symbol("P")), q).subs({"T": th0, "P": ph0}) for q in ("T", "P"))
    assert is_zero(sp.simplify(u3[0] - (a_ * e1 + b_ * e2)))     # Eq. 2: components (a, b) in frame 1
    print("Eq. 1 is chart-independent and Eq. 2 rebuilds the vector: proved for all a, b, c, d")

# %% [markdown]
# A *connection* is what compares vectors at different points: it transports
# a vector along a path $C$ from $\mathbf{p}$ to $\mathbf{q}$ (the notes' Fig. 1). On
# the unit sphere, Levi-Civita transport keeps the vector tangent while
# turning it as little as possible, $\dot{\mathbf{v}} = -(\mathbf{v}\cdot\dot{\mathbf{n}})\,\mathbf{n}$.
# Along a circle of latitude at colatitude $\theta$ the coordinate frame
# $(\mathbf{e}_\theta, \mathbf{e}_\varphi)$ turns against the transported vector at the
# rate $\cos\theta$: after a full turn the vector comes back rotated by
# $2\pi(1 - \cos\theta)$ modulo $2\pi$, the area of the cap (the holonomy is the
# enclosed curvature, chapter 01_face_connections §2 for meshes). The cell
# integrates the transport numerically and asserts that rate, then draws it.
#
# ```fig 1
# note: Levi-Civita transport of one vector along a circle of latitude of the unit sphere from p to q, with the coordinate frames at p and q; the angle to the frame changes at rate cos(theta), asserted against the numerical transport
# image: 00_fig1_transport.png
# ```

# %%
if CHECKS:
    import matplotlib.pyplot as plt
    import numpy as np

    from refimpl import plotting

    theta = 1.0

    def on_latitude(ph):
        return np.array([np.sin(theta) * np.cos(ph), np.sin(theta) * np.sin(ph), np.cos(theta)])

    def frame(ph):
        e_t = np.array([np.cos(theta) * np.cos(ph), np.cos(theta) * np.sin(ph), -np.sin(theta)])
        e_p = np.array([-np.sin(ph), np.cos(ph), 0.0])
        return e_t, e_p

    def transport(v0, ph_end, steps=4000):
        """RK4 for dv/dφ = −(v · dn/dφ) n along the latitude (n = position on the unit sphere)."""
        h = ph_end / steps
        f = lambda ph, v: -(v @ np.array([-np.sin(theta) * np.sin(ph), np.sin(theta) * np.cos(ph), 0.0])) * on_latitude(ph)  # noqa: E731
        out, v = [v0], v0.copy()
        for k in range(steps):
            ph = k * h
            k1 = f(ph, v)
            k2 = f(ph + h / 2, v + h / 2 * k1)
            k3 = f(ph + h / 2, v + h / 2 * k2)
            k4 = f(ph + h, v + h * k3)
            v = v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(v)
        return np.array(out)

    e_t0, e_p0 = frame(0.0)
    V = transport(e_t0, 2 * np.pi)
    phs = np.linspace(0, 2 * np.pi, len(V))
    ang = np.unwrap([np.arctan2(v @ frame(ph)[1], v @ frame(ph)[0]) for v, ph in zip(V, phs)])
    # the angle to (e_θ, e_φ) decreases at the rate cos θ; the loop's holonomy is the cap's area
    assert np.abs(ang - (-np.cos(theta) * phs)).max() < 1e-8
    hol = (ang[-1] + 2 * np.pi) % (2 * np.pi)
    assert abs(hol - 2 * np.pi * (1 - np.cos(theta)) % (2 * np.pi)) < 1e-8
    print(f"holonomy around the latitude θ = {theta}: {hol:.10f} = 2π(1 − cos θ) mod 2π")

# %% [markdown]
# The picture: the transported vector (red) along the first $0.6\pi$ of the latitude $C$,
# and the coordinate frames at its ends $p$ and $q$, against which it turns.

# %%
if CHECKS:
    fig = plt.figure(figsize=(6.4, 5.2), dpi=100)
    ax = fig.add_subplot(projection="3d")
    uu, vv = np.meshgrid(np.linspace(0, 2 * np.pi, 40), np.linspace(0, np.pi, 20))
    ax.plot_wireframe(np.sin(vv) * np.cos(uu), np.sin(vv) * np.sin(uu), np.cos(vv), color="0.85", linewidth=0.4)
    end = int(0.3 * (len(V) - 1))                 # q: 0.6π along the latitude
    path = np.array([on_latitude(ph) for ph in phs[:end + 1]])
    ax.plot(*path.T, color="k", linewidth=2)
    for k in np.linspace(0, end, 7).astype(int):
        x0 = on_latitude(phs[k])
        ax.quiver(*x0, *(0.35 * V[k]), color="crimson", linewidth=1.8, arrow_length_ratio=0.25)
    for k, lab in ((0, "p"), (end, "q")):
        x0 = on_latitude(phs[k])
        for e_, col in zip(frame(phs[k]), ("#1f78b4", "#33a02c")):
            ax.quiver(*x0, *(0.25 * e_), color=col, linewidth=1.2, arrow_length_ratio=0.3)
        ax.text(*(1.12 * x0), lab, fontsize=13)
    ax.text(*(1.1 * on_latitude(phs[end // 2])), "C", fontsize=13)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=32, azim=54)       # facing the middle of the path
    ax.set_xlim(-0.75, 0.75)
    ax.set_ylim(-0.75, 0.75)
    ax.set_zlim(-0.75, 0.75)
    ax.set_axis_off()
    from matplotlib.lines import Line2D

    ax.legend(handles=[Line2D([], [], color="crimson", lw=2, label="transported vector"),
                       Line2D([], [], color="#1f78b4", lw=2, label="frame $e_\\theta$"),
                       Line2D([], [], color="#33a02c", lw=2, label="frame $e_\\varphi$")],
              loc="lower left", fontsize=9, frameon=False)
    fig.tight_layout()
    fig.savefig(plotting.figures_dir() / "00_fig1_transport.png")
    plt.close(fig)

# %% [markdown]
# ## Eq. 4 as printed, and as it has to read
#
# Eq. 4 claims `∇u = ½[I div u + J curl u + F div(Fu) + JF curl(Fu)]`. We
# evaluate the right-hand side for a general cubic field and compare it with
# $G$, and also with `Gᵀ` and with the clockwise curl, in case the notes meant
# one of those readings.

# %%
if CHECKS:
    u = poly_field(3, "a")
    G = jac(u)
    Fu = Fm * u

    def eq4(last, sign):
        return (I2 * div(u) + J * curl(u, sign) + Fm * div(Fu) + last * curl(Fu, sign)) / 2

    readings = {}
    for (lname, last), sign, (gname, target) in itertools.product(
        (("JF", J * Fm), ("FJ", Fm * J)), (1, -1), (("G", G), ("G^T", G.T))
    ):
        readings[(lname, "ccw" if sign == 1 else "cw", gname)] = is_zero(eq4(last, sign) - target)
    for k, ok in readings.items():
        print(f"last term {k[0]}, curl {k[1]:3s}, compared with {k[2]:3s}: {'holds' if ok else 'fails'}")
    assert not readings[("JF", "ccw", "G")]       # as printed, our reading: wrong
    assert readings[("FJ", "ccw", "G")]           # E2: the last factor is F J = -J F
    assert readings[("JF", "cw", "G^T")]          # the printed form needs both other conventions

# %% [markdown]
# As printed, Eq. 4 is false under the reading above: the last term has the
# wrong sign. It holds with `F J` ($= -J F$) in place of `J F`, or — leaving the
# formula alone — only if $\nabla u$ means the transposed Jacobian *and* curl is
# taken clockwise. We keep the natural conventions and use
#
# `∇u = ½[I div u + J curl u + F div(Fu) + F J curl(Fu)]`  (erratum E2).
#
# The corrected form is also the only one consistent with the next line of the
# notes, once its typo is fixed (`∇u = ∂u + F ∂̄u`; the notes print `∂` twice):
# with `∂u = ½(I div u + J curl u)` and `∂̄u = ½(I div(Fu) + J curl(Fu))`, the
# product `F ∂̄u` produces exactly `F J curl(Fu)`.
#
# ```eq 4
# tex: \nabla \mathbf{u} = \tfrac12 \left[ I\, \nabla\cdot\mathbf{u} + J\, \nabla\times\mathbf{u} + F\, \nabla\cdot(F\mathbf{u}) + F J\, \nabla\times(F\mathbf{u}) \right] = \partial\mathbf{u} + F\,\bar{\partial}\mathbf{u}
# code: refimpl.vertex.basis.derivative_parts, refimpl.vertex.basis.covariant_derivative
# test: tests/test_conventions.py::test_primer_chapter, tests/test_vertex_basis.py::test_div_curl_of_planar_fields
# cell: next
# note: corrected form (errata E2, E2b): the last term carries F J = -J F, and the second line reads F times the conjugate derivative; G[r, c] = du_r/dx_c, counter-clockwise curl
# ```

# %%
if CHECKS:
    d_u = (I2 * div(u) + J * curl(u)) / 2
    dbar_u = (I2 * div(Fu) + J * curl(Fu)) / 2
    assert is_zero(d_u + Fm * dbar_u - G)  # ∇u = ∂u + F ∂̄u
    # Only the J term is antisymmetric: the other three are symmetric matrices.
    for term in (I2 * div(u), Fm * div(Fu), Fm * J * curl(Fu)):
        assert is_zero(term - term.T)
    assert is_zero(J * curl(u) + (J * curl(u)).T)

# %% [markdown]
# ## The complex picture
#
# Encode vectors as `a + i b` and the matrices `αI + βJ` as `α + iβ`. With
# $z = x + i y$, $u = u1 + i u2$ and the Wirtinger derivatives
# `∂_z = ½(∂x − i ∂y)`, `∂_z̄ = ½(∂x + i ∂y)`:
#
# * `∂_z u = ½(div u + i curl u)` is the complex number of the matrix `∂u`;
# * `∂_z̄ u = ½(div(Fu) − i curl(Fu))` is the **conjugate** of the complex
#   number of `∂̄u`;
# * the directional derivative is `∇_w u = (∂_z u) w + (∂_z̄ u) w̄`.
#
# So "J becomes i, F becomes conjugation" (end of §3.4) works, with the
# conjugation landing on `∂̄u` as well as on `w`.

# %%
if CHECKS:
    uc = u[0] + sp.I * u[1]
    dz = (sp.diff(uc, x) - sp.I * sp.diff(uc, y)) / 2
    dzbar = (sp.diff(uc, x) + sp.I * sp.diff(uc, y)) / 2
    assert is_zero(dz - (div(u) + sp.I * curl(u)) / 2)
    assert is_zero(dzbar - (div(Fu) - sp.I * curl(Fu)) / 2)
    w1, w2 = sp.symbols("w1 w2", real=True)
    Gw = G * sp.Matrix([w1, w2])
    assert is_zero(Gw[0] + sp.I * Gw[1] - (dz * (w1 + sp.I * w2) + dzbar * (w1 - sp.I * w2)))

# %% [markdown]
# ## Eq. 5: the energy constants
#
# Pointwise, with the Frobenius norm `|A|² = Σ A_rc²` (the norm for which
# $|\nabla u|^2$ is the usual sum of squared partials), the four matrices `I, J, F,
# FJ` are orthogonal with squared norm 2 each, so
#
# `|∇u|² = ½(div² u + curl² u) + ½(div²(Fu) + curl²(Fu))`
#
# and `|∂u|² = ½(div² u + curl² u)`, `|∂̄u|² = ½(div²(Fu) + curl²(Fu))`. With
# `E_D = ½∫|∇u|²` and `E_A = ½∫(div² + curl²)` as printed, the claimed split
# `E_D = ½(E_A + E_H)` holds exactly when `E_H = ∫|∂̄u|²` is read with the
# **Frobenius** norm of the matrix `∂̄u`. Read with the modulus of its complex
# number (which is half as large squared), the split would become
# `E_D = ½E_A + E_H`. In complex terms the consistent constants are
# `E_A = 2∫|∂_z u|²`, `E_H = 2∫|∂_z̄ u|²`, `E_D = ∫(|∂_z u|² + |∂_z̄ u|²)`
# (erratum E3). We check pointwise, then integrate over the unit square.
#
# ```eq 5
# tex: E_D(\mathbf{u}) = \tfrac12 \int_M |\nabla\mathbf{u}|^2 dA = \tfrac12 (E_A + E_H), \quad E_A = \tfrac12 \int_M \left[(\nabla\cdot\mathbf{u})^2 + (\nabla\times\mathbf{u})^2\right] dA, \quad E_H = \int_M \|\bar{\partial}\mathbf{u}\|_F^2 dA = \tfrac12 \int_M \left[(\nabla\cdot F\mathbf{u})^2 + (\nabla\times F\mathbf{u})^2\right] dA
# code: refimpl.vertex.basis.energies
# check: vertex.laplacian_psd
# test: tests/test_conventions.py::test_primer_chapter, tests/test_vertex_basis.py::test_energies_eq5_and_eq6_on_a_closed_surface
# cell: next
# note: constants as in errata E3: E_H uses the Frobenius norm of the 2x2 matrix of the conjugate derivative (with the complex modulus the split would be E_D = E_A/2 + E_H)
# ```

# %%
if CHECKS:
    frob = lambda A: sum(a**2 for a in A)  # noqa: E731
    assert is_zero(frob(G) - (div(u) ** 2 + curl(u) ** 2) / 2 - (div(Fu) ** 2 + curl(Fu) ** 2) / 2)
    assert is_zero(frob(dbar_u) - (div(Fu) ** 2 + curl(Fu) ** 2) / 2)
    assert is_zero(frob(d_u) - 2 * (dz * sp.conjugate(dz)))
    assert is_zero(frob(dbar_u) - 2 * (dzbar * sp.conjugate(dzbar)))

    v = poly_field(2, "b")  # integrals: keep the degree low so sympy stays fast
    Gv, Fv = jac(v), Fm * v

    def square(f):
        return sp.integrate(sp.integrate(sp.expand(f), (x, 0, 1)), (y, 0, 1))

    E_D = square(frob(Gv)) / 2
    E_A = square(div(v) ** 2 + curl(v) ** 2) / 2
    dbar_v = (I2 * div(Fv) + J * curl(Fv)) / 2
    E_H = square(frob(dbar_v))
    assert sp.expand(E_D - (E_A + E_H) / 2) == 0
    E_H_modulus = square(((div(Fv) / 2) ** 2 + (curl(Fv) / 2) ** 2))
    assert sp.expand(E_D - (E_A / 2 + E_H_modulus)) == 0  # the other reading's split

# %% [markdown]
# ## Eq. 6 in the plane
#
# With $K = 0$, Eq. 6 says `E_A − E_H` is a boundary term. Indeed
# `E_A − E_H = ½∫[(div² + curl²)(u) − (div² + curl²)(Fu)] = 2∫ det ∇u`, and the
# Jacobian determinant is a divergence, `det ∇u = ∂x(u1 ∂y u2) − ∂y(u1 ∂x u2)`.
# Green's theorem turns it into `2∮ u1 du2 = ∮ (u1 du2 − u2 du1)`, i.e.
#
# `E_A − E_H = ∮_∂M u × ∂_s u ds`,
#
# with the boundary traversed counter-clockwise, `s` its arclength and
# `a × b = a1 b2 − a2 b1`. The notes write the integrand as `u × (∇u)` with
# `dA`; it is a line integral of `u` crossed with its derivative *along the
# boundary* (erratum E4; constant 1 and sign confirmed). We check it on the
# unit square, side by side, and then for a compactly supported field (a
# polynomial times the bump $(1-x^2)^2(1-y^2)^2$ on `[−1, 1]²`), where the boundary
# term vanishes and the two energies agree.
#
# ```eq 6
# tex: E_A(\mathbf{u}) - E_H(\mathbf{u}) = \oint_{\partial M} \mathbf{u} \times \partial_s \mathbf{u} \, ds + \int_M K |\mathbf{u}|^2 dA
# code: refimpl.vertex.basis.energies
# test: tests/test_conventions.py::test_primer_chapter, tests/test_vertex_basis.py::test_energies_eq5_and_eq6_on_a_closed_surface
# cell: next
# note: corrected boundary term (errata E4): a counter-clockwise line integral of u crossed with its arclength derivative; the plus sign of the curvature term is confirmed on curved surfaces (errata E18), this chapter checks the flat case K = 0
# ```

# %%
if CHECKS:
    assert is_zero(Gv.det() - (sp.diff(v[0] * sp.diff(v[1], y), x) - sp.diff(v[0] * sp.diff(v[1], x), y)))
    s_ = sp.symbols("s", real=True)
    # counter-clockwise sides of the unit square: (start, unit tangent)
    sides = [((0, 0), (1, 0)), ((1, 0), (0, 1)), ((1, 1), (-1, 0)), ((0, 1), (0, -1))]
    boundary = 0
    for (x0, y0), (tx, ty) in sides:
        sub = {x: x0 + s_ * tx, y: y0 + s_ * ty}
        vs = v.subs(sub)
        dv = sp.diff(vs, s_)
        boundary += sp.integrate(sp.expand(vs[0] * dv[1] - vs[1] * dv[0]), (s_, 0, 1))
    assert sp.expand((E_A - E_H) - boundary) == 0

    bump = (1 - x**2) ** 2 * (1 - y**2) ** 2
    wc = bump * sp.Matrix([1 + 2 * x - y**2, x * y - 3 * y])
    Gw_, Fw_ = jac(wc), Fm * wc

    def box(f):
        return sp.integrate(sp.integrate(sp.expand(f), (x, -1, 1)), (y, -1, 1))

    E_A_c = box(div(wc) ** 2 + curl(wc) ** 2) / 2
    E_H_c = box(div(Fw_) ** 2 + curl(Fw_) ** 2) / 2
    assert E_A_c == E_H_c and E_A_c > 0
    print("compactly supported field: E_A = E_H =", E_A_c)
