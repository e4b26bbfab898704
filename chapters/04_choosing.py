# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # 04 · Choosing a representation, measured
#
# Each part of the notes closes with a list of pros and cons (face-based:
# Part I §7; edge-based: Part II §6; vertex-based: Part III §5), and the
# Conclusion weighs them against each other: the face- and edge-based fields
# are simple to store and differentiate but not continuous (the edge-based one
# only in its normal component), the vertex-based field is continuous and has
# a full covariant derivative but needs extra structures, and none of the three
# has Hodge potentials with matching numbers of degrees of freedom together
# with an orthogonal split.
#
# This chapter turns those sentences into numbers. The three representations
# of `refimpl` (`refimpl.face`, `refimpl.edge`, `refimpl.vertex`, built in
# chapters 01–03) are run on **the same meshes and the same tasks**:
#
# 1. degrees of freedom and storage;
# 2. continuity across edges of one smooth field sampled into each;
# 3. the Hodge decomposition (face: mixed elements, Eq. 13–14; edge: DEC,
#    Eq. 19; vertex: what a collocated split gives), harmonic dimensions;
# 4. the vector Laplacian spectra on the unit sphere (Eq. 15, Eq. 17, Eq. 26);
# 5. the smoothest 4-direction field (face n-RoSy vs vertex eigenproblem);
# 6. wall time of building the operators and one solve;
# 7. the pros/cons table, generated from the numbers of sections 1–6.
#
# Every claim the text makes is asserted in the cell that measures it, against
# theory (Euler's formula, a known spectrum, a convergence order), so a
# regression breaks the book. Two corpus meshes appear: `eight.off` (genus 2)
# and `spot.obj` (not Delaunay). Without the corpus (`python -m refimpl.corpus
# fetch` gets it) the sections using them run on the generated genus-2 surface
# `families.genus2(0.07)` instead and the first cell says so; that surface is
# not Delaunay, so there the face n-field is computed on its intrinsic Delaunay
# triangulation (chapter 02 §10) and the DEC star is the barycentric one. The
# printed numbers then differ from the ones discussed below, which are those
# of the corpus meshes. The chapter emits no kernel: under
# `REFIMPL_CODEGEN_ONLY=1` (what `tools/regen.py` sets) it stops after the
# first cell.

# %% [markdown]
# **Learning goals.** The three representations measured side by side: degrees of freedom,
# continuity, Hodge decompositions, spectra, smoothest 4-direction fields and cost.
#
# **Prerequisites.** Chapters 01–03.
#
# **Time.** Reading about 46 minutes (3046 words of prose at 120 words a minute and 624 lines
# of code at 30 a minute); running it takes about 50 s without the mesh corpus and 75 s with
# it, as a script or as a notebook (measured on a shared 2-core machine at load average 4–8).
#
# **Exercises.** none graded in this chapter (see `docs/exercises.md`).

# %%
from refimpl.codegen import emit

CHAPTER = "chapters/04_choosing.py"
DEMO = not emit.codegen_only()
if DEMO:
    from refimpl.corpus import have

    # Two corpus meshes are measured: eight.off (genus 2, Delaunay) in sections 1, 3 and 5 and
    # spot.obj (not Delaunay) in section 5. Without them those sections run on the generated
    # genus-2 surface families.genus2(0.07), which is not Delaunay either: its face n-field is
    # computed on its intrinsic Delaunay triangulation (chapter 02 §10) and its DEC star is the
    # barycentric one, and it also shows the refusal of the DEC weights.
    HAVE_EIGHT = have("eight.off", section="04 §1, §3, §5 on eight.off (run on the generated "
                      "genus-2 surface families.genus2(0.07) instead)")
    HAVE_SPOT = have("spot.obj", section="04 §5 on spot.obj (the non-Delaunay case is run on "
                     "families.genus2(0.07) instead)")

if DEMO:
    import os
    import time
    from collections import Counter
    from fractions import Fraction
    from pathlib import Path

    import numpy as np
    import scipy.sparse as sps
    import scipy.sparse.linalg as ssla

    from refimpl import TriMesh, families, intrinsic, linalg, plotting
    from refimpl import edge as E
    from refimpl import face, vertex
    from refimpl._generated import p1 as _p1
    from refimpl.edge.derham import TRIANGLE_RULES
    from refimpl.plotting import fitted_rate
    from refimpl.vertex import basis

    np.set_printoptions(precision=4, suppress=True)
    from refimpl.corpus import folder

# %% [markdown]
# The meshes shared by several sections: icospheres at the four levels of every fitted rate,
# and one genus-2 surface; whether it is Delaunay decides which diagonal Hodge star
# (Part II §3.1) it gets.

# %%
if DEMO:
    MESHES = folder()  # the mesh corpus, wherever refimpl.corpus finds each file
    FIG = Path(os.environ.get("REFIMPL_FIGURES", "figures"))
    T_START = time.perf_counter()
    LEVELS = (1, 2, 3, 4)  # icosphere levels for every rate in this chapter
    SPHERES = {L: families.icosphere(L) for L in LEVELS}
    if HAVE_EIGHT:  # the shared genus-2 mesh (circumcentric ⋆1 > 0)
        G2_NAME, EIGHT = "eight.off", TriMesh.from_file(MESHES / "eight.off")
    else:
        G2_NAME, EIGHT = "genus2(0.07)", families.genus2(0.07)
    G2_DELAUNAY = bool(intrinsic.is_delaunay(EIGHT).all())
    G2_STAR = "circumcentric" if G2_DELAUNAY else "barycentric"  # a ⋆1 that is positive on it
    print(f"genus-2 mesh of sections 1, 3, 5: {G2_NAME} {EIGHT}, Delaunay: {G2_DELAUNAY}")

# %% [markdown]
# Bookkeeping, not mathematics: each measuring cell records the claim of the notes it tests for
# the table of section 7, which is shown as Markdown in the book; timings are best of a few runs.

# %%
if DEMO:
    CLAIMS = []  # (representation, pro/con, the notes' claim in our words, where, measured, holds)

    def claim(rep, kind, text, where, measured, holds):
        CLAIMS.append((rep, kind, text, where, measured, bool(holds)))

    def show_markdown(md):
        """Rendered as a table in the book (text/markdown output), printed in a terminal."""
        try:
            from IPython import get_ipython
            if get_ipython() is not None:
                from IPython.display import Markdown, display
                display(Markdown(md))
                return
        except ImportError:  # pragma: no cover
            pass
        print(md)

    def best_of(fn, repeat=3):
        """(shortest wall time of `repeat` calls of fn, the last result)."""
        times, out = [], None
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        return min(times), out

# %% [markdown]
# ## 1. Degrees of freedom and storage
#
# One tangent field costs $2|F|$ reals in the face representation (a 2-vector
# per face in its frame), $|E|$ reals in the edge representation (one line
# integral per edge) and $|V|$ complex numbers, i.e. $2|V|$ reals, in the
# vertex representation. On a closed mesh Euler's formula $|V| - |E| + |F| = \chi$
# with $3|F| = 2|E|$ gives $|E| = 3|V| - 3\chi$ and $|F| = 2|V| - 2\chi$, so the three
# costs approach the ratio **4 : 3 : 2**.
#
# The Hodge potentials (Conclusion, last remark) are a different matter:
#
# * face-based (Part I §4, Eq. 13–14): $f$ conforming P1 on vertices ($|V|$),
#   $g$ Crouzeix–Raviart on edge midpoints ($|E|$);
# * edge-based (Part II §3, Eq. 19): $\alpha$ a 0-form ($|V|$), $\beta$ a 2-form ($|F|$);
# * vertex-based: both potentials would naturally be P1 functions on the
#   same vertices ($|V|$ and $|V|$), the collocated choice.
#
# Counting gives an exact budget for the harmonic part. Each potential loses
# one constant per component; what is left of the field space must be the
# harmonic space, of dimension $2g = 2 - \chi$ on a closed surface:
#
# * face: $2|F| - (|V| - 1) - (|E| - 1) = 2|E| - |F| - |V| - |E| + 2 = 2 - \chi$ ✓;
# * edge: $|E| - (|V| - 1) - (|F| - 1) = 2 - \chi$ ✓;
# * collocated vertex: $2|V| - 2(|V| - 1) = 2$, whatever the genus.
#
# So mismatched potential sizes are not an accident of the face and edge
# discretizations: on a sphere or a genus-2 surface they are *forced* if the
# split is to be direct with the right harmonic dimension. Collocated
# potentials on a field space of $2|V|$ reals leave 2 dimensions over, which
# is right only on the torus. Section 3 measures what the vertex side actually
# does.

# %%
if DEMO:
    dof_rows = []
    for name, m in [*((f"icosphere({L})", SPHERES[L]) for L in LEVELS), ("icosphere(5)", families.icosphere(5)),
                    (G2_NAME, EIGHT)]:
        nV, nE, nF, chi = m.n_vertices, m.n_edges, m.n_faces, m.euler_characteristic
        assert nE == 3 * nV - 3 * chi and nF == 2 * nV - 2 * chi  # Euler + closed triangle mesh
        fields = (2 * nF, nE, 2 * nV)
        harm = (2 * nF - (nV - 1) - (nE - 1), nE - (nV - 1) - (nF - 1), 2 * nV - 2 * (nV - 1))
        assert harm[0] == harm[1] == 2 * m.genus and harm[2] == 2
        dof_rows.append((name, nV, nE, nF, *fields, harm))
    print(f"{'mesh':14s} {'|V|':>6s} {'|E|':>7s} {'|F|':>7s} | reals per field: {'face':>7s} {'edge':>7s}"
          f" {'vertex':>7s} | face:edge:vertex | harmonic budget f/e/v")
    for name, nV, nE, nF, a, b, c, hb in dof_rows:
        print(f"{name:14s} {nV:6d} {nE:7d} {nF:7d} | {'':17s}{a:7d} {b:7d} {c:7d} | "
              f"{a / c:.3f}:{b / c:.3f}:1     | {hb}")

# %% [markdown]
# The budget above is an identity of counting. That the operators of refimpl
# have exactly those ranks is checked on a small genus-2 surface
# (`families.genus2(0.2)`) with dense ranks: the face gradient $G$ (P1) and
# rotated CR gradient `J G_cr`, the DEC `d0` and `⋆1⁻¹ d1ᵀ`.
#
# Storage beyond the field itself: what each representation reads, besides
# positions and connectivity, to evaluate a field or build its operators, as
# `refimpl` stores it (counted from the arrays, float64 entries):
#
# * face: a frame per face (`mesh.face_frames`, 6 per face) and, for
#   transport and n-direction fields, the Levi-Civita angle per dual edge;
# * edge: nothing (the signs of $d$ follow from the vertex order; the stars
#   are ratios of lengths and areas);
# * vertex: a frame per vertex, the rescaling `r_v` of Eq. 21, two angles per
#   corner, the transport angle per edge, the curvature per face, the three
#   transitions per face into a face frame, and the face frames for world
#   values (Part III §2.2–2.3).
#
# The nonzeros of each vector Laplacian (face Eq. 15, edge Eq. 17, vertex
# Eq. 26) complete the picture of "simplicity of storage".

# %%
if DEMO:
    g2 = families.genus2(0.2)
    Gd = face.gradient_operator(g2).toarray()
    Rd = (face.rotation_operator(g2) @ face.cr_gradient_operator(g2)).toarray()
    Bf = face.frame_basis(g2).toarray()
    rk = lambda A: int(np.linalg.matrix_rank(A))  # noqa: E731
    face_ranks = (rk(Gd), rk(Rd), rk(Bf.T @ np.hstack([Gd, Rd])))
    D0d = E.d0(g2).toarray()
    D2d = (sps.diags(1.0 / E.star1(g2, "barycentric").diagonal()) @ E.d1(g2).T).toarray()
    edge_ranks = (rk(D0d), rk(D2d), rk(np.hstack([D0d, D2d])))
    print(g2, " genus", g2.genus)
    print(f"face: rank ∇P1 = {face_ranks[0]} (|V|−1 = {g2.n_vertices - 1}), rank J∇CR = {face_ranks[1]} "
          f"(|E|−1 = {g2.n_edges - 1}), together {face_ranks[2]} of 2|F| = {2 * g2.n_faces}")
    print(f"edge: rank d0 = {edge_ranks[0]}, rank ⋆1⁻¹d1ᵀ = {edge_ranks[1]} (|F|−1 = {g2.n_faces - 1}), "
          f"together {edge_ranks[2]} of |E| = {g2.n_edges}")
    assert face_ranks == (g2.n_vertices - 1, g2.n_edges - 1, 2 * g2.n_faces - 2 * g2.genus)
    assert edge_ranks == (g2.n_vertices - 1, g2.n_faces - 1, g2.n_edges - 2 * g2.genus)

    m = SPHERES[4]
    stored = {
        "face": {"face frames": np.asarray(m.face_frames).size,
                 "dual-edge connection": face.levi_civita_connection(m).size},
        "edge": {},
        "vertex": {"vertex frames": np.asarray(m.vertex_frames).size,
                   "rescaling r_v": vertex.rescale_factors(m).size,
                   "corner angles": sum(a.size for a in vertex.corner_edge_angles(m)),
                   "edge transport": vertex.edge_transport(m).size,
                   "face curvature": vertex.face_curvature(m).size,
                   "face transitions": basis.face_transitions(m, 1).size,
                   "face frames": np.asarray(m.face_frames).size},
    }
    lap = {"face": face.de_rham_laplacian(m), "edge": E.hodge_laplacian_1(m),
           "vertex": vertex.connection_laplacian(m, 1)}
    print(f"\nicosphere(4): |V| = {m.n_vertices}, |E| = {m.n_edges}, |F| = {m.n_faces}")
    STORAGE = {}
    for rep in ("face", "edge", "vertex"):
        extra = sum(stored[rep].values())
        L_ = lap[rep]
        bytes_ = L_.data.nbytes + L_.indices.nbytes + L_.indptr.nbytes
        STORAGE[rep] = (extra, L_.nnz / L_.shape[0], bytes_)
        print(f"{rep:6s}: extra stored entries {extra:7d} = {extra / m.n_vertices:5.1f} per vertex "
              f"{dict(stored[rep]) if stored[rep] else '(none)'}")
        print(f"        Laplacian {L_.shape[0]}×{L_.shape[1]} {L_.dtype}, {L_.nnz / L_.shape[0]:.2f} nonzeros per row,"
              f" {bytes_ / 1e6:.2f} MB")
    assert STORAGE["edge"][0] == 0 < STORAGE["face"][0] < STORAGE["vertex"][0]
    claim("edge", "pro", "one scalar per edge, no frame", "II §6",
          f"|E| reals per field; 0 extra stored entries (face {STORAGE['face'][0] / m.n_vertices:.0f}, "
          f"vertex {STORAGE['vertex'][0] / m.n_vertices:.0f} per vertex)", True)
    claim("face", "con", "needs a frame per triangle", "I §7",
          f"{stored['face']['face frames'] // m.n_faces} floats per face of frame, +1 angle per dual edge "
          "for transport", True)
    claim("vertex", "con", "needs frames per simplex and a simplicial connection, stored and preprocessed",
          "III §5, Conclusion",
          f"{STORAGE['vertex'][0] / m.n_vertices:.0f} extra floats per vertex (7 arrays), vs "
          f"{STORAGE['face'][0] / m.n_vertices:.0f} (face) and 0 (edge)", True)
    claim("all", "con", "potentials do not have matching DoFs (face, edge); collocated ones (vertex) "
          "do not split orthogonally", "Conclusion",
          "face |V|/|E|, edge |V|/|F|: forced by the count 2g; collocated |V|/|V| leaves 2 whatever g", True)

# %% [markdown]
# ## 2. Continuity, measured
#
# The Conclusion says the face representation is discontinuous, the edge
# representation only in its normal component, and the vertex representation
# continuous. We sample one smooth tangent field on the unit sphere,
# $u = \nabla (xy + z^2) + J\nabla (xz)$ (surface gradients), into each representation the
# way its chapter does it:
#
# * face: the field at each centroid, projected to the face plane;
# * edge: the de Rham map (two-point Gauss rule per edge), reconstructed by
#   Whitney interpolation (Eq. 16);
# * vertex: the field at each vertex in the vertex frame, interpolated with
#   the basis `Ψ_i` of Part III §2.3.
#
# Then at three Gauss points of every interior edge we evaluate the
# reconstruction from both faces, rotate one face onto the other about the
# edge (the hinge map, Part I §6, Fig. 4) and split the difference into its
# component **along** the edge (tangential) and **across** it, in the face
# plane (normal). The size reported is the root of
# `Σ_e a_e · mean_e(jump²)` with `a_e` a third of the two face areas, so that
# an O(1) jump on every edge would give an O(1) number.
#
# Theory: a piecewise-constant sample differs between neighbours by
# `∇u · (c_t − c_t')`, O(h), in both components. Whitney fields have a
# continuous tangential component by construction (the edge's line integral is
# shared) and an O(h) normal jump. $\Psi$ is continuous in the *simplicial*
# connection of Part III §2.2 (chapter 03, errata E20), which differs from the
# hinge map by the face curvature $K_t = O(h^2)$: seen with the hinge, the
# vertex field's jump should be O(h²).

# %%
if DEMO:
    def _tangent(X, U):
        nrm = X / np.linalg.norm(X, axis=1, keepdims=True)
        return U - np.einsum("ij,ij->i", U, nrm)[:, None] * nrm

    def grad_f(X):  # surface gradient of f = xy + z² on the unit sphere
        return _tangent(X, np.stack([X[:, 1], X[:, 0], 2 * X[:, 2]], 1))

    def rot_grad_g(X):  # J ∇g = n × ∇g for g = xz
        nrm = X / np.linalg.norm(X, axis=1, keepdims=True)
        return np.cross(nrm, _tangent(X, np.stack([X[:, 2], 0 * X[:, 0], X[:, 0]], 1)))

    def smooth_field(X):
        return grad_f(X) + rot_grad_g(X)

    def face_sample(m):
        """The face representation of smooth_field: its value at each centroid, projected to the
        face plane, (|F|, 3)."""
        N = np.asarray(m.face_normals)
        uf = smooth_field(np.asarray(m.V)[np.asarray(m.F)].mean(axis=1))
        uf -= np.einsum("ij,ij->i", uf, N)[:, None] * N
        return uf

# %% [markdown]
# The hinge comparison of Part I §6 (Fig. 4) needs two pieces: Gauss points on every interior
# edge, located from each of its two faces, and the area-weighted sizes of the two jump components.

# %%
if DEMO:
    GL_X, GL_W = np.polynomial.legendre.leggauss(3)
    GL_X, GL_W = (GL_X + 1) / 2, GL_W / 2

    def edge_samples(m):
        """Three Gauss points on every interior edge, as (face, barycentric) from both sides."""
        ef = np.asarray(m.edge_faces)
        inner = np.flatnonzero((ef >= 0).all(axis=1))
        ij = np.asarray(m.edges)[inner]
        F = np.asarray(m.F)
        q = len(GL_X)
        lam = np.tile(GL_X, len(inner))
        sides = []
        for side in (0, 1):
            f = np.repeat(ef[inner, side], q)
            b = np.zeros((len(f), 3))
            r = np.arange(len(f))
            b[r, np.argmax(F[f] == np.repeat(ij[:, 0], q)[:, None], axis=1)] = 1 - lam
            b[r, np.argmax(F[f] == np.repeat(ij[:, 1], q)[:, None], axis=1)] = lam
            sides.append((f, b))
        return sides, np.repeat(inner, q), np.tile(GL_W, len(inner))

    def jump_sizes(m, W0, W1, f0, f1, e, w):
        """(tangential, normal) jump sizes of world vectors W0 (face f0) and W1 (face f1)."""
        t = np.asarray(m.edge_vectors)[e] / np.asarray(m.edge_lengths)[e, None]
        N = np.asarray(m.face_normals)
        tj = np.einsum("ij,ij->i", W0 - W1, t)
        nj = (np.einsum("ij,ij->i", W0, np.cross(N[f0], t))
              - np.einsum("ij,ij->i", W1, np.cross(N[f1], t)))  # in-plane normals match under the hinge
        a_e = np.asarray(m.face_areas)[np.asarray(m.edge_faces)[e]].sum(axis=1) / 3
        return np.sqrt(np.sum(a_e * w * tj**2)), np.sqrt(np.sum(a_e * w * nj**2))

# %% [markdown]
# The measurement: the field sampled into the three representations on icospheres 1–4, each
# reconstruction compared across every interior edge, with rates fitted against h.

# %%
if DEMO:
    cont = []
    for L in LEVELS:
        m = SPHERES[L]
        ((f0, b0), (f1, b1)), e, w = edge_samples(m)
        uf = face_sample(m)
        jf = jump_sizes(m, uf[f0], uf[f1], f0, f1, e, w)
        c = E.de_rham(m, smooth_field, points=2)
        je = jump_sizes(m, E.whitney(m, c, f0, b0), E.whitney(m, c, f1, b1), f0, f1, e, w)
        uv = vertex.world_to_vertex(m, smooth_field(np.asarray(m.V)))
        w0 = basis.face_to_world(m, f0, basis.evaluate(m, uv, 1, f0, b0))
        w1 = basis.face_to_world(m, f1, basis.evaluate(m, uv, 1, f1, b1))
        jv = jump_sizes(m, w0, w1, f0, f1, e, w)
        jconn = basis.edge_jump(m, uv, 1)["connection"]  # relative to max |u_i|, simplicial connection
        cont.append((m.mean_edge_length, *jf, *je, *jv, jconn))
    cont = np.array(cont)
    # ‖u‖_L2 on the unit sphere by a fine quadrature of the analytic field (for relative sizes)
    fq, bq, wq = basis.quadrature_points(SPHERES[4], 3)
    Xq = np.einsum("mk,mkc->mc", bq, np.asarray(SPHERES[4].V)[np.asarray(SPHERES[4].F)[fq]])
    Xq /= np.linalg.norm(Xq, axis=1, keepdims=True)
    u_norm = float(np.sqrt(np.sum(wq * np.einsum("ij,ij->i", smooth_field(Xq), smooth_field(Xq)))))
    print(f"‖u‖_L2 ≈ {u_norm:.4f}; jump sizes relative to it (hinge comparison, interior edges; the last"
          " column is basis.edge_jump: max jump in the simplicial connection / max |u_i|):")
    print("  h        face tang.  face norm.  edge tang.  edge norm.  vert tang.  vert norm.  vert (connection)")
    for row in cont:
        print("  " + "  ".join(f"{v:.3e}" for v in (row[0], *(row[1:7] / u_norm), row[7])))
    R_CONT = {k: fitted_rate(cont[:, 0], cont[:, i]) for k, i in
              (("face_t", 1), ("face_n", 2), ("edge_n", 4), ("vert_t", 5), ("vert_n", 6))}
    print("fitted rates:", {k: round(v, 3) for k, v in R_CONT.items()})
    plotting.convergence_plot(cont[:, 0], {"face, tangential jump": (cont[:, 1] / u_norm, 1),
                                           "face, normal jump": (cont[:, 2] / u_norm, 1),
                                           "edge, normal jump": (cont[:, 4] / u_norm, 1),
                                           "vertex, tangential (hinge)": (cont[:, 5] / u_norm, 2),
                                           "vertex, normal (hinge)": (cont[:, 6] / u_norm, 2)},
                              "04_continuity.png", title="Jumps across edges of a smooth field on icospheres",
                              ylabel="largest jump / ‖u‖")
    assert 0.85 < R_CONT["face_t"] < 1.15 and 0.85 < R_CONT["face_n"] < 1.15  # O(h)
    assert (cont[:, 3] / u_norm).max() < 1e-14  # Whitney: tangential component exactly shared
    assert 0.85 < R_CONT["edge_n"] < 1.15  # O(h) normal jump
    assert R_CONT["vert_t"] > 1.85 and R_CONT["vert_n"] > 1.85  # O(K_t) = O(h²) under the hinge
    assert cont[:, 7].max() < 1e-13  # continuous in its own connection (round-off)
    claim("face", "con", "no clear vector along edges (discontinuous)", "I §7, Conclusion",
          f"jump O(h^{R_CONT['face_t']:.2f}) tangential, O(h^{R_CONT['face_n']:.2f}) normal", True)
    claim("edge", "con", "discontinuous reconstruction (normal component)", "II §6, Conclusion",
          f"tangential jump ≤ {(cont[:, 3] / u_norm).max():.0e} (exact); normal O(h^{R_CONT['edge_n']:.2f})", True)
    claim("vertex", "pro", "continuous interpolation of vertex vectors", "III §5, Conclusion",
          f"jump ≤ {cont[:, 7].max():.0e} in its connection; O(h^{R_CONT['vert_n']:.2f}) under the hinge map",
          True)

# %% [markdown]
# **Values at a vertex.** Part I §7 and Part II §6 add that face and edge
# fields have no clear vector *at a vertex*. We evaluate each reconstruction at
# every corner from each incident face, project the values onto the vertex
# tangent plane (the plane of the vertex normal), and take, per vertex, the
# largest distance to their mean; reported as the root of `Σ_v a_v spread_v²`
# (`a_v` a third of the one-ring area), relative to `‖u‖`. For the vertex
# field every face returns the same stored value, moved into its face frame;
# what is left is the projection between planes, expected O(h²).

# %%
if DEMO:
    def vertex_spread(m, W, v):
        """Root of Σ_v a_v (max over the corners at v of |P_v W − mean_v P_v W|)², P_v the
        projection onto the tangent plane of vertex v; W (3|F|, 3) corner values, v their vertex."""
        Nv = np.asarray(m.vertex_normals)[v]
        W = W - np.einsum("ij,ij->i", W, Nv)[:, None] * Nv
        cnt = np.bincount(v, minlength=m.n_vertices)
        mean = np.stack([np.bincount(v, weights=W[:, c], minlength=m.n_vertices) for c in range(3)], 1)
        d = np.linalg.norm(W - (mean / cnt[:, None])[v], axis=1)
        worst = np.zeros(m.n_vertices)
        np.maximum.at(worst, v, d)
        a_v = np.bincount(v, weights=np.repeat(np.asarray(m.face_areas) / 3, 3), minlength=m.n_vertices)
        return float(np.sqrt(np.sum(a_v * worst**2)))

    spread = []
    for L in LEVELS:
        m = SPHERES[L]
        F = np.asarray(m.F)
        fc = np.repeat(np.arange(m.n_faces), 3)  # every corner of every face
        vc = F.ravel()
        bc = np.zeros((3 * m.n_faces, 3))
        bc[np.arange(3 * m.n_faces), np.tile(np.arange(3), m.n_faces)] = 1.0
        uf = face_sample(m)
        c = E.de_rham(m, smooth_field, points=2)
        uv = vertex.world_to_vertex(m, smooth_field(np.asarray(m.V)))
        spread.append((m.mean_edge_length, vertex_spread(m, uf[fc], vc),
                       vertex_spread(m, E.whitney(m, c, fc, bc), vc),
                       vertex_spread(m, basis.face_to_world(m, fc, basis.evaluate(m, uv, 1, fc, bc)), vc)))
    spread = np.array(spread)
    R_SPREAD = [fitted_rate(spread[:, 0], spread[:, k]) for k in (1, 2, 3)]
    print("  h        face      edge      vertex   (spread of the corner values at vertices / ‖u‖)")
    for row in spread:
        print("  " + "  ".join(f"{x:.2e}" for x in (row[0], *(row[1:] / u_norm))))
    print(f"fitted rates: face {R_SPREAD[0]:.3f}, edge {R_SPREAD[1]:.3f}, vertex {R_SPREAD[2]:.3f}")
    plotting.convergence_plot(spread[:, 0], {"face": (spread[:, 1] / u_norm, 1), "edge": (spread[:, 2] / u_norm, 1),
                                             "vertex": (spread[:, 3] / u_norm, 2)},
                              "04_vertex_spread.png", title="Spread of the corner values at a vertex",
                              ylabel="spread / ‖u‖")
    assert 0.85 < R_SPREAD[0] < 1.15 and 0.85 < R_SPREAD[1] < 1.15 and R_SPREAD[2] > 1.85
    claim("face", "con", "no clear vector at vertices", "I §7",
          f"corner values at a vertex spread O(h^{R_SPREAD[0]:.2f})", True)
    claim("edge", "con", "no clear vector at vertices", "II §6",
          f"corner values at a vertex spread O(h^{R_SPREAD[1]:.2f})", True)
    claim("vertex", "pro", "one tangent vector per vertex", "III §5, Part III intro",
          f"one stored value; its face-frame copies spread O(h^{R_SPREAD[2]:.2f}) (plane projection only)", True)

# %% [markdown]
# The vertex representation is therefore "continuous" in the sense the notes
# construct — through its own discrete connection — and *not* continuous as a
# field of world vectors on the polyhedron: its jump under the hinge map is of
# second order, one order better than the other two, and vanishes only in the
# limit. The edge representation's tangential component is continuous to the
# last bit, as the Conclusion says.
#
# ## 3. The Hodge decomposition side by side
#
# The same field $u = \nabla f + J\nabla g$ is split by the face-based mixed-element
# decomposition (Eq. 13–14, `refimpl.face.hodge_decomposition`) and by the DEC
# decomposition of its de Rham 1-form (Eq. 19, `refimpl.edge.hodge_decomposition`).
# The gradient part must converge to the analytic surface gradient $\nabla f$; we
# measure the L2 distance by a degree-4 quadrature per face. Theory: both
# gradient parts are gradients of P1 functions (for the edge side, Whitney
# interpolation of an exact form `d0 α` *is* the piecewise-constant gradient of
# the P1 function α, checked below to round-off), so both errors are O(h).
# Orthogonality of the three parts is an exact property of both.

# %%
if DEMO:
    def l2_error(m, piece, exact):
        """L2 distance between a reconstruction piece(faces, bary) and an analytic field
        (projected to the face planes), by the degree-4 triangle rule."""
        Bq, wq4 = TRIANGLE_RULES[4]
        N = np.asarray(m.face_normals)
        fa = np.arange(m.n_faces)
        tot = 0.0
        for q in range(len(wq4)):
            Bb = np.broadcast_to(Bq[q], (m.n_faces, 3))
            X = np.einsum("fk,fkc->fc", Bb, np.asarray(m.V)[np.asarray(m.F)])
            ex = exact(X)
            ex -= np.einsum("ij,ij->i", ex, N)[:, None] * N
            d = piece(fa, Bb) - ex
            tot += wq4[q] * np.sum(np.asarray(m.face_areas) * np.einsum("fi,fi->f", d, d))
        return float(np.sqrt(tot))

    hodge_rows = []
    for L in LEVELS:
        m = SPHERES[L]
        a = np.asarray(m.face_areas)
        uf = face_sample(m)
        dF = face.hodge_decomposition(m, uf)
        ipf = lambda x, y: float(np.sum(a * np.einsum("fi,fi->f", x, y)))  # noqa: E731 - Eq. 7
        orth_f = max(abs(ipf(dF.gradient, dF.rotated_gradient)), abs(ipf(dF.gradient, dF.harmonic)),
                     abs(ipf(dF.rotated_gradient, dF.harmonic))) / ipf(uf, uf)
        c = E.de_rham(m, smooth_field, points=2)
        dE = E.hodge_decomposition(m, c)
        s1 = E.star1(m).diagonal()
        ipe = lambda x, y: float(x @ (s1 * y))  # noqa: E731 - the ⋆1 inner product
        orth_e = max(abs(ipe(dE.exact, dE.coexact)), abs(ipe(dE.exact, dE.harmonic)),
                     abs(ipe(dE.coexact, dE.harmonic))) / ipe(c, c)
        # Whitney(d0 α) equals the P1 gradient of α, face by face (at any point of the face)
        wh = E.whitney(m, dE.exact, np.arange(m.n_faces), np.full((m.n_faces, 3), 1 / 3))
        gr = face.gradient(m, dE.alpha)
        assert np.abs(wh - gr).max() <= 1e-12 * np.abs(gr).max()
        hodge_rows.append((m.mean_edge_length,
                           l2_error(m, lambda f, b: dF.gradient, grad_f),
                           l2_error(m, lambda f, b: E.whitney(m, dE.exact, f, b), grad_f),
                           orth_f, orth_e))
    hodge_rows = np.array(hodge_rows)
    R_HODGE = (fitted_rate(hodge_rows[:, 0], hodge_rows[:, 1]), fitted_rate(hodge_rows[:, 0], hodge_rows[:, 2]))
    print("  h         ‖∇f_face − ∇f‖  ‖dα_edge − ∇f‖  orthogonality face  orthogonality edge")
    for row in hodge_rows:
        print("  " + "  ".join(f"{v:.3e}" for v in row))
    print(f"fitted rates of the gradient part: face {R_HODGE[0]:.3f}, edge {R_HODGE[1]:.3f} (theory 1)")
    plotting.convergence_plot(hodge_rows[:, 0], {"face ∇f": (hodge_rows[:, 1], 1), "edge dα": (hodge_rows[:, 2], 1)},
                              "04_hodge.png", title="Gradient part of the Hodge decomposition", ylabel="L2 error")
    assert 0.9 < R_HODGE[0] < 1.1 and 0.9 < R_HODGE[1] < 1.1
    assert hodge_rows[:, 3:].max() < 1e-13  # orthogonal to round-off, relative to ‖u‖²

# %% [markdown]
# **Harmonic dimension.** On a closed surface of genus g both discretizations
# must have a harmonic space of dimension exactly 2g. We count it as the
# kernel of each vector Laplacian — face Eq. 15 (`de_rham_laplacian` with the
# Eq. 7 mass), edge Eq. 17 ($M$ with `⋆1`) — by shift-invert Lanczos, on the
# shared genus-2 mesh `eight.off` and on tori of revolution at four
# resolutions (2g = 2).
#
# The vertex side has no Hodge decomposition in the notes (Part III §5). Two
# honest substitutes can be measured:
#
# * the **Cauchy–Riemann energy** `2∫|∂u|² = ½∫(div² + curl²)` of the vertex
#   field (the `∂` part of the Bochner form, chapter 03 §3.3), whose kernel in
#   the continuum is exactly the harmonic fields. We assemble `∫ conj(∂Ψ_a) ∂Ψ_b`
#   by quadrature from `basis.covariant_derivative_rows`, check
#   `2(∫|∂u|² + ∫|∂̄u|²) = ∫|∇u|²` against refimpl's closed-form Bochner
#   Laplacian, and count small eigenvalues of `(4 A_∂, M)`;
# * a **collocated split** with P1 potentials `f, g` on the vertices: the
#   vertex gradient is the adjoint of the weak divergence, `grad f = M⁻¹ B f`
#   with `B_ij = ∫ conj(Ψ_i) ∇φ_j`, and the rotated gradient is `i · grad g`.
#   Its "harmonic" fields are those orthogonal to both, `Bᴴ u = 0`.

# %%
if DEMO:
    def smallest_eigs(A, M, k, sigma=-0.1):
        v0 = np.random.default_rng(0).standard_normal(A.shape[0]).astype(A.dtype)
        return np.sort(ssla.eigsh(A.tocsc(), k=k, M=M.tocsc(), sigma=sigma, which="LM", v0=v0, tol=1e-10,
                                  return_eigenvectors=False).real)

    def cr_forms(m, order=5):
        """(A_∂, A_∂̄) of vertex vector fields: u^H A_∂ u = ∫|∂u|², u^H A_∂̄ u = ∫|∂̄u|², by
        Gauss–Duffy quadrature of the closed-form covariant derivative (chapter 03 §3.1)."""
        faces, bary, wts = basis.quadrature_points(m, order)
        R = basis.covariant_derivative_rows(m, 1, faces, bary)  # (q, 2, 3): ∇_{e1}, ∇_{e2} per corner
        F = np.asarray(m.F)
        rows, cols = np.repeat(F, 3, axis=1).ravel(), np.tile(F, (1, 3)).ravel()
        out = []
        for d in (0.5 * (R[:, 0] - 1j * R[:, 1]), 0.5 * (R[:, 0] + 1j * R[:, 1])):
            loc = np.zeros((m.n_faces, 3, 3), complex)
            np.add.at(loc, faces, wts[:, None, None] * np.conj(d)[:, :, None] * d[:, None, :])
            out.append(sps.csr_matrix((loc.ravel(), (rows, cols)), shape=(m.n_vertices,) * 2))
        return out

    def harmonic_counts(m, k_face, k_vert, star="circumcentric"):
        wf = smallest_eigs(face.de_rham_laplacian(m), face.frame_mass(m), k_face)
        we = smallest_eigs(E.hodge_laplacian_1(m, star), E.star1(m, star), k_face)
        A, Mv = vertex.operators(m, 1)
        Adz, Adzb = cr_forms(m)
        bochner = abs(2 * (Adz + Adzb) - A).max() / abs(A).max()
        wv = smallest_eigs(4 * Adz, Mv, k_vert)
        return wf, we, wv, bochner

# %% [markdown]
# On the shared genus-2 mesh, face (Eq. 15) and edge (Eq. 17) must show exactly 2g = 4 zero
# eigenvalues, the vertex ∂-energy two complex ones far below the rest but not zero.

# %%
if DEMO:
    wf8, we8, wv8, b8 = harmonic_counts(EIGHT, 6, 4, G2_STAR)
    gap_f, gap_e = wf8[4], we8[4]
    print(f"{G2_NAME} (genus 2), smallest eigenvalues:")
    print("  face Eq. 15:", wf8, "\n  edge Eq. 17:", we8, "\n  vertex 4A_∂ (complex):", wv8,
          f"\n  check 2(A_∂ + A_∂̄) = A (Bochner, closed form): {b8:.1e}")
    assert b8 < 1e-10
    assert (np.abs(wf8[:4]) < 1e-10 * gap_f).all() and wf8[4] > 0.1 * gap_f  # exactly 4 = 2g zeros
    assert (np.abs(we8[:4]) < 1e-10 * gap_e).all()
    # vertex: 2 complex (= 4 real) eigenvalues well below the rest, but not zero
    assert wv8[0] > 1e-4 * wv8[2]
    if HAVE_EIGHT:
        assert wv8[1] < 0.05 * wv8[2]
    else:
        # The generated surface's rim (stretched triangles where its two sheets meet) keeps the
        # pair at about a tenth of the next eigenvalue at this size; what is asserted instead
        # is that the pair is separated from the rest and sinks relative to it under refinement
        # (the O(h²) rate itself is measured on the tori below, where no rim spoils it).
        wv_coarse = harmonic_counts(families.genus2(0.1), 6, 4, G2_STAR)[2]
        print(f"  vertex 4A_∂ on genus2(0.1): {wv_coarse}; λ2/λ3 = {wv_coarse[1] / wv_coarse[2]:.3f} "
              f"-> {wv8[1] / wv8[2]:.3f} on {G2_NAME}")
        assert wv8[1] < 0.2 * wv8[2] and wv8[1] / wv8[2] < wv_coarse[1] / wv_coarse[2]

# %% [markdown]
# Tori of revolution at four resolutions (2g = 2) give the rate at which the vertex field's
# near-harmonic pair approaches zero, while the face and edge zeros stay exact.

# %%
if DEMO:
    tor = []
    for nm in (16, 32, 64, 128):
        m = families.torus(1.0, 0.4, nm, nm // 2)
        wf, we, wv, _ = harmonic_counts(m, 3, 2)
        tor.append((m.mean_edge_length, *wf, *we, *wv))
    tor = np.array(tor)
    R_TORUS = fitted_rate(tor[:, 0], tor[:, 7])
    print("\ntori (R, r) = (1, 0.4):  h, face λ1..3, edge λ1..3, vertex 4A_∂ λ1..2")
    for row in tor:
        print("  " + "  ".join(f"{v:+.2e}" for v in row))
    print(f"vertex near-harmonic eigenvalue → 0 at rate {R_TORUS:.3f}")
    assert np.abs(tor[:, [1, 2, 4, 5]]).max() < 1e-10 * tor[:, [3, 6]].min()  # 2 = 2g exact zeros
    assert R_TORUS > 1.8  # a consistent, not exact, harmonic pair: O(h²) like the spectrum (section 4)
    claim("face", "pro", "simple Helmholtz–Hodge decomposition", "I §7",
          f"orthogonal to {hodge_rows[:, 3].max():.0e}; harmonic dim 4 on genus 2 exact; ∇ part O(h^{R_HODGE[0]:.2f})",
          True)
    claim("edge", "pro", "simple DEC operators, Hodge decomposition", "II §6, Conclusion",
          f"orthogonal to {hodge_rows[:, 4].max():.0e}; harmonic dim 4 on genus 2 exact; dα O(h^{R_HODGE[1]:.2f})",
          True)

# %% [markdown]
# Now the collocated split. Its Gram matrix is `S = Bᴴ M⁻¹ B`: `Re S` is the
# Gram matrix of the gradients, `−Im S` the pairing of gradients with rotated
# gradients (a weak `curl ∘ grad`), which must vanish for an orthogonal split.
# We report, with dense linear algebra on small irregular meshes (symmetric
# generated meshes carry extra, symmetry-forced null vectors of $B$, so the
# torus and the genus-2 surface are jittered by 5 % of h): the
# dimension of `Bᴴ u = 0` (the collocated "harmonic" space, 2·(|V| − rank B)
# reals) on a sphere, a torus and a genus-2 surface, and on Delaunay spheres of
# growing size the largest principal cosine between the gradient space and the
# rotated-gradient space, together with the cosine for the smooth pair
# $\nabla f, J\nabla g$ of section 2 (non-symmetric `f = eˣ sin 2y`, `g = x cos 3z + y²`).
# Face and edge have cosine 0 exactly (previous cell).

# %%
if DEMO:
    def collocated_ops(m, order=5):
        """(M, B): the vertex mass by quadrature and B_ij = ∫ conj(Ψ_i) ∇φ_j (face-frame complex)."""
        faces, bary, wts = basis.quadrature_points(m, order)
        psi = bary * np.exp(1j * (basis.face_transitions(m, 1)[faces]
                                  + (vertex.face_curvature(m)[faces] / 3)[:, None]
                                  * (bary[:, [1, 2, 0]] - bary[:, [2, 0, 1]])))  # Ψ_c, chapter 03 §2.3
        G = _p1.p1_hat_gradients(np.asarray(m.V)[np.asarray(m.F)])
        fr = np.asarray(m.face_frames)
        gz = np.einsum("fci,fi->fc", G, fr[:, 0]) + 1j * np.einsum("fci,fi->fc", G, fr[:, 1])
        F = np.asarray(m.F)
        rows, cols = np.repeat(F, 3, axis=1).ravel(), np.tile(F, (1, 3)).ravel()
        mats = []
        for right in (psi, gz[faces]):
            loc = np.zeros((m.n_faces, 3, 3), complex)
            np.add.at(loc, faces, wts[:, None, None] * np.conj(psi)[:, :, None] * right[:, None, :])
            mats.append(sps.csr_matrix((loc.ravel(), (rows, cols)), shape=(m.n_vertices,) * 2))
        return mats

    def jittered(m, a=0.05, seed=0):
        """Positions moved by a·h at random: the generated torus and genus-2 surface are
        symmetric, and their symmetry forces extra exact null vectors of B (4 complex on the
        16 × 8 torus, 3 on genus2(0.2); the icospheres have such vectors too, hence a
        Delaunay sphere); a 5 % jitter removes them and leaves the generic count."""
        rng = np.random.default_rng(seed)
        return TriMesh(m.V + a * m.mean_edge_length * rng.standard_normal(m.V.shape), m.F)

# %% [markdown]
# The collocated "harmonic" dimension, 2·(|V| − rank B), on closed meshes of genus 0, 1 and 2,
# to set beside the budget counted in section 1.

# %%
if DEMO:
    coll = []
    for name, m in (("delaunay sphere", families.delaunay_sphere(300, seed=1)),
                    ("jittered torus", jittered(families.torus(1.0, 0.4, 16, 8))),
                    ("jittered genus2", jittered(g2))):
        M_, B_ = collocated_ops(m)
        assert abs(M_ - vertex.mass_matrix(m, 1)).max() < 1e-10 * abs(M_).max()  # our Ψ = refimpl's Ψ
        s = np.linalg.svd(B_.toarray(), compute_uv=False)
        rank_b = int((s > 1e-11 * s[0]).sum())
        coll.append((name, m.genus, 2 * (m.n_vertices - rank_b)))
        print(f"{name:16s} genus {m.genus}: collocated harmonic dimension {2 * (m.n_vertices - rank_b)}"
              f" (2g = {2 * m.genus}); next singular value of B / largest: {s[rank_b - 1] / s[0]:.1e}")
    assert all(d == 2 for _, _, d in coll)  # the counting budget of section 1, not 2g

# %% [markdown]
# Orthogonality of the collocated split on Delaunay spheres of three sizes: the largest principal
# cosine between gradients and rotated gradients, and the cosine of one smooth pair.

# %%
if DEMO:
    cosines = []
    for npts in (200, 400, 800):
        m = families.delaunay_sphere(npts, seed=3)
        M_, B_ = collocated_ops(m)
        Bd = B_.toarray()
        S = Bd.conj().T @ np.linalg.solve(M_.toarray(), Bd)
        w_, Q = np.linalg.eigh(S.real)
        keep = w_ > 1e-10 * w_.max()
        Wh = Q[:, keep] / np.sqrt(w_[keep])
        max_cos = np.linalg.svd(Wh.T @ S.imag @ Wh, compute_uv=False)[0]
        X = np.asarray(m.V)
        fs, gs = np.exp(X[:, 0]) * np.sin(2 * X[:, 1]), X[:, 0] * np.cos(3 * X[:, 2]) + X[:, 1] ** 2
        smooth_cos = abs(fs @ S.imag @ gs) / np.sqrt((fs @ S.real @ fs) * (gs @ S.real @ gs))
        cosines.append((m.mean_edge_length, max_cos, smooth_cos))
        print(f"delaunay sphere {npts:4d}: h = {m.mean_edge_length:.3f}, largest principal cosine "
              f"{max_cos:.6f}, cosine of the smooth pair {smooth_cos:.2e}")
    cosines = np.array(cosines)
    assert (cosines[:, 1] > 0.99).all()  # the spaces nearly intersect at every resolution
    assert (np.diff(cosines[:, 2]) < 0).all()  # smooth fields: orthogonal only in the limit
    claim("vertex", "con", "no clear Hodge decomposition", "III §5, Conclusion",
          f"collocated split: harmonic dim 2 for g = 0, 1, 2; principal cosine ≥ {cosines[:, 1].min():.3f}; "
          f"∂-energy has 2g near-zeros, O(h^{R_TORUS:.1f}), not exact", True)

# %% [markdown]
# So the vertex representation does know the harmonic fields — its
# Cauchy–Riemann energy has exactly 2g small eigenvalues on the torus and on
# `eight.off`, converging to 0 at second order — but only approximately, and a
# collocated split with P1 potentials is neither orthogonal (some gradient and
# rotated-gradient fields are nearly parallel: cosine above 0.99 at every
# size) nor of the right harmonic dimension (2 on every closed mesh, as the
# counting of section 1 predicts). This is the Conclusion's last remark,
# quantified; the counting argument is recorded as erratum E50.
#
# ## 4. Laplacian spectra side by side
#
# On the unit sphere the Hodge Laplacian on 1-forms (equivalently on vector
# fields, `∫ div² + curl²`) has eigenvalues `l(l+1)`, $l \geq  1$, real
# multiplicity `2(2l+1)`; the Bochner Laplacian `∇*∇` has `l(l+1) − 1`
# (Weitzenböck, $K = 1$), complex multiplicity `2l+1`. The representations
# give, on the same icospheres:
#
# * face: the de Rham Laplacian of Eq. 15 with the Eq. 7 mass (it approximates
#   `∫ div² + ∫ curl²`, erratum E8), expected `l(l+1)`;
# * edge: the pencil `(M, ⋆1)` of Eq. 17 (erratum E13), expected `l(l+1)`;
# * vertex: the Bochner Laplacian of Eq. 26 with its Galerkin mass, expected
#   `l(l+1) − 1` (chapter 03 §4 asserts the same), and `4 A_∂` of section 3,
#   expected `l(l+1)`.
#
# Errors are the largest relative error over each cluster (l = 1, 2);
# theory: O(h²) for all (lowest-order elements on a smooth surface).

# %%
if DEMO:
    spec = []
    for L in LEVELS:
        m = SPHERES[L]
        wf = smallest_eigs(face.de_rham_laplacian(m), face.frame_mass(m), 20, -0.5)[:16]
        we = smallest_eigs(E.hodge_laplacian_1(m), E.star1(m), 20, -0.5)[:16]
        A, Mv = vertex.operators(m, 1)
        wv = smallest_eigs(A, Mv, 10, -1.5)[:8]
        wd = smallest_eigs(4 * cr_forms(m)[0], Mv, 10, -0.5)[:8]
        hodge = np.repeat([2.0, 6.0], [6, 10])
        boch = np.repeat([1.0, 5.0], [3, 5])
        errs = []
        for w_, ex in ((wf, hodge), (we, hodge), (wv, boch), (wd, boch + 1)):
            rel = np.abs(w_ - ex) / ex
            errs += [rel[ex == ex[0]].max(), rel[ex != ex[0]].max()]
        spec.append((m.mean_edge_length, *errs))
    spec = np.array(spec)
    names = ["face l=1", "face l=2", "edge l=1", "edge l=2", "vertex ∇*∇ l=1", "vertex ∇*∇ l=2",
             "vertex 4A_∂ l=1", "vertex 4A_∂ l=2"]
    R_SPEC = {n_: fitted_rate(spec[:, 0], spec[:, i + 1]) for i, n_ in enumerate(names)}
    print("relative eigenvalue errors (largest in the cluster):")
    print("  level  h       " + "  ".join(f"{n_:>15s}" for n_ in names))
    for L, row in zip(LEVELS, spec):
        print(f"  {L}      {row[0]:.4f}  " + "  ".join(f"{v:15.3e}" for v in row[1:]))
    print("fitted rates: " + ", ".join(f"{k} {v:.2f}" for k, v in R_SPEC.items()))
    plotting.convergence_plot(spec[:, 0], {n_: (spec[:, i + 1], 2) for i, n_ in enumerate(names)},
                              "04_spectra.png", title="Vector Laplacian spectra on icospheres, three representations",
                              ylabel="relative eigenvalue error")
    assert all(1.8 < v < 2.3 for v in R_SPEC.values())
    claim("face", "pro", "simple differential operators (mixed FEM)", "I §7",
          f"Eq. 15 spectrum O(h^{min(R_SPEC['face l=1'], R_SPEC['face l=2']):.2f}); "
          f"{STORAGE['face'][1]:.1f} nonzeros per row", True)
    claim("vertex", "pro", "pointwise and integral first/second-order operators", "III §5",
          f"Bochner (Eq. 26) and ∂-energy spectra O(h^{min(R_SPEC['vertex ∇*∇ l=2'], R_SPEC['vertex 4A_∂ l=2']):.2f}); "
          f"{STORAGE['vertex'][1]:.1f} complex nonzeros per row", True)

# %% [markdown]
# All eight cluster errors converge at second order. The face and edge spectra agree
# to three or four digits on every level: both operators are, on the gradient
# part, the cotan Laplacian of P1 functions with a lumped vertex mass, and on
# the co-gradient part a Laplacian of a dual scalar (CR functions for the
# face, 2-forms for the edge). The shift between `4A_∂` and the Bochner
# Laplacian is the curvature term of Eq. 6 (Weitzenböck's formula), which the
# vertex discretization satisfies exactly as a matrix identity (errata E18);
# on the unit sphere the curvature density is close to 1, hence a shift of
# about 1 in every eigenvalue.
#
# ## 5. The smoothest 4-direction field
#
# Both `refimpl.face.smoothest_field` (the power field on faces with the DEC
# dual-edge weights, Part I §6) and `refimpl.vertex.smoothest_field` (the
# eigenproblem of Part III §4.3 with the Bochner Laplacian of the 4th power
# bundle) minimize a quadratic energy of the 4th power of the field; on the
# unit sphere both eigenvalues should tend to $n = 4$ (`docs/ground_truth.md`). We fit the
# rate on icospheres 2–5 (on icosphere(1) the face eigenvalue, 4.018, is
# pre-asymptotic: it is closer to 4 than on icosphere(2)), then run both on `eight.off` (χ = −2) and compare the
# eigenvalue, the singularities (indices per vertex for the face field, per
# face for the vertex field) and the wall time (best of 3, same process, back
# to back). Poincaré–Hopf: the indices must sum to χ exactly. The face energy
# uses the DEC dual-edge weights `|e*|/|e|`, which do not exist on edges that
# are not locally Delaunay; we also try it on `spot.obj` (269 such edges).

# %%
if DEMO:
    N_SYM = 4
    lam = []
    for L in (2, 3, 4, 5):  # the face energy is pre-asymptotic (not monotone) on icosphere(1)
        m = SPHERES[L] if L in SPHERES else families.icosphere(L)
        lam.append((m.mean_edge_length, face.smoothest_field(m, N_SYM)[1], vertex.smoothest_field(m, N_SYM)[1]))
    lam = np.array(lam)
    R_SMOOTH = (fitted_rate(lam[:, 0], np.abs(lam[:, 1] - N_SYM)), fitted_rate(lam[:, 0], np.abs(lam[:, 2] - N_SYM)))
    print("icospheres: h, λ face, λ vertex (theory 4):")
    for row in lam:
        print(f"  {row[0]:.4f}  {row[1]:.6f}  {row[2]:.6f}")
    print(f"rates: face {R_SMOOTH[0]:.3f}, vertex {R_SMOOTH[1]:.3f}")
    plotting.convergence_plot(lam[:, 0], {"face": (np.abs(lam[:, 1] - N_SYM), 2), "vertex": (np.abs(lam[:, 2] - N_SYM), 2)},
                              "04_smoothest.png", title="Smoothest 4-direction field on icospheres: λ → 4",
                              ylabel="|λ − 4|")
    assert R_SMOOTH[0] > 1.8 and R_SMOOTH[1] > 1.8

# %% [markdown]
# On the genus-2 mesh both smoothest fields are computed and timed, and their singularities are
# checked against Poincaré–Hopf (index sum χ) and against each other, place by place.

# %%
if DEMO:
    def face_smoothest(m):
        """face.smoothest_field, or on a non-Delaunay mesh (the generated stand-in for eight.off)
        the same field computed on its intrinsic Delaunay triangulation, read back as unit vectors."""
        if bool(intrinsic.is_delaunay(m).all()):
            return face.smoothest_field(m, N_SYM)
        w_, lam_ = intrinsic.smoothest_field(m, N_SYM)[:2]
        return face.from_power(m, w_, N_SYM, unit=True), lam_

    m = EIGHT
    area = float(np.asarray(m.face_areas).sum())
    t_face, (u_face, l_face) = best_of(lambda: face_smoothest(m))
    t_vert, (u_vert, l_vert) = best_of(lambda: vertex.smoothest_field(m, N_SYM))
    load = os.getloadavg()
    idx_f = face.singularity_index(m, u_face, N_SYM)
    idx_v = vertex.singularity_index(m, u_vert, N_SYM)
    sing_f = {int(v): x for v, x in enumerate(idx_f) if x != 0}
    sing_v = {int(t): x for t, x in enumerate(idx_v) if x != 0}
    for rep, sing, lam_, t_ in (("face", sing_f, l_face, t_face), ("vertex", sing_v, l_vert, t_vert)):
        hist = dict(sorted(Counter(sing.values()).items()))
        print(f"{G2_NAME} {rep:6s}: λ·area = {lam_ * area:.4f}, {len(sing)} singularities "
              f"{ {str(k): v for k, v in hist.items()} }, Σ index = {sum(sing.values())} (χ = {m.euler_characteristic}),"
              f" {t_:.3f} s")
        assert sum(sing.values()) == Fraction(m.euler_characteristic)  # Poincaré–Hopf, exactly
        assert all(x.denominator in (1, 2, 4) for x in sing.values())
    print(f"load average during the timing: {load[0]:.2f} (2 cores)")
    # the two fields are the same field: singularities at matching places, count within a few
    cf = np.asarray(m.V)[list(sing_f)]
    cv = np.asarray(m.V)[np.asarray(m.F)[list(sing_v)]].mean(axis=1)
    dist = np.linalg.norm(cf[:, None] - cv[None], axis=2).min(axis=1)
    print(f"distance from each face-field singularity to the nearest vertex-field one: median "
          f"{np.median(dist) / m.mean_edge_length:.2f} h, max {dist.max() / m.mean_edge_length:.2f} h")
    # the same field: the same indices, each face-field singularity (at a vertex) next to a
    # vertex-field one (in a face), closer than one edge length; energies within 5 %
    assert Counter(sing_f.values()) == Counter(sing_v.values()) and dist.max() < m.mean_edge_length
    assert abs(l_face - l_vert) < 0.05 * l_vert

# %% [markdown]
# On a mesh with non-Delaunay edges the face energy's dual-edge weights do not exist, so it must
# refuse, while the vertex eigenproblem still runs.

# %%
if DEMO:
    if HAVE_SPOT:
        ND_NAME, spot = "spot.obj", TriMesh.from_file(MESHES / "spot.obj")
    else:
        ND_NAME, spot = "genus2(0.07)", EIGHT if not G2_DELAUNAY else families.genus2(0.07)
    n_nd = int((~intrinsic.is_delaunay(spot)).sum())
    try:
        face.smoothest_field(spot, N_SYM)
        spot_face = "ran"
    except ValueError as exc:  # the dual-edge weight |e*|/|e| is undefined on non-Delaunay edges
        spot_face = f"{type(exc).__name__}: {str(exc)[:70]}…"
    t_sv, (u_sv, l_sv) = best_of(lambda: vertex.smoothest_field(spot, N_SYM), 1)
    print(f"{ND_NAME} (not Delaunay, {n_nd} edges): face with DEC weights -> {spot_face}\n"
          f"    vertex -> λ·area = {l_sv * float(spot.face_areas.sum()):.4f} in {t_sv:.2f} s")
    assert n_nd > 0 and spot_face != "ran"
    claim("face", "pro", "generalization to n-vector fields is trivial", "I §7",
          f"4-field on {G2_NAME}: {len(sing_f)} sing., Σ = χ exactly; λ → 4 at O(h^{R_SMOOTH[0]:.2f}) on spheres", True)
    claim("face", "con", "non-convex, divergent smoothness measures for RoSy fields", "I §7",
          f"not with the power-field eigenproblem: λ → 4 at O(h^{R_SMOOTH[0]:.2f}); but DEC weights refuse "
          f"non-Delaunay {ND_NAME}", False)
    claim("vertex", "pro", "generalization to n-vector fields is trivial", "III §5",
          f"4-field on {G2_NAME}: {len(sing_v)} sing., Σ = χ exactly; λ → 4 at O(h^{R_SMOOTH[1]:.2f}); runs on {ND_NAME}",
          True)
    claim("edge", "con", "generalization to n-vector fields not studied", "II §6",
          "refimpl.edge has no n-field: nothing to measure", True)

# %% [markdown]
# The picture: the two cross fields on `eight.off`, face field (left) and
# vertex field (right), drawn by line integral convolution of their four
# directions, with their singularities coloured by index (the palette of every
# figure of the book: warm positive, cool negative).

# %%
if DEMO:
    marks_f = (cf, np.array([float(x) for x in sing_f.values()]))
    marks_v = (cv, np.array([float(x) for x in sing_v.values()]))
    d_vert = vertex.vertex_to_world(EIGHT, np.exp(1j * np.angle(u_vert) / N_SYM))
    plotting.draw_fields(EIGHT, [u_face, d_vert],
                         [f"face-based (Part I): {len(sing_f)} singularities",
                          f"vertex-based (Part III): {len(sing_v)} singularities"],
                         "04_cross_fields_eight.png", n=N_SYM, singularities=[marks_f, marks_v], panel_px=(520, 480))

# %% [markdown]
# ## 6. Cost: building the operators and one solve
#
# Same mesh (icosphere(5), 20 480 faces; the ratios, not the absolute times,
# are the point on this shared 2-core machine), same task for each
# representation: assemble its vector Laplacian and mass from a fresh mesh
# (no cached geometry), then factor and solve one screened Poisson problem
# $(L + M) x = M b$ by sparse Cholesky (`refimpl.linalg.spd_solve`), and for
# face and edge one full Hodge decomposition. Best of 3, back to back in this
# process; the load average is printed with the table.

# %%
if DEMO:
    LEVEL_COST = 5
    rng = np.random.default_rng(0)
    builders = {
        "face": lambda: (lambda m_: (face.de_rham_laplacian(m_), face.frame_mass(m_)))(families.icosphere(LEVEL_COST)),
        "edge": lambda: (lambda m_: (E.hodge_laplacian_1(m_), E.star1(m_)))(families.icosphere(LEVEL_COST)),
        "vertex": lambda: vertex.operators(families.icosphere(LEVEL_COST), 1),
    }
    t_mesh, mc = best_of(lambda: families.icosphere(LEVEL_COST))
    uc = rng.standard_normal((mc.n_faces, 3))
    uc -= np.einsum("ij,ij->i", uc, mc.face_normals)[:, None] * mc.face_normals
    cc = rng.standard_normal(mc.n_edges)
    hodge_t = {"face": best_of(lambda: face.hodge_decomposition(families.icosphere(LEVEL_COST), uc))[0] - t_mesh,
               "edge": best_of(lambda: E.hodge_decomposition(families.icosphere(LEVEL_COST), cc))[0] - t_mesh}
    COST = {}
    for rep, build in builders.items():
        tb, (A, M) = best_of(build)
        b = rng.standard_normal(A.shape[0]).astype(A.dtype)
        K = (A + M).tocsc()
        ts, x = best_of(lambda: linalg.spd_solve(K, M @ b))
        res = np.abs(K @ x - M @ b).max() / np.abs(M @ b).max()
        assert res < 1e-10
        COST[rep] = (A.shape[0], A.dtype, A.nnz, tb - t_mesh, ts, res, hodge_t.get(rep))
    load = os.getloadavg()
    print(f"icosphere({LEVEL_COST}): |V| = {mc.n_vertices}, |E| = {mc.n_edges}, |F| = {mc.n_faces}; "
          f"mesh build {t_mesh:.3f} s (subtracted); backend {linalg.default_backend()}; "
          f"load average {load[0]:.2f} / {load[1]:.2f} (1 / 5 min, 2 cores)")
    print(f"{'':7s} {'unknowns':>9s} {'dtype':>10s} {'nnz':>9s} {'assemble s':>11s} {'factor+solve s':>15s}"
          f" {'residual':>9s} {'Hodge s':>8s}")
    for rep, (n_, dt, nnz, tb, ts, res, th) in COST.items():
        print(f"{rep:7s} {n_:9d} {str(dt):>10s} {nnz:9d} {tb:11.3f} {ts:15.3f} {res:9.1e} "
              f"{'—' if th is None else f'{th:.3f}':>8s}")
    claim("edge", "pro", "simple operators, nearly as cheap as face-based", "II §6",
          f"assemble+solve {COST['edge'][3] + COST['edge'][4]:.2f} s vs face {COST['face'][3] + COST['face'][4]:.2f} s "
          f"(icosphere({LEVEL_COST}))", COST["edge"][3] + COST["edge"][4] <= COST["face"][3] + COST["face"][4])
    claim("vertex", "con", "extra structures cost preprocessing", "Conclusion",
          f"assemble {COST['vertex'][3]:.2f} s vs edge {COST['edge'][3]:.2f} s; but solve {COST['vertex'][4]:.2f} s "
          f"(fewest unknowns)", COST["vertex"][3] >= COST["edge"][3])

# %% [markdown]
# ## 7. The pros and cons, with the numbers
#
# Every row below was appended by the cell that measured it, with the value
# printed there; the last column says whether the measurement supports the
# notes' claim (our paraphrase; section numbers of the notes in the second
# column). A "no" is a place where refimpl's measurement disagrees with, or
# qualifies, the notes.

# %%
if DEMO:
    order = {"face": 0, "edge": 1, "vertex": 2, "all": 3}
    lines = ["| representation | notes | claim | pro/con | measured | supported |",
             "|---|---|---|---|---|---|"]
    for rep, kind, text, where, measured, holds in sorted(CLAIMS, key=lambda c: (order[c[0]], c[1] == "con")):
        cells = [rep, where, text, kind, measured, "yes" if holds else "no"]
        lines.append("| " + " | ".join(x.replace("|", "\\|") for x in cells) + " |")  # |E| inside a cell
    show_markdown("\n".join(lines))
    assert len({c[0] for c in CLAIMS}) == 4 and len(CLAIMS) >= 15
    print(f"chapter ran in {time.perf_counter() - T_START:.1f} s")

# %% [markdown]
# The one "no": Part I §7 lists non-convex, divergent smoothness measures as a
# con of face-based n-direction fields. That describes the angle-based
# energies cited in Part I §6, not the representation: the power-field energy
# on faces (Knöppel et al. 2013, face version) is quadratic, its smoothest
# field is an eigenvector, its eigenvalue converges at second order, and it
# finds the same singularities as the vertex-based field. What we do measure
# against it is the Delaunay requirement of its DEC weights (erratum E51).
# Several rows qualify their "yes": the vertex field is continuous through its
# own connection only (O(h²) under the hinge map, E20), and its harmonic
# fields are approximate (E50).
#
# Reading the table as the Conclusion suggests — start from the structure the
# application needs:
#
# * an exact, orthogonal Hodge decomposition with the right harmonic
#   dimension: face or edge (section 3); the edge representation does it with
#   the fewest stored quantities and the cheaper Laplacian (sections 1, 6);
# * a field with one value per vertex, continuous through its connection, a
#   covariant derivative everywhere, and n-direction design on any mesh
#   (including non-Delaunay ones such as `spot.obj`): vertex (sections 2, 5) —
#   paying with stored structures and an only approximate harmonic space;
# * n-direction fields on Delaunay meshes: face and vertex give the same
#   singularities and Poincaré–Hopf exactly, at comparable cost (section 5).
