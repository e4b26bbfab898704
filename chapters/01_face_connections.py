# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 01b · Face-based fields: connection, holonomy, singularities
#
# The first half of the face-based chapter (`01_face_based.py`) treated a face
# field as an element of a vector space: gradients, divergence, curl and the
# Hodge decomposition (notes Part I §1–§4). This half asks how the vectors of
# *neighbouring* faces are compared — which needs a connection — and what
# follows from it: holonomy, the index of a singularity, n-direction and
# polyvector fields, the smoothest field and fields with prescribed
# singularities (Part I §5–§6, with the Introduction §3.4 for the continuous
# notions).
#
# Everything is computed by `refimpl.face` (modules `connection`, `rosy`,
# `trivial`); every number printed below is recomputed when the chapter runs.
# The chapter emits no kernel: under `REFIMPL_CODEGEN_ONLY=1` (what
# `tools/regen.py` sets) it imports one module and stops, writing nothing.

# %% [markdown]
# **Learning goals.** The discrete Levi-Civita connection by hinge maps, holonomy = angle
# defect, tree–cotree generators, n-direction fields, indices and Poincaré–Hopf, smoothest
# fields and trivial connections.
#
# **Prerequisites.** Chapter 01 · face-based fields; notes Part I §5–7.
#
# **Time.** Reading about 27 minutes (2291 words of prose at 120 words a minute and 247 lines
# of code at 30 a minute); running it takes about 22 s without the mesh corpus and 32 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** E04 The angle defect and discrete Gauss–Bonnet (6 points, §2); E09
# Holonomy of the discrete Levi-Civita connection (6 points, §1); E10 The smoothest face
# n-direction field (8 points, §6). About 45 minutes each; list and hints in
# `docs/exercises.md`, grading with `python -m verification grade`.

# %%
from refimpl.codegen import emit

CHAPTER = "chapters/01_face_connections.py"
DEMO = not emit.codegen_only()

if DEMO:
    import os
    from fractions import Fraction
    from pathlib import Path

    import numpy as np

    from refimpl import TriMesh, families
    from refimpl import face

    np.set_printoptions(precision=4, suppress=True)
    from refimpl.corpus import folder, have

    MESHES = folder()  # the mesh corpus, wherever refimpl.corpus finds each file

# %% [markdown]
# ## 1. Dual edges and the hinge map
#
# A face field lives on faces, so the natural "edges" between its values are
# the **dual edges**: one per interior primal edge, joining the two faces that
# share it. refimpl orients the dual edge of the canonical edge $e = (i, j)$
# (`i < j`) from its left face `L = edge_faces[e, 0]` (the face that runs
# `i → j`) to its right face `R = edge_faces[e, 1]`. A dual-edge array has one
# entry per interior edge, in canonical edge order (`face.interior_edges(mesh)`
# lists the primal index of each); boundary edges have no dual edge.
#
# Two triangles sharing an edge can be laid flat without distortion: rotate
# one about the common edge until it lies in the plane of the other (the
# *hinge map*). In the flattened pair, "the same vector" in both triangles
# simply means the same arrow, translated. Rotating about the edge keeps the
# edge direction $t$ fixed, so the angle a vector makes with $t$ is what is
# preserved. If $\theta _L$, $\theta _R$ are the angles of $t$ in the two face frames, the
# complex coordinates are related by
#
# $$ z_R = e^{\,i\rho_e} z_L, \qquad \rho_e = \theta_R - \theta_L , $$
#
# which is the discrete Levi-Civita connection (`face.levi_civita_connection`,
# wrapped to $(-\pi, \pi]$). Any other metric connection adds one angle
# $\varphi_e$ per dual edge, a rotation inside the target face after the
# translation: $z_R = e^{i(\rho_e + \varphi_e)} z_L$. This is the discrete
# form of the transport formula Eq. 3 of the Introduction: there, a rotation
# by the integral of the connection 1-form along the path; here, a product of
# one rotation per dual edge crossed (`face.transport_path`).
#
# ```eq 3
# tex: z_R = e^{i(\rho_e + \varphi_e)} z_L,\quad \rho_e = \theta_R(t) - \theta_L(t)
# code: refimpl.face.levi_civita_connection, refimpl.face.transport, refimpl.face.transport_path
# check: face.holonomy_angle_defect
# test: tests/test_face_connection.py::test_hinge_transport_is_the_rotation_about_the_shared_edge
# note: discrete parallel transport across one dual edge; transport along a dual path multiplies these rotations
# ```

# %% [markdown]
# ### The four steps of Fig. 4, computed
#
# ```fig 4
# note: a folded hinge; unfold, translate, rotate by φ, fold back — compared with exp(i(ρ+φ)) z
# image: 01b_fig4_transport.png
# ```
#
# Take a folded pair of triangles, a vector `u` in $L$ and an extra rotation
# `φ = 0.5`. We perform the four steps of the notes' Fig. 4 with explicit 3-D
# rotations and compare the result with the one-line complex formula.

# %%
if DEMO:
    V2 = np.array([[0.0, 0, 0], [1, 0, 0], [0.35, 0.9, 0], [0.55, -0.55, 0.65]])
    hinge = TriMesh(V2, np.array([[0, 1, 2], [1, 0, 3]]))
    ef = np.asarray(hinge.edge_faces)[face.interior_edges(hinge)][0]
    L, R = int(ef[0]), int(ef[1])
    nL, nR = hinge.face_normals[L], hinge.face_normals[R]
    t = V2[1] - V2[0]
    t = t / np.linalg.norm(t)

    def rot(v, axis, ang):  # Rodrigues: rotate v about the unit axis by ang (right-hand rule)
        return v * np.cos(ang) + np.cross(axis, v) * np.sin(ang) + axis * (axis @ v) * (1 - np.cos(ang))

    dihedral = np.arctan2(np.cross(nL, nR) @ t, nL @ nR)  # the angle taking n_L to n_R about t
    u_L = 0.6 * (V2[2] - V2[0]) / np.linalg.norm(V2[2] - V2[0]) + 0.2 * np.cross(nL, t)
    phi = 0.5
    # step 1: unfold R into the plane of L (rotate its free vertex about the edge by −dihedral)
    p3_flat = rot(V2[3] - V2[0], t, -dihedral) + V2[0]
    # step 2: translate u: in the flat picture it is the same 3-D arrow
    u_flat = u_L.copy()
    # step 3: rotate by φ inside the (now common) plane, about n_L
    u_rot = rot(u_flat, nL, phi)
    # step 4: fold back: rotate about the edge by +dihedral
    u_R = rot(u_rot, t, dihedral)
    fieldL = np.zeros((2, 3))
    fieldL[L] = u_L
    z_formula = face.transport(hinge, fieldL, adjustment=np.array([phi]))[0]
    fr = hinge.face_frames[R]
    z_steps = u_R @ fr[0] + 1j * (u_R @ fr[1])
    print(f"dihedral angle {np.degrees(dihedral):.2f} deg, rho = {face.levi_civita_connection(hinge)[0]:+.4f} rad")
    print("step 1  unfolded vertex lies in L's plane: n_L . (p3' - p0) =", f"{nL @ (p3_flat - V2[0]):.1e}")
    print("step 4  folded-back vector lies in R's plane: n_R . u_R =", f"{nR @ u_R:.1e}")
    print("four steps:", np.round(z_steps, 12), "  formula exp(i(rho+phi)) z_L:", np.round(z_formula, 12))
    assert abs(z_steps - z_formula) < 1e-12

# %% [markdown]
# The same four panels, drawn. Here a single vector is the point, so it is an
# arrow (`refimpl.plotting` sets up the off-screen renderer; the pictures go to
# the folder `REFIMPL_FIGURES`, default `./figures`).

# %%
if DEMO:
    from refimpl import plotting  # noqa: F401  (off-screen EGL rendering, before pyvista starts VTK)
    import pyvista as pv

    pv.OFF_SCREEN = True
    FIG = Path(os.environ.get("REFIMPL_FIGURES", "figures"))
    FIG.mkdir(parents=True, exist_ok=True)

    def tri(points):
        return pv.PolyData(np.asarray(points, float), np.array([3, 0, 1, 2]))

    def arrow(start, vec, color, p):
        p.add_mesh(pv.Arrow(start=start, direction=vec, scale=float(np.linalg.norm(vec)), tip_length=0.25,
                            shaft_radius=0.03, tip_radius=0.07), color=color)

    cL = V2[[0, 1, 2]].mean(0)
    cR = V2[[1, 0, 3]].mean(0)
    cRf = np.array([V2[1], V2[0], p3_flat]).mean(0)
    panels = [("folded pair, u in L", V2[3], [(cL, u_L, "royalblue")]),
              ("1-2: unfold, translate", p3_flat, [(cL, u_L, "lightsteelblue"), (cRf, u_flat, "royalblue")]),
              ("3: rotate by phi", p3_flat, [(cRf, u_flat, "lightsteelblue"), (cRf, u_rot, "crimson")]),
              ("4: fold back", V2[3], [(cR, u_R, "crimson")])]
    p = pv.Plotter(off_screen=True, shape=(1, 4), window_size=(1280, 340))
    for k, (title, p3, arrows) in enumerate(panels):
        p.subplot(0, k)
        p.add_mesh(tri(V2[[0, 1, 2]]), color="white", show_edges=True)
        p.add_mesh(tri([V2[1], V2[0], p3]), color="wheat", show_edges=True)
        for s, v, col in arrows:
            arrow(s, v, col, p)
        p.add_text(title, font_size=9)
        p.camera_position = [(0.5, -2.2, 1.8), (0.5, 0.1, 0.1), (0, 0, 1)]
    p.screenshot(str(FIG / "01b_fig4_transport.png"))
    p.close()

# %% [markdown]
# ## 2. Holonomy around a vertex is its angle defect
#
# Walk counter-clockwise (seen from outside) once around the faces of a vertex
# $v$. Each dual edge crossed contributes `±ρ_e`: the loop around $v$ crosses
# the dual edge of $e = (i, j)$ from $R$ to $L$ when $v = i$ and from $L$ to
# $R$ when $v = j$, so the total rotation is $(d0^\top  \rho )_v$ with the DEC incidence
# `d0` (`+1` at $j$, `−1` at $i$) restricted to interior edges
# (`face.vertex_incidence`). A vector keeps its angle to each edge it crosses;
# after the full turn the edge directions have swept `Σθ` instead of $2\pi$, so
# the vector comes back turned by the angle defect `κ_v = 2π − Σθ` (notes
# Part I §6, "Discrete holonomy"; Introduction §3.4 "Curvature of connection").
# The identity holds modulo 2π, to round-off:

# %%
if DEMO:
    closed = [("decimated-knight.off", 0), ("spot.obj", 0), ("kitten.obj", 1), ("eight.off", 2),
              ("3holes.off", 3), ("fertility.off", 4)]
    with_boundary = ["circle.obj", "annulus.obj", "camelhead.off"]
    meshes = {name: TriMesh.from_file(MESHES / name) for name, _ in closed
              if have(name, section=f"§2–9 rows for {name}")}
    meshes.update({name: TriMesh.from_file(MESHES / name) for name in with_boundary
                   if have(name, section=f"§2–3 rows for {name}")})
    print(f"{'mesh':22s} {'nF':>6s} {'chi':>4s} {'max|wrap(H-kappa)|':>20s} {'sum of lifts m_v':>17s}")
    for name, m in meshes.items():
        # solution of exercise E09: face_vertex_holonomy (removed in the student notebook)
        ### BEGIN SOLUTION
        H = face.vertex_holonomy(m)
        ### END SOLUTION
        inner = ~np.asarray(m.is_boundary_vertex)
        res = np.abs(face.holonomy_residual(m)[inner]).max()
        lift = np.rint((H[inner] - m.angle_defects[inner]) / (2 * np.pi)).astype(int).sum()
        print(f"{name:22s} {m.n_faces:6d} {m.euler_characteristic:4d} {res:20.2e} {lift:17d}")
        assert res < 1e-12                          # holonomy = angle defect mod 2π, to round-off
        if m.n_boundary_loops == 0:
            assert lift == -m.euler_characteristic  # Gauss–Bonnet read off the connection (below)

# %% [markdown]
# *Gauss–Bonnet from holonomy.* On a closed mesh every dual edge enters the
# loops of its two endpoints with opposite signs, so `Σ_v H_v = 0` exactly for
# the raw sums of wrapped angles. Writing $H_v = \kappa _v + 2\pi  m_v$ with integers
# `m_v` then gives `Σ κ_v = −2π Σ m_v`: the last column is $-\chi$ on every closed
# mesh above, which is the discrete Gauss–Bonnet theorem read off the
# connection. (With boundary the fans of boundary vertices are open; refimpl
# reports no holonomy there — `NaN` — and the column is meaningless.)
#
# *Where the curvature sits.* The face-based connection is flat inside every
# face and across every edge; all its curvature is concentrated at vertices.
# Here is one loop on spot drawn as the transported vector in each face of the
# fan (blue: start, red: after the full turn).

# %%
if DEMO and have('spot.obj', section='§2 the holonomy loop on spot'):
    spot = meshes["spot.obj"]
    v0 = int(np.argmax(np.abs(spot.angle_defects)))
    ring = np.asarray(spot.one_ring_faces)[spot.one_ring_offsets[v0]:spot.one_ring_offsets[v0 + 1]]
    loop = np.r_[ring, ring[0]]
    z = face.transport_path(spot, loop, 1.0 + 0j)
    print(f"vertex {v0}: valence {len(ring)}, angle defect {spot.angle_defects[v0]:+.4f} rad, "
          f"turn after the loop {np.angle(z[-1]):+.4f} rad")
    assert abs(np.angle(z[-1] * np.exp(-1j * spot.angle_defects[v0]))) < 1e-12
    vecs = np.zeros((spot.n_faces, 3))
    zz = np.zeros(spot.n_faces, complex)
    zz[ring] = z[:-1]
    vecs = face.from_complex(spot, zz)
    cen = spot.V[spot.F].mean(1)
    sc = 0.5 * spot.mean_edge_length
    p = pv.Plotter(off_screen=True, window_size=(520, 420))
    fan = np.hstack([np.full((len(ring), 1), 3), spot.F[ring]]).ravel()
    p.add_mesh(pv.PolyData(np.array(spot.V), fan), color="white", show_edges=True)
    for k, f in enumerate(ring):
        arrow(cen[f], sc * vecs[f], "royalblue" if k == 0 else "gray", p)
    last = face.from_complex(spot, np.where(np.arange(spot.n_faces) == ring[0], z[-1], 0))[ring[0]]
    arrow(cen[ring[0]], sc * last, "crimson", p)
    p.camera_position = [tuple(spot.V[v0] + 6 * sc * spot.vertex_normals[v0]), tuple(spot.V[v0]),
                         tuple(np.cross(spot.vertex_normals[v0], [1.0, 0, 0]))]
    p.screenshot(str(FIG / "01b_holonomy_spot.png"))
    p.close()

# %% [markdown]
# ## 3. Non-contractible loops: tree–cotree generators
#
# On a surface of genus $g$ the vertex loops do not span all dual cycles.
# `face.dual_generators` builds the missing ones by the tree–cotree
# construction: a spanning tree `T*` of the dual graph (breadth-first, scipy
# csgraph), then a spanning tree $T$ of the primal edges not crossed by `T*`
# (all boundary vertices merged into one node); each interior edge in neither
# tree closes one dual cycle, whose tree part is recovered by one sparse
# triangular solve with the tree incidence. Counts: `2g` on closed surfaces,
# `2g + b − 1` with $b$ boundary loops (the extra `b − 1` go around holes).
# The holonomy around a generator depends on the geometry, not only on the
# topology; it is what a global field has to respect.

# %%
if DEMO:
    print(f"{'mesh':22s} {'g':>2s} {'b':>2s} {'#gen':>5s}  holonomy around each generator (rad, wrapped)")
    for name, m in meshes.items():
        g = face.dual_generators(m)
        h = face.wrap_angle(face.cycle_holonomy(m, g))
        print(f"{name:22s} {m.genus:2d} {m.n_boundary_loops:2d} {g.cycles.shape[1]:5d}  {np.round(h, 3)}")
        assert g.cycles.shape[1] == 2 * m.genus + max(m.n_boundary_loops - 1, 0)

# %% [markdown]
# ## 4. n-direction fields and polyvectors
#
# An **n-RoSy** is a set of `n` vectors `z, z e^{2πi/n}, …` per face (notes
# Part I §5). refimpl stores a representative `z` (as a world vector) and
# computes with the **power representation** $w = z^n$, which is the same for
# all `n` representatives; transport multiplies `w` by `e^{inρ}`
# (`face.to_power`, `face.from_power`, `face.rosy_vectors`). An **n-polyvector**
# (Diamanti et al. 2014) is any `n` vectors per face, stored as the
# coefficients of the monic polynomial with those roots; an n-RoSy is the
# polyvector `x^n − w`. Transport multiplies the coefficient of `x^k` by
# `e^{i(n−k)ρ}` (every root turns by $\rho$). The **matching** across a dual edge
# says which vector of $L$ goes to which vector of $R$ after transport
# (`face.rosy_matching`: a shift by `−m`; `face.polyvector_matching`: the best
# permutation).

# %%
if DEMO:
    m = families.icosphere(2)
    u, _ = face.smoothest_field(m, 4)
    c = face.rosy_to_polyvector(m, u, 4)
    roots = face.polyvector_roots(c)
    z = face.to_complex(m, u)
    same_roots = np.allclose(np.sort_complex(np.round(roots[0], 10)),
                             np.sort_complex(np.round(z[0] * 1j ** np.arange(4), 10)))
    print("roots of x^4 − z^4 = the four cross vectors:", same_roots)
    assert same_roots
    match = face.rosy_matching(m, u, 4)
    perm = face.polyvector_matching(m, z[:, None] * 1j ** np.arange(4))
    print("matchings m in {0..3}:", np.bincount(match, minlength=4),
          " polyvector matching = shift by −m:", np.array_equal(perm, (np.arange(4) - match[:, None]) % 4))
    assert np.array_equal(perm, (np.arange(4) - match[:, None]) % 4)

# %% [markdown]
# ## 5. Singularity index and Poincaré–Hopf
#
# Compare the field with its own transport across each dual edge: the
# **deviation** `δ_e = wrap(arg w_R − arg w_L − nρ_e)` is `n` times the angle
# from the transported vector to the nearest representative in $R$. Around an
# interior vertex the deviations and the holonomy add up to a whole number of
# turns of `w`:
#
# $$ \operatorname{ind}_v = \frac{(d_0^T\delta)_v + n\,\kappa_v}{2\pi n} \in \tfrac1n\mathbb Z $$
#
# (`face.singularity_index`, returned as `fractions.Fraction`; positive means
# the field turns counter-clockwise as one walks counter-clockwise around $v$:
# a source or a vortex has index `+1`). Since `Σ_v (d0ᵀδ)_v = 0` and
# `Σ κ_v = 2πχ`, the indices of **any** non-vanishing field on a closed mesh
# add up to $\chi$ — the discrete Poincaré–Hopf theorem holds exactly, not
# approximately.
#
# *Boundary convention.* A boundary vertex has an open fan and no index
# (reported as `0`). With `κ_v = π − Σθ` on the boundary, the same bookkeeping
# gives `Σ_{interior} ind_v = χ − W`, where
# `W = Σ_{v ∈ ∂} ((d0ᵀδ)_v + nκ_v)/(2πn)` (`face.boundary_winding`) measures
# how the boundary turns relative to the field (a constant field on a disk:
# $W = 1$).

# %% [markdown]
# ## 6. The smoothest n-direction field
#
# Following Knöppel et al. 2013 (face version), the smoothest field minimizes
# `Σ_e w_e |w_R − e^{inρ_e} w_L|²` over power fields of unit $L^2$ norm
# (`Σ_t |t| |w_t|² = 1`, the mass of Eq. 7): the eigenvector of the smallest
# eigenvalue of $A w = \lambda  M w$ (`face.nfield_energy`, `face.smoothest_field`).
# The weights decide what continuous energy this approximates. With values
# sampled at circumcentres, a difference across a dual edge of length `|e*|`
# is a derivative times `|e*|`, and the diamond of `e` and `e*` has area
# `|e||e*|/2`; summing `(|Δw|/|e*|)² |e||e*|` over edges approximates
# `∫|∇w|²`. So `w_e = |e|/|e*| = 2/(cot α + cot β)`, the inverse of the
# circumcentric `⋆1` (`face.dual_edge_weights`; undefined on non-Delaunay
# edges, where refimpl raises and the caller may fall back to `weights="uniform"`).
#
# On the unit sphere the continuous problem is the Bochner Laplacian of the
# n-th power bundle, $\lambda  = l(l+1) - n^2$ for $l \geq  n$ with multiplicity `2l+1`:
# the first cluster is `n` (2n+1 values), the next `3n + 2` (2n+3 values).
# Measured on icospheres (the eigen-solver is guarded by a Sylvester inertia
# count, `face.nfield_spectrum`):

# %%
if DEMO:
    levels = (2, 3, 4, 5)
    print(f"{'n':>2s} {'level':>5s} {'nF':>6s} {'lambda_min':>11s} {'err(n)':>9s} {'err(3n+2)':>10s}")
    rates, series = {}, {}
    for n in (1, 2, 4):
        hs, e1, e2 = [], [], []
        for L in levels:
            m = families.icosphere(L)
            lam = face.nfield_spectrum(m, n, 4 * n + 4)
            hs.append(m.mean_edge_length)
            e1.append(abs(lam[:2 * n + 1].mean() - n) / n)
            e2.append(abs(lam[2 * n + 1:].mean() - (3 * n + 2)) / (3 * n + 2))
            print(f"{n:2d} {L:5d} {m.n_faces:6d} {lam[0]:11.6f} {e1[-1]:9.2e} {e2[-1]:10.2e}")
        fit = lambda e: np.polyfit(np.log(hs), np.log(e), 1)[0]  # noqa: E731
        rates[n] = (fit(e1), fit(e2))
        series[f"n = {n}: λ → {n}"] = (e1, 2)
        series[f"n = {n}: λ → {3 * n + 2}"] = (e2, 2)
    for n, (r1, r2) in rates.items():
        print(f"n = {n}: fitted rate of the cluster means: {r1:.2f} (-> n), {r2:.2f} (-> 3n+2)")
        assert abs(r1 - 2) < 0.15 and abs(r2 - 2) < 0.15, (n, r1, r2)
    plotting.convergence_plot(hs, series, "01b_nfield_spectrum.png", ylabel="relative error of the cluster mean",
                              title="Smoothest n-direction fields: face-based spectrum on icospheres")

# %% [markdown]
# Second order in `h` for both clusters (levels 2–5, as the verification study
# `face.nfield_sphere_spectrum`; on icosphere(1) the `3n+2` cluster of $n = 4$
# is still pre-asymptotic).
#
# Here is the smoothest cross field (n = 4) on `eight.off` (genus 2), drawn by
# line integral convolution of its four directions, with its singular
# vertices coloured by index (the palette of every figure of the book).

# %%
if DEMO:
    def draw_rosy(m, u, n, idx, name, title=""):
        marks = plotting.singularities_at(m, {v: x for v, x in enumerate(idx) if x != 0}, on="vertex")
        return plotting.draw_fields(m, [face.rosy_vectors(m, u, n)[:, 0]], [title], name, n=n,
                                    singularities=marks, panel_px=(560, 480))

if DEMO and have('eight.off', section='§6 smoothest cross field on eight.off'):
    eight = meshes["eight.off"]
    u8, lam8 = face.smoothest_field(eight, 4)
    idx8 = face.singularity_index(eight, u8, 4)
    vals, counts = np.unique(np.array([str(x) for x in idx8 if x != 0]), return_counts=True)
    print(f"eight.off: lambda = {lam8:.5f}; singular vertices: {dict(zip(vals, counts.tolist()))}; "
          f"sum = {sum(idx8, Fraction(0))} = chi = {eight.euler_characteristic}")
    assert sum(idx8, Fraction(0)) == eight.euler_characteristic and lam8 > 0
    draw_rosy(eight, u8, 4, idx8, "01b_smoothest_cross_eight.png", title="smoothest 4-RoSy")

# %% [markdown]
# ## 7. Prescribed singularities: trivial connections
#
# Crane et al. 2010 turn the question around: choose the singularities, then
# find the connection in which the wanted field is parallel. Adjust the
# Levi-Civita connection by one angle $\varphi _e$ per dual edge so that
#
# * around every interior vertex the adjusted holonomy is $2\pi  k_v$
#   ($(d0^\top \varphi )_v = 2\pi k_v - \kappa _v$, with the prescribed index `k_v`, 0 elsewhere),
# * around every generator the holonomy is a prescribed value (default 0)
#   modulo $2\pi /n$,
#
# and take the smallest such $\varphi$. refimpl minimizes the plain ℓ2 norm `Σ φ_e²`
# of Crane et al. 2010 (optionally `Σ φ_e²/w_e`, `norm="circumcentric"`), which is one
# sparse solve with `A Aᵀ` for the stacked constraints $A$. The constraint
# kernel consists exactly of the exact dual 1-forms, so the minimizer is
# co-closed ($D^\top \varphi  = 0$, a test checks it). On a closed mesh the vertex rows
# add up to `Σ_v (2πk_v − κ_v) = 2π(Σk_v − χ)`: solvable only if the indices
# sum to $\chi$, and `face.trivial_connection` raises `IndexSumError` otherwise.
# Transporting one vector along a dual spanning tree with $\rho  + \varphi$ gives the
# field; its measured indices equal the prescribed ones whenever
# $|n\varphi _e| < \pi$ everywhere (otherwise refimpl raises
# `UnrepresentableSingularityError`: a face field cannot turn by more than π
# per dual edge, e.g. index 3/4 of a cross field at a valence-5 vertex).

# %%
if DEMO and have('eight.off', section='§7 trivial connection on eight.off'):
    try:
        face.trivial_connection(eight, {0: Fraction(1, 4)}, n=4)
    except face.IndexSumError as exc:
        print("IndexSumError:", exc)
    rng = np.random.default_rng(5)
    pick = rng.choice(np.arange(eight.n_vertices), 10, replace=False)
    sing = {int(v): Fraction(-1, 4) for v in pick[:9]}
    sing[int(pick[9])] = Fraction(1, 4)  # 9 × (−1/4) + 1/4 = −2 = χ
    field, adj = face.trivial_connection(eight, sing, n=4)
    got = face.singularity_index(eight, field, 4)
    print("prescribed == measured:", {v: got[v] for v in sing} == sing,
          "| other singular vertices:", int(sum(1 for v, x in enumerate(got) if x != 0 and v not in sing)),
          f"| ||phi||_2 = {np.linalg.norm(adj):.4f}, max|4 phi| = {np.abs(4 * adj).max():.3f} rad")
    assert {v: got[v] for v in sing} == sing and sum(1 for v, x in enumerate(got) if x != 0 and v not in sing) == 0
    assert np.abs(4 * adj).max() < np.pi        # representable: the field turns by < π per dual edge
    draw_rosy(eight, field, 4, got, "01b_trivial_cross_eight.png", title="trivial connection, 10 chosen singularities")

# %% [markdown]
# ## 8. The Poincaré–Hopf table, live
#
# Σ index of the smoothest n-field for n = 1, 2, 4, 6 and of a trivial-connection
# cross field, on the closed shared meshes (genus 0–4). The trivial connection
# is asked for the singularities the smoothest cross field chose and reproduces
# them exactly (random valid sets are in the tests). The DEC weights need locally Delaunay edges; on the meshes where
# some edge is not, the table uses uniform weights (the index sum does not
# depend on the energy).

# %%
if DEMO:
    def weights_for(m):
        try:
            face.dual_edge_weights(m)
            return "circumcentric"
        except face.FaceConnectionError:
            return "uniform"

    print(f"{'mesh':22s} {'g':>2s} {'chi':>4s} {'weights':>13s} " + " ".join(f"{'n=' + str(n):>8s}" for n in (1, 2, 4, 6))
          + f" {'trivial':>8s}")
    PH = {}
    for name, g in closed:
        if name not in meshes:  # not in the corpus here (reported above)
            continue
        m = meshes[name]
        w = weights_for(m)
        sums = []
        for n in (1, 2, 4, 6):
            u, _ = face.smoothest_field(m, n, weights=w)
            sums.append(sum(face.singularity_index(m, u, n), Fraction(0)))
            if n == 4:
                u4 = u
        chi = m.euler_characteristic
        # prescribe the singularities the smoothest cross field chose (a valid set, Σ = χ)
        s = {int(v): x for v, x in enumerate(face.singularity_index(m, u4, 4)) if x != 0}
        ft, _ = face.trivial_connection(m, s, 4)
        assert {int(v): x for v, x in enumerate(face.singularity_index(m, ft, 4)) if x != 0} == s
        sums.append(sum(face.singularity_index(m, ft, 4), Fraction(0)))
        PH[name] = sums
        print(f"{name:22s} {g:2d} {chi:4d} {w:>13s} " + " ".join(f"{str(x):>8s}" for x in sums))
        assert all(x == chi for x in sums)

# %% [markdown]
# ## 9. libigl as a subject: its cross-field indices
#
# libigl computes cross-field singularities in three steps:
# `igl.comb_cross_field` (propagate a consistent labelling of the four
# vectors), `igl.cross_field_mismatch` (integer mismatch per face edge) and
# `igl.find_cross_field_singularities`. We hand it refimpl's smoothest cross
# field (as PD1 and PD2 = n × PD1) and compare its `singularityIndex` with
# ours, vertex by vertex.

# %%
if DEMO:
    import igl

    print(f"{'mesh':22s} {'chi':>4s} {'#sing':>6s} {'same set':>9s} {'equal mod 1':>12s} "
          f"{'igl values':>12s} {'igl sum/4':>10s} {'ours sum/4':>11s}")
    for name, _ in closed:
        if name not in meshes:  # not in the corpus here (reported above)
            continue
        m = meshes[name]
        u, _ = face.smoothest_field(m, 4, weights=weights_for(m))
        ours = face.index_numerators(m, u, 4)
        Vc, Fc = np.ascontiguousarray(m.V), np.ascontiguousarray(m.F)
        pd1 = np.ascontiguousarray(u)
        pd2 = np.ascontiguousarray(np.cross(m.face_normals, u))
        c1, c2 = igl.comb_cross_field(Vc, Fc, pd1, pd2)
        mm = igl.cross_field_mismatch(Vc, Fc, c1, c2, True)
        is_sing, lib = igl.find_cross_field_singularities(Vc, Fc, mm)
        print(f"{name:22s} {m.euler_characteristic:4d} {int(np.count_nonzero(ours)):6d} "
              f"{str(np.array_equal(ours != 0, lib != 0)):>9s} {str(bool(np.all((ours - lib) % 4 == 0))):>12s} "
              f"{str(sorted(set(lib.tolist()))):>12s} {lib.sum() / 4:10.2f} {ours.sum() / 4:11.2f}")
        # the finding below: same singular set and index mod 1, but libigl's values are mod 4
        assert np.array_equal(ours != 0, lib != 0) and np.all((ours - lib) % 4 == 0)
        assert ours.sum() / 4 == m.euler_characteristic and lib.min() >= 0 and lib.sum() / 4 != m.euler_characteristic

# %% [markdown]
# **Finding.** On these smooth cross fields libigl finds exactly our singular
# vertices and the same index modulo 1, but reports it modulo 4: its
# `singularityIndex` takes values in {0, 1, 2, 3} (quarter turns), so a
# `−1/4` singularity reads `3` (= +3/4) and a `−1/2` reads `2`. The sign and
# the integer part are lost, and the sum over the mesh is not $\chi$ (last two
# columns). No convention mapping can repair this in an adapter (index `+3/4`
# and `−1/4` give the same output), so the suite's libigl adapter exposes the
# operator only as the subject `verification.adapters.libigl_adapter:cross_field_subject`;
# the check `face.poincare_hopf_cross_field` then fails for libigl on every
# closed mesh and passes for refimpl. On the suite's rougher test field
# (a projected constant field, turned smoothly), even the singular sets differ
# on some vertices, where face-to-face jumps approach π/4 and libigl's
# combing rounds differently.

# %% [markdown]
# ## 10. Pros and cons, measured
#
# The notes close Part I with a list (§7). Each item, with what this chapter
# and the suite measured:
#
# * *Trivial evaluation in triangles* — one vector per face, no interpolation;
#   transport across an edge is one complex multiplication (§1).
# * *Simple differential operators* — see the first half of the chapter.
# * *Generalization to n-vector fields is trivial* — the power representation
#   needs only `e^{inρ}`; the same code gives `λ → n` at rate ≈ 2 for n = 1, 2, 4
#   (table in §6) and exact Poincaré–Hopf for n = 1, 2, 4, 6 (§8).
# * *The connection is elegant* — holonomy equals the angle defect to
#   ~4e-15 rad on every shared mesh (§2); prescribed singularities are met
#   exactly by one sparse solve (§7).
# * *Requires a choice of frame per triangle* — the connection angles depend
#   on it (a test relabels the corners of every face and sees $\rho$ change),
#   holonomies and indices do not.
# * *No vector at vertices and edges* — all curvature sits at the vertices, so
#   singularities can only be located at vertices, and an index needs the
#   field to turn by less than π per dual edge: a cross field cannot show index
#   `3/4` at a valence-5 vertex at all (`UnrepresentableSingularityError`).
# * *Non-convex smoothness for RoSy fields* — the deviation angles are only
#   known modulo 2π/n; libigl's indices (§9) show how easily the integer part
#   is lost.
# * *Limited covariant derivative / low order* — the DEC weights need locally
#   Delaunay edges (knight, spot, 3holes and fertility fall back to uniform weights), and
#   the energy converges at second order only in the eigenvalues; the fields
#   themselves are piecewise constant.
