"""Relabelling invariance of the public operators and algorithms (a hunt for numbering bugs).

The mesh is the same surface whatever the numbering; only conventions that are *declared* to
follow the numbering may change: the canonical edge orientation ``i < j`` (so 1-forms change
sign on the edges whose end points swap order), the per-face frames (``e1`` along corner
0 → 1) and the per-vertex frames (``e1`` towards the first one-ring neighbour). For every mesh
we build a relabelled copy — a random vertex permutation, a random face permutation and a
cyclic rotation ``(a, b, c) → (b, c, a)`` of the corners of every face (same orientation) —
and check that each operator gives the same answer up to that relabelling:

* matrices: ``P_out A P_inᵀ = A'``, with the edge permutation and signs derived from the two
  meshes' ``edges`` for 1-forms, and with the unitary frame change (from the package's own
  frame functions) for operators on frame coordinates, to machine precision relative to the
  operator's scale;
* fields: world vectors, 1-forms through the edge map, energies, eigenvalues, indices;
* algorithms with choices (trees, phases, bases): the invariant content only — designed fields
  up to the global phase the API leaves free, harmonic bases through their projectors.

Legitimate numbering choices, compared modulo the choice: the global
phase of smoothest fields, trivial connections and unoriented designs (fixed at vertex 0 or a
root face), tree–cotree generators and cohomology bases (compared as spans), the per-element
frames (compared through world vectors or the frame change).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, families, scalar
from refimpl import edge as E
from refimpl import face as Fc
from refimpl import vertex as Vx
from refimpl.sampling import spread_faces, spread_vertices

from _compare import assert_close, dense  # noqa: E402  (tests/ is on sys.path)
from _zoo import NAMED, NAMED_CLOSED, NAMED_WITH_BOUNDARY, named  # noqa: E402

EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------------------------
# meshes and the relabelling maps
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Relabelled:
    """``a`` the original, ``b`` the relabelled mesh; ``pv[v'] = v`` (old vertex of new vertex
    v'), ``pf[f'] = f``, ``pe[e'] = e`` with ``se[e'] = ±1`` (−1 where the canonical direction
    of the new edge runs against the old one); ``ivx``/``ifc`` the inverse maps old → new."""

    a: TriMesh
    b: TriMesh
    pv: np.ndarray
    pf: np.ndarray
    pe: np.ndarray
    se: np.ndarray
    ivx: np.ndarray
    ifc: np.ndarray
    ied: np.ndarray
    cperm: np.ndarray  # corner k of new face f' is corner cperm[k] of old face pf[f']

    # -- vectors ---------------------------------------------------------------------------
    def form(self, c):
        """Old 1-form (nE,) → new numbering."""
        return self.se * np.asarray(c)[self.pe]

    # -- matrices --------------------------------------------------------------------------
    def perm(self, kind):
        """Sparse ``P`` with ``x_new = P x_old`` for ``kind`` in vertex / face / edge / form /
        face3 (world-vector layout ``3f + c``)."""
        if kind == "vertex":
            idx, val = self.pv, np.ones(len(self.pv))
        elif kind == "face":
            idx, val = self.pf, np.ones(len(self.pf))
        elif kind == "edge":
            idx, val = self.pe, np.ones(len(self.pe))
        elif kind == "form":
            idx, val = self.pe, self.se
        elif kind == "face3":
            idx = (3 * self.pf[:, None] + np.arange(3)).ravel()
            val = np.ones(len(idx))
        else:  # pragma: no cover - a typo in this file
            raise KeyError(kind)
        n = len(idx)
        return sps.csr_matrix((val, (np.arange(n), idx)), shape=(n, n))

    def face_gauge(self):
        """(nF',) complex unit ``g`` with ``z_new = g · z_old[pf]`` for face-frame complex
        encodings: the new frame's ``e1`` read in the old face frame (package functions)."""
        e1_new = np.asarray(self.b.face_frames)[:, 0]
        w = np.zeros((self.a.n_faces, 3))
        w[self.pf] = e1_new
        z = Fc.to_complex(self.a, w)[self.pf]
        return np.conj(z / np.abs(z))

    def vertex_gauge(self):
        """(nV',) complex unit ``g`` with ``z_new = g · z_old[pv]`` for vertex-frame (rescaled
        polar angle, Eq. 21) encodings of a vector (its n-th power for n-fields). Computed
        intrinsically, without the package's frame maps: the new frame's ``e1`` points to the
        new first one-ring neighbour, whose rescaled polar angle in the old frame is ``r_v``
        times the sum of the corner angles at ``v`` swept counter-clockwise from the old first
        neighbour."""
        a, b = self.a, self.b
        ro = np.asarray(a.one_ring_offsets)
        rv = np.asarray(a.one_ring_vertices)
        rf = np.asarray(a.one_ring_faces)
        nV = a.n_vertices
        cnt = np.diff(ro)
        own = np.repeat(np.arange(nV), cnt)
        F = np.asarray(a.F)
        has = rf >= 0
        ang = np.zeros(len(rv))
        corner = np.argmax(F[rf[has]] == own[has][:, None], axis=1)
        ang[has] = np.asarray(a.corner_angles)[rf[has], corner]
        excl = np.cumsum(ang) - ang
        excl -= np.repeat(excl[ro[:-1]], cnt)
        theta = Vx.rescale_factors(a)[own] * excl
        key = own * nV + rv
        order = np.argsort(key)
        first_b = np.asarray(b.one_ring_vertices)[np.asarray(b.one_ring_offsets)[:-1]]
        want = self.pv * nV + self.pv[first_b]
        pos = order[np.searchsorted(key[order], want)]
        assert np.array_equal(key[pos], want)
        return np.exp(-1j * theta[pos])


def relabel(mesh, seed=1, *, faces=True, corners=True) -> Relabelled:
    """Random vertex permutation, then (by default) a random face permutation and the corner
    rotation (a, b, c) → (b, c, a) of every face."""
    rng = np.random.default_rng(seed)
    nV, nF = mesh.n_vertices, mesh.n_faces
    pv = rng.permutation(nV)
    ivx = np.empty(nV, np.int64)
    ivx[pv] = np.arange(nV)
    pf = rng.permutation(nF) if faces else np.arange(nF)
    ifc = np.empty(nF, np.int64)
    ifc[pf] = np.arange(nF)
    cperm = np.array([1, 2, 0] if corners else [0, 1, 2])
    F2 = ivx[np.asarray(mesh.F)[pf]][:, cperm]
    b = TriMesh(np.asarray(mesh.V)[pv], F2)
    old = pv[np.asarray(b.edges)]
    lo, hi = old.min(axis=1), old.max(axis=1)
    Ea = np.asarray(mesh.edges)
    key = Ea[:, 0] * nV + Ea[:, 1]  # sorted: canonical edges are lexicographic
    pe = np.searchsorted(key, lo * nV + hi)
    assert np.array_equal(key[pe], lo * nV + hi)
    se = np.where(old[:, 0] < old[:, 1], 1.0, -1.0)
    ied = np.empty(len(pe), np.int64)
    ied[pe] = np.arange(len(pe))
    return Relabelled(mesh, b, pv, pf, pe, se, ivx, ifc, ied, cperm)


@lru_cache(maxsize=None)
def case(name) -> Relabelled:
    return relabel(named(name))


ALL = list(NAMED)
SMALL = ["sphere", "disk", "torus", "annulus"]
CLOSED = list(NAMED_CLOSED)
WITH_BOUNDARY = list(NAMED_WITH_BOUNDARY)


# ---------------------------------------------------------------------------------------------
# comparison helpers
# ---------------------------------------------------------------------------------------------



MACHINE = 200 * EPS  # assembled operators: sums of a few dozen rounded terms per entry


def assert_matrix(A_new, A_old, P_out, P_in, what):
    assert_close(A_new, P_out @ A_old @ P_in.T, MACHINE, what)


def projector(B, W=None):
    """Orthogonal projector on span(B) in the inner product ``W`` (diagonal, or identity)."""
    B = np.asarray(B)
    if W is None:
        Q, _ = np.linalg.qr(B)
        return Q @ Q.conj().T
    G = B.T @ (W[:, None] * B)
    return B @ np.linalg.solve(G, B.T * W[None, :])


# =============================================================================================
# scalar
# =============================================================================================

@pytest.mark.parametrize("name", ALL)
def test_scalar_laplacian_and_masses(name):
    r = case(name)
    P = r.perm("vertex")
    assert_matrix(scalar.cotan_laplacian(r.b), scalar.cotan_laplacian(r.a), P, P, "cotan L")
    for kind in ("galerkin", "barycentric", "circumcentric", "mixed"):
        assert_matrix(scalar.mass_matrix(r.b, kind), scalar.mass_matrix(r.a, kind), P, P,
                      f"mass {kind}")


# =============================================================================================
# face
# =============================================================================================

@pytest.mark.parametrize("name", ALL)
def test_face_gradient_div_curl_operators(name):
    r = case(name)
    Pv, Pf3, Pe = r.perm("vertex"), r.perm("face3"), r.perm("edge")
    a, b = r.a, r.b
    assert_matrix(Fc.gradient_operator(b), Fc.gradient_operator(a), Pf3, Pv, "G")
    assert_matrix(Fc.rotated_gradient_operator(b), Fc.rotated_gradient_operator(a), Pf3, Pv, "JG")
    # Crouzeix–Raviart unknowns are midpoint values: scalars, no sign with the edge direction
    assert_matrix(Fc.cr_gradient_operator(b), Fc.cr_gradient_operator(a), Pf3, Pe, "G_cr")
    assert_matrix(Fc.cr_rotated_gradient_operator(b), Fc.cr_rotated_gradient_operator(a), Pf3,
                  Pe, "JG_cr")
    assert_matrix(Fc.rotation_operator(b), Fc.rotation_operator(a), Pf3, Pf3, "J")
    assert_matrix(Fc.averaging_operator(b), Fc.averaging_operator(a), Pe, Pv, "A")
    assert_matrix(Fc.divergence_edge(b), Fc.divergence_edge(a), Pe, Pf3, "div_e")
    assert_matrix(Fc.curl_edge(b), Fc.curl_edge(a), Pe, Pf3, "curl_e")
    assert_matrix(Fc.divergence_vertex(b), Fc.divergence_vertex(a), Pv, Pf3, "div_v")
    assert_matrix(Fc.curl_vertex(b), Fc.curl_vertex(a), Pv, Pf3, "curl_v")
    assert_matrix(Fc.cr_laplacian(b), Fc.cr_laplacian(a), Pe, Pe, "L_cr")
    assert_matrix(Fc.cr_mass_matrix(b), Fc.cr_mass_matrix(a), Pe, Pe, "M_cr")
    assert_matrix(Fc.face_mass(b), Fc.face_mass(a), Pf3, Pf3, "face mass")
    assert_close(Fc.edge_areas(b), Fc.edge_areas(a)[r.pe], MACHINE, "edge areas")
    assert_close(Fc.vertex_areas(b), Fc.vertex_areas(a)[r.pv], MACHINE, "vertex areas")


@pytest.mark.parametrize("name", ALL)
def test_face_frame_operators(name):
    """Operators on frame coordinates (2 nF layout) agree after the change of frame, which is
    read from the package's own frame basis ``B`` (world = B · frame)."""
    r = case(name)
    Pf3 = r.perm("face3")
    Ba, Bb = Fc.frame_basis(r.a), Fc.frame_basis(r.b)
    Q = (Bb.T @ Pf3 @ Ba).tocsr()  # frame_new = Q frame_old (orthogonal, block diagonal)
    assert_close((Q @ Q.T), sps.identity(Q.shape[0]), MACHINE, "frame change orthogonal")
    assert_matrix(Fc.frame_mass(r.b), Fc.frame_mass(r.a), Q, Q, "frame mass")
    for bc in ([None] if r.a.n_boundary_loops == 0 else ["tangential", "normal"]):
        assert_matrix(Fc.de_rham_laplacian(r.b, bc), Fc.de_rham_laplacian(r.a, bc), Q, Q,
                      f"de Rham Laplacian ({bc})")


def _face_field(r, seed=0):
    """A smooth-ish tangent world field on the old mesh and its copy on the new one."""
    rng = np.random.default_rng(seed)
    C = np.asarray(r.a.V)[np.asarray(r.a.F)].mean(axis=1)
    u = np.stack([np.sin(2 * C[:, 1]) + C[:, 2], np.cos(C[:, 0]) - C[:, 2] ** 2,
                  C[:, 0] * C[:, 1]], axis=1) + 0.3 * rng.standard_normal(C.shape)
    u = Fc.tangent_projection(r.a, u)
    return u, u[r.pf]


@pytest.mark.parametrize("name", ALL)
def test_face_hodge_decomposition(name):
    r = case(name)
    u, u2 = _face_field(r)
    bcs = [None] if r.a.n_boundary_loops == 0 else ["tangential", "normal"]
    for bc in bcs:
        ha = Fc.hodge_decomposition(r.a, u, boundary=bc)
        hb = Fc.hodge_decomposition(r.b, u2, boundary=bc)
        for part in ("gradient", "rotated_gradient", "harmonic"):
            assert_close(getattr(hb, part), getattr(ha, part)[r.pf], 1e-9, f"{bc} {part}",
                         scale=np.abs(u).max())
        assert_close(hb.f, ha.f[r.pv], 1e-9, f"{bc} potential f")
        assert_close(hb.g, ha.g[r.pe], 1e-9, f"{bc} CR potential g")
        # the harmonic space itself (L2 projector on the world layout)
        Ha = Fc.harmonic_basis(r.a, bc)
        Hb = Fc.harmonic_basis(r.b, bc)
        assert len(Ha) == len(Hb) == Fc.harmonic_dimension(r.a, bc)
        if len(Ha):
            w = np.repeat(np.asarray(r.a.face_areas), 3)
            Pa = projector(Ha.reshape(len(Ha), -1).T, w)
            Pb = projector(Hb.reshape(len(Hb), -1).T, np.repeat(np.asarray(r.b.face_areas), 3))
            Pf3 = r.perm("face3").toarray()
            assert_close(Pb, Pf3 @ Pa @ Pf3.T, 1e-8, f"{bc} harmonic projector")


def _dual_edge_map(r):
    """(pd, sd): new dual edge d' is old dual edge pd[d'], reversed (left/right faces swapped)
    where sd[d'] = −1, i.e. where the canonical direction of its primal edge flipped."""
    ia, ib = Fc.interior_edges(r.a), Fc.interior_edges(r.b)
    pos = np.full(r.a.n_edges, -1, np.int64)
    pos[ia] = np.arange(len(ia))
    pd = pos[r.pe[ib]]
    assert (pd >= 0).all()
    return pd, r.se[ib]


@pytest.mark.parametrize("name", ALL)
def test_face_connection_and_holonomy(name):
    r = case(name)
    pd, sd = _dual_edge_map(r)
    ia, ib = Fc.interior_edges(r.a), Fc.interior_edges(r.b)
    ef_a = np.asarray(r.a.edge_faces)[ia]
    ef_b = np.asarray(r.b.edge_faces)[ib]
    assert np.array_equal(r.pf[ef_b], np.where(sd[:, None] > 0, ef_a[pd], ef_a[pd][:, ::-1]))
    # Levi-Civita transport of world vectors L → R, read as world vectors in the target face
    u, u2 = _face_field(r, 1)
    fwd, bwd = Fc.transport(r.a, u), Fc.transport(r.a, u, reverse=True)
    za = np.where(sd > 0, fwd[pd], bwd[pd])
    fr_a = np.asarray(r.a.face_frames)[r.pf[ef_b[:, 1]]]
    wa = za.real[:, None] * fr_a[:, 0] + za.imag[:, None] * fr_a[:, 1]
    zb = Fc.transport(r.b, u2)
    fr_b = np.asarray(r.b.face_frames)[ef_b[:, 1]]
    wb = zb.real[:, None] * fr_b[:, 0] + zb.imag[:, None] * fr_b[:, 1]
    assert_close(wb, wa, 1e-12, "Levi-Civita transport (world)")
    # holonomy around each interior vertex (an angle, frame-free; raw sums agree mod 2π)
    ha, hb = Fc.vertex_holonomy(r.a)[r.pv], Fc.vertex_holonomy(r.b)
    fin = np.isfinite(ha)
    assert np.array_equal(np.isfinite(hb), fin)
    assert np.abs(Fc.wrap_angle(hb[fin] - ha[fin])).max(initial=0.0) <= 1e-12
    # tree–cotree generators: a numbering-dependent choice; only their count is invariant,
    # and the holonomy of the Levi-Civita connection around them is the same lattice mod 2π
    # (checked through the trivial connection below)
    ga, gb = Fc.dual_generators(r.a), Fc.dual_generators(r.b)
    assert ga.cycles.shape[1] == gb.cycles.shape[1] == (
        2 * r.a.genus + max(r.a.n_boundary_loops - 1, 0))


def _rosy_weights(mesh):
    """The DEC weights |e|/|e*| where they exist (locally Delaunay), else uniform weights."""
    ef = np.asarray(mesh.edge_faces)
    inner = (ef >= 0).all(axis=1)
    cot = np.asarray(mesh.cotangents)
    w = np.zeros(mesh.n_edges)
    np.add.at(w, np.asarray(mesh.face_edges).ravel(), cot.ravel())
    return "circumcentric" if (w[inner] > 0).all() else "uniform"


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_face_smoothest_rosy(name, n):
    r = case(name)
    Pf = r.perm("face")
    g = r.face_gauge()
    Gn = sps.diags(g ** n)
    wt = _rosy_weights(r.a)
    Aa, Ab = Fc.nfield_energy(r.a, n, weights=wt), Fc.nfield_energy(r.b, n, weights=wt)
    assert_close(Ab, Gn @ Pf @ Aa @ Pf.T @ Gn.conj().T, MACHINE, f"n={n} energy matrix")
    fa, la = Fc.smoothest_field(r.a, n, weights=wt)
    fb, lb = Fc.smoothest_field(r.b, n, weights=wt)
    assert abs(lb - la) <= 1e-9 * abs(la) + 1e-12, (la, lb)
    # the field up to a global rotation (of the n-field: a phase of its power)
    wa = Fc.to_power(r.a, fa, n)[r.pf] * g ** n
    wb = Fc.to_power(r.b, fb, n)
    ph = np.vdot(wa, wb)
    ph /= abs(ph)
    sp = Fc.nfield_spectrum(r.a, n, 2, weights=wt)
    assert abs(sp[0] - la) <= 1e-9 * abs(la) + 1e-12
    if sp[1] - sp[0] > 1e-3 * sp[1]:  # a simple eigenvalue: unique up to the phase
        assert_close(wb, ph * wa, 1e-6, f"n={n} smoothest field")
        ia = Fc.singularity_index(r.a, fa, n)[r.pv]
        ib = Fc.singularity_index(r.b, fb, n)
        assert np.array_equal(ia, ib)


def _face_singularities(r, n):
    """Basic indices on well-spread interior vertices of the original mesh (Σ = χ if closed)."""
    a = r.a
    chi = a.euler_characteristic
    ks = [int(np.sign(chi))] * abs(n * chi) if a.n_boundary_loops == 0 and chi else [1, -1]
    chosen = spread_vertices(a, len(ks))  # farthest-point sampling among interior vertices
    return {v: Fraction(k, n) for v, k in zip(chosen, ks)}


@pytest.mark.parametrize("name, n", [
    ("sphere", 1), ("sphere", 4), ("disk", 1), ("disk", 4), ("annulus", 1), ("annulus", 4),
    ("knight", 1), ("torus", 1), ("torus", 4), ("genus2", 1), ("genus2", 4)])
def test_face_trivial_connection(name, n):
    r = case(name)
    a, b = r.a, r.b
    sing = _face_singularities(r, n)
    sing_b = {int(r.ivx[v]): k for v, k in sing.items()}
    ta = Fc.trivial_connection_solve(a, sing, n, check=False)
    tb = Fc.trivial_connection_solve(b, sing_b, n, check=False)
    # the adjustment lives on dual edges: map it, with the sign of the dual orientation
    pd, sd = _dual_edge_map(r)
    assert_close(tb.adjustment, sd * ta.adjustment[pd], 1e-9, f"n={n} adjustment φ")
    assert abs(tb.max_n_phi - ta.max_n_phi) <= 1e-9
    if ta.max_n_phi >= np.pi:  # the indices cannot be exact on this mesh: nothing more to say
        return
    # the field: the same up to one global rotation (the root face is a numbering choice)
    za = Fc.to_power(a, ta.field, n)[r.pf] * r.face_gauge() ** n
    zb = Fc.to_power(b, tb.field, n)
    ph = np.vdot(za, zb)
    ph /= abs(ph)
    assert_close(zb, ph * za, 1e-9, f"n={n} trivial-connection field")
    assert np.array_equal(Fc.singularity_index(b, tb.field, n),
                          Fc.singularity_index(a, ta.field, n)[r.pv])


# =============================================================================================
# edge (DEC)
# =============================================================================================

@pytest.mark.parametrize("name", ALL)
def test_edge_dec_operators(name):
    r = case(name)
    Pv, Pf, Pq = r.perm("vertex"), r.perm("face"), r.perm("form")
    a, b = r.a, r.b
    assert_matrix(E.d0(b), E.d0(a), Pq, Pv, "d0")
    assert_matrix(E.d1(b), E.d1(a), Pf, Pq, "d1")
    for kind in E.STAR_KINDS:
        assert_matrix(E.star0(b, kind), E.star0(a, kind), Pv, Pv, f"star0 {kind}")
        assert_matrix(E.star1(b, kind), E.star1(a, kind), Pq, Pq, f"star1 {kind}")
        assert_matrix(E.star2(b, kind), E.star2(a, kind), Pf, Pf, f"star2 {kind}")
        for bc in E.BOUNDARY_CONDITIONS:
            try:
                Ma = E.hodge_laplacian_1(a, kind, bc)
            except E.IndefiniteHodgeStarError as exc:  # the star is not invertible: same on b
                with pytest.raises(E.IndefiniteHodgeStarError) as exc_b:
                    E.hodge_laplacian_1(b, kind, bc)
                assert str(exc_b.value).split(" (")[0] == str(exc).split(" (")[0]
                continue
            assert_matrix(E.hodge_laplacian_1(b, kind, bc), Ma, Pq, Pq, f"M {kind} {bc}")
            Da, ra = E.integrated_codifferential(a, kind, bc)
            Db, rb = E.integrated_codifferential(b, kind, bc)
            assert_matrix(Db, Da, Pv, Pq, f"D {kind} {bc}")
            assert np.array_equal(rb, ra[r.pv]), f"codifferential row mask {kind} {bc}"
        try:
            d1a = E.delta1(a, kind)
        except E.IndefiniteHodgeStarError:
            with pytest.raises(E.IndefiniteHodgeStarError):
                E.delta1(b, kind)
            continue
        assert_matrix(E.delta1(b, kind), d1a, Pv, Pq, f"delta1 {kind}")
        try:
            d2a = E.delta2(a, kind)
        except E.IndefiniteHodgeStarError:
            with pytest.raises(E.IndefiniteHodgeStarError):
                E.delta2(b, kind)
            continue
        assert_matrix(E.delta2(b, kind), d2a, Pq, Pf, f"delta2 {kind}")
    assert_matrix(E.boundary_flux(b), E.boundary_flux(a), Pv, Pq, "boundary flux Φ")
    assert_matrix(E.whitney_mass_matrix(b), E.whitney_mass_matrix(a), Pq, Pq, "Whitney mass")


def _one_form(r, seed=0):
    rng = np.random.default_rng(seed)
    c = rng.standard_normal(r.a.n_edges) * np.asarray(r.a.edge_lengths)
    return c, r.form(c)


@pytest.mark.parametrize("name", ALL)
def test_edge_hodge_and_harmonic(name):
    r = case(name)
    c, c2 = _one_form(r)
    bcs = ["tangential"] if r.a.n_boundary_loops == 0 else ["tangential", "normal"]
    for bc in bcs:
        for kind in ("circumcentric", "barycentric"):
            try:
                ha = E.hodge_decomposition(r.a, c, bc, kind)
            except E.IndefiniteHodgeStarError:
                continue
            hb = E.hodge_decomposition(r.b, c2, bc, kind)
            for part in ("exact", "coexact", "harmonic", "boundary_part"):
                assert_close(getattr(hb, part), r.form(getattr(ha, part)), 1e-9,
                             f"{bc} {kind} {part}", scale=np.abs(c).max())
            k = E.harmonic_dimension(r.a, bc)
            assert E.harmonic_dimension(r.b, bc) == k
            Ha = E.harmonic_basis(r.a, bc, kind)
            Hb = E.harmonic_basis(r.b, bc, kind)
            assert Ha.shape[1] == Hb.shape[1] == k
            if k:
                s1a = E.star1(r.a, kind).diagonal()
                Pa = projector(Ha, s1a)
                Pb = projector(Hb, E.star1(r.b, kind).diagonal())
                Pq = r.perm("form").toarray()
                assert_close(Pb, Pq @ Pa @ Pq.T, 1e-9, f"{bc} {kind} harmonic projector")
                # tree–cotree cohomology generators are a numbering-dependent choice; both
                # sets must represent the whole cohomology: their harmonic parts span it
                Za, Zb = E.cohomology_generators(r.a, bc), E.cohomology_generators(r.b, bc)
                for Z in (Zb, Pq @ Za):
                    sv = np.linalg.svd(Pb @ Z, compute_uv=False)
                    assert len(sv) == k and sv.min() > 1e-6 * sv.max()


@pytest.mark.parametrize("name", ALL)
def test_de_rham_and_whitney(name):
    r = case(name)
    a, b = r.a, r.b
    field = lambda X: np.stack([np.sin(X[:, 1]) + X[:, 2], X[:, 0] * X[:, 2],  # noqa: E731
                                np.cos(X[:, 0] + X[:, 1])], axis=1)
    for pts in (1, 3):  # Gauss–Legendre points per edge
        assert_close(E.de_rham(b, field, 1, pts), r.form(E.de_rham(a, field, 1, pts)), 1e-12,
                     f"de Rham 1-form ({pts} pts)")
    scal = lambda X: np.sin(X[:, 0]) * X[:, 1] + X[:, 2]  # noqa: E731
    assert_close(E.de_rham(b, scal, 0), E.de_rham(a, scal, 0)[r.pv], 1e-14, "de Rham 0-form")
    assert_close(E.de_rham(b, scal, 2, 4), E.de_rham(a, scal, 2, 4)[r.pf], 1e-12,
                 "de Rham 2-form")
    # Whitney interpolation at the same points of the surface: the new face f' is the old face
    # pf[f'] with its corners rotated: new corner k is old corner cperm[k]
    rng = np.random.default_rng(3)
    fb = rng.integers(0, b.n_faces, 64)
    lam = rng.dirichlet(np.ones(3), 64)
    c, c2 = _one_form(r, 4)
    wa = E.whitney(a, c, r.pf[fb], lam)
    wb = E.whitney(b, c2, fb, lam[:, r.cperm])
    assert_close(wb, wa, 1e-12, "Whitney 1-form")
    s0 = np.random.default_rng(5).standard_normal(a.n_vertices)
    assert_close(E.whitney(b, s0[r.pv], fb, lam[:, r.cperm], degree=0),
                 E.whitney(a, s0, r.pf[fb], lam, degree=0), 1e-12, "Whitney 0-form")


# -- design -----------------------------------------------------------------------------------

def _design_pair(r, bc, beta=None, kind="circumcentric", cons="vector", s=True, rr=True):
    a, b = r.a, r.b
    rng = np.random.default_rng(11)
    sa = rng.standard_normal(a.n_vertices) if s else None
    ra_ = rng.standard_normal(a.n_faces) * np.asarray(a.face_areas) if rr else None
    faces = rng.choice(a.n_faces, 3, replace=False)
    Ca = Cb = None
    if cons == "vector":
        U = rng.standard_normal((3, 3))  # world vectors, projected by vector_constraints
        Ca = E.vector_constraints(a, faces, U)
        Cb = E.vector_constraints(b, r.ifc[faces], U)
    elif cons == "edge":
        es = rng.choice(a.n_edges, 6, replace=False)
        vals = rng.standard_normal(6)
        Ca = E.edge_constraints(a, es, vals)
        Cb = E.edge_constraints(b, r.ied[es], r.se[r.ied[es]] * vals)
    elif cons == "stroke":
        path = E.face_path(a, int(faces[0]), int(faces[1]))
        Ca = E.stroke_constraints(a, path)
        Cb = E.stroke_constraints(b, r.ifc[path])
    if kind == "circumcentric" and (E.star0(a).diagonal() <= 0).any():
        kind = "barycentric"  # the circumcentric ⋆0 of this mesh is indefinite
    kw = dict(boundary=bc, kind=kind)
    if beta is not None:
        kw["beta"] = beta
    da = E.design(a, sa, ra_, Ca, **kw)
    db = E.design(b, None if sa is None else sa[r.pv], None if ra_ is None else ra_[r.pf],
                  Cb, **kw)
    return da, db


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("cons", ["vector", "edge", "stroke"])
def test_edge_design_constraints(name, cons):
    r = case(name)
    bcs = ["tangential"] if r.a.n_boundary_loops == 0 else ["tangential", "normal", "free"]
    for bc in bcs:
        try:
            da, db = _design_pair(r, bc, cons=cons)
        except (E.SingularDesignError, E.FreeNullSpaceError):
            # uniqueness is a property of the surface and the constraints, not the numbering
            with pytest.raises((E.SingularDesignError, E.FreeNullSpaceError)):
                _design_pair(r, bc, cons=cons, s=True)
            continue
        assert_close(db.c, r.form(da.c), 1e-9, f"design {bc} {cons}")


@pytest.mark.parametrize("name", WITH_BOUNDARY)
@pytest.mark.parametrize("beta", [0.0, 0.3, np.pi / 2])
def test_edge_design_fixed_angle(name, beta):
    r = case(name)
    da, db = _design_pair(r, "angle", beta=beta)
    assert_close(db.c, r.form(da.c), 1e-9, f"angle β={beta}")
    # per-edge β given on the original boundary edges follows the edges
    be_a, be_b = E.boundary_edges(r.a), E.boundary_edges(r.b)
    pos = np.empty(r.a.n_edges, np.int64)
    pos[be_a] = np.arange(len(be_a))
    beta_a = 0.3 + 0.2 * np.sin(np.arange(len(be_a)))
    beta_b = beta_a[pos[r.pe[be_b]]]
    rng = np.random.default_rng(11)
    sa = rng.standard_normal(r.a.n_vertices)
    faces = rng.choice(r.a.n_faces, 3, replace=False)
    U = rng.standard_normal((3, 3))
    ca = E.design(r.a, sa, None, E.vector_constraints(r.a, faces, U), "angle", beta_a).c
    cb = E.design(r.b, sa[r.pv], None, E.vector_constraints(r.b, r.ifc[faces], U), "angle",
                  beta_b).c
    assert_close(cb, r.form(ca), 1e-9, "per-edge β")
    # the frames themselves
    _, fa, ta, na = E.boundary_edge_frames(r.a)
    _, fb_, tb, nb = E.boundary_edge_frames(r.b)
    k = pos[r.pe[be_b]]
    assert np.array_equal(r.pf[fb_], fa[k])
    assert_close(tb, ta[k], 1e-15, "boundary t")
    assert_close(nb, na[k], 1e-15, "boundary n_out")


@pytest.mark.parametrize("name", WITH_BOUNDARY)
def test_fisher_free_laplacian_kernel(name):
    """``fisher_free`` is a Laplacian only (not a design boundary): its kernel is numbering
    independent as a subspace."""
    r = case(name)
    Ma = E.hodge_laplacian_1(r.a, "barycentric", "fisher_free").toarray()
    Mb = E.hodge_laplacian_1(r.b, "barycentric", "fisher_free").toarray()
    wa, Va = np.linalg.eigh(Ma)
    wb, Vb = np.linalg.eigh(Mb)
    assert_close(wb, wa, 1e-10, "fisher_free spectrum")
    tol = 1e-10 * wa.max()
    Pq = r.perm("form").toarray()
    Na, Nb = Va[:, wa < tol], Vb[:, wb < tol]
    assert Na.shape[1] == Nb.shape[1] > 0
    assert_close(Nb @ Nb.T, Pq @ Na @ Na.T @ Pq.T, 1e-8, "fisher_free kernel")


# =============================================================================================
# vertex
# =============================================================================================

@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_vertex_operators(name, n):
    r = case(name)
    Pv = r.perm("vertex")
    G = sps.diags(r.vertex_gauge() ** n) @ Pv
    for lumped in (False, True):
        assert_close(Vx.mass_matrix(r.b, n, lumped=lumped),
                     G @ Vx.mass_matrix(r.a, n, lumped=lumped) @ G.conj().T, 1e-12,
                     f"n={n} mass lumped={lumped}")
    assert_close(Vx.connection_laplacian(r.b, n),
                 G @ Vx.connection_laplacian(r.a, n) @ G.conj().T, 1e-12,
                 f"n={n} connection Laplacian")


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 2, 4])
def test_vertex_smoothest_field(name, n):
    r = case(name)
    X, w = Vx.smoothest_field(r.a, n, k=2, return_all=True)
    ub, lb = Vx.smoothest_field(r.b, n)
    assert abs(lb - w[0]) <= 1e-9 * abs(w[0]) + 1e-12
    if w[1] - w[0] > 1e-3 * w[1]:  # nondegenerate: unique up to a global phase
        ua = X[:, 0][r.pv] * r.vertex_gauge() ** n
        ph = np.vdot(ua, ub)
        ph /= abs(ph)
        assert_close(ub, ph * ua, 1e-6, f"n={n} smoothest vertex field")
        assert np.array_equal(Vx.singularity_index(r.b, ub, n),
                              Vx.singularity_index(r.a, X[:, 0], n)[r.pf])


def _vertex_singularities(r, n, oriented):
    """Basic singularities (index ±1/n) on well-spread faces of the *original* mesh: |nχ| of
    sign χ on a closed mesh (Poincaré–Hopf), a ±1/n pair otherwise; with ``oriented`` each
    orientable one gets an angle (radians, old face frame)."""
    a = r.a
    chi = a.euler_characteristic
    if a.n_boundary_loops == 0 and chi != 0:
        ks = [int(np.sign(chi))] * abs(n * chi)
    else:
        ks = [1, -1]
    faces = spread_faces(a, len(ks), seed=3)
    sing = {}
    for i, (f, k) in enumerate(zip(faces, ks)):
        q = Fraction(k, n)
        orientable = not (q == 1 and n == 1)
        sing[f] = (q, 0.2 + 0.15 * i) if oriented and orientable and i < 2 else q
    return sing


def _map_vertex_singularities(r, sing):
    """Faces old → new; orientation angles (face frame) turned by the frame change."""
    g = np.angle(r.face_gauge())  # z_new = e^{ig} z_old: angles in the new frame = old + g
    out = {}
    for f, x in sing.items():
        fn = int(r.ifc[f])
        out[fn] = (x[0], x[1] + g[fn]) if isinstance(x, tuple) else x
    return out


def _vertex_design_pair(r, n, oriented):
    sing = _vertex_singularities(r, n, oriented)
    sing_b = _map_vertex_singularities(r, sing)
    try:
        ua = Vx.design(r.a, n, singularities=sing)
    except Vx.UnrepresentableSingularityError as exc:
        # too coarse for these indices: the refusal must not depend on the numbering either
        with pytest.raises(Vx.UnrepresentableSingularityError) as exc_b:
            Vx.design(r.b, n, singularities=sing_b)
        assert len(exc_b.value.edges) == len(exc.edges)
        return None
    ub = Vx.design(r.b, n, singularities=sing_b)
    return sing, sing_b, ua, ub


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_design_singularities(name, n):
    r = case(name)
    out = _vertex_design_pair(r, n, False)
    if out is None:
        return
    sing, sing_b, ua, ub = out
    za = ua[r.pv] * r.vertex_gauge() ** n
    # the phase is free (fixed at vertex 0, a documented choice): compare up to it
    ph = np.vdot(za, ub)
    ph /= abs(ph)
    assert_close(ub, ph * za, 1e-8, f"n={n} design")
    assert np.array_equal(Vx.singularity_index(r.b, ub, n),
                          Vx.singularity_index(r.a, ua, n)[r.pf])
    ta = Vx.trivial_connection(r.a, sing, n)
    tb = Vx.trivial_connection(r.b, sing_b, n)
    assert_close(tb.xi, r.form(ta.xi), 1e-9, f"n={n} ξ")


@pytest.mark.parametrize("name, n", [
    ("disk", 1), ("disk", 4), ("annulus", 1), ("annulus", 4),
    ("torus", 1), ("sphere", 4),
])
def test_vertex_design_oriented(name, n):
    """Oriented singularities: the requested angle is given in the old face frame and moved
    to the new one by the frame change, so the two designs must be the same field (no free
    phase is left). With the corner-0 anchoring of the basis the curved cases differed by
    2.9e-2 (torus, n = 1) and 1.9e-2 (icosphere, n = 4); the other curved meshes here cannot represent the
    requested singularities at all (checked to be refused on both numberings in
    test_vertex_design_singularities' helper)."""
    r = case(name)
    out = _vertex_design_pair(r, n, True)
    assert out is not None, "pick singularities this mesh can represent"
    sing, _, ua, ub = out
    assert any(isinstance(x, tuple) for x in sing.values())
    za = ua[r.pv] * r.vertex_gauge() ** n
    assert_close(ub, za, 1e-8, f"n={n} oriented design")


@pytest.mark.parametrize("name", [
    "disk", "annulus", "sphere", "torus", "genus2", "knight"])
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_basis_in_face_frame(name, n):
    """The root cause of the former oriented-design failures: the same vertex field interpolated at
    the same surface points (corners rotated: barycentric (x, y, z) → (y, z, x)) and read in
    the two face frames (changed by the package's own frame rotation)."""
    from refimpl.vertex import basis as Bs
    r = case(name)
    z = np.exp(1j * np.random.default_rng(0).uniform(0, 2 * np.pi, r.a.n_vertices))
    zb = z[r.pv] * r.vertex_gauge() ** n
    fb = np.arange(r.b.n_faces)
    lam = np.tile([0.6, 0.3, 0.1], (len(fb), 1))
    va = Bs.evaluate(r.a, z, n, r.pf[fb], lam) * r.face_gauge() ** n
    vb = Bs.evaluate(r.b, zb, n, fb, lam[:, r.cperm])
    assert_close(vb, va, 1e-10, f"n={n} Ψ-interpolated field")


def _vertex_strokes(r):
    a = r.a
    # a stroke: a shortest vertex path between two far vertices, its first half
    t = int(np.argmax(np.linalg.norm(np.asarray(a.V) - a.V[0], axis=1)))
    path = Vx.vertex_path(a, 0, t)
    path = np.array(path[: max(3, len(path) // 2)])
    return [path]


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_design_strokes(name, n):
    r = case(name)
    strokes = _vertex_strokes(r)
    strokes_b = [r.ivx[s] for s in strokes]
    ua = Vx.design(r.a, n, strokes)
    ub = Vx.design(r.b, n, strokes_b)
    za = ua[r.pv] * r.vertex_gauge() ** n
    assert_close(ub, za, 1e-8, f"n={n} stroke design")
    assert_close(Vx.stroke_alignment_error(r.b, ub, n, strokes_b),
                 Vx.stroke_alignment_error(r.a, ua, n, strokes), 1e-8, "alignment error")


@pytest.mark.parametrize("name", ["sphere", "torus", "disk"])
def test_vertex_eigen_design(name):
    r = case(name)
    n = 1
    strokes = _vertex_strokes(r)
    strokes_b = [r.ivx[s] for s in strokes]
    ua = Vx.eigen_design(r.a, n, strokes)
    ub = Vx.eigen_design(r.b, n, strokes_b)
    za = ua[r.pv] * r.vertex_gauge() ** n
    assert_close(ub, za, 1e-7, "eigen design (strokes)")


def _eigen_pair(r, name):
    n = 4 if name == "sphere" else 1
    q = Fraction(1, 4) if n == 4 else Fraction(-1)
    sing = {f: (q, 0.4) for f in spread_faces(r.a, 1, seed=5)}
    sing_b = _map_vertex_singularities(r, sing)
    ia, ib = {}, {}
    ua = Vx.eigen_design(r.a, n, singularities=sing, info=ia)
    ub = Vx.eigen_design(r.b, n, singularities=sing_b, info=ib)
    return n, ua, ub, ia["lambda"], ib["lambda"]


@pytest.mark.parametrize("name", ["disk", "annulus", "torus", "sphere"])
def test_vertex_eigen_design_singularities(name):
    """Soft oriented singularities (§4.3): the same eigenvalue and, up to one global phase,
    the same field. On the flat disk and annulus the reward vanishes on the constant fields,
    λ = 0 is (numerically) double and the returned phase is the eigensolver's: measured, the
    requested orientation 0.4 is not realized there (0.075 on the disk), so only the span is
    numbering-free (reported)."""
    r = case(name)
    n, ua, ub, la, lb = _eigen_pair(r, name)
    assert abs(la - lb) <= 1e-9 * max(abs(la), 1.0)
    za = ua[r.pv] * r.vertex_gauge() ** n
    ph = np.vdot(za, ub)
    ph /= abs(ph)
    assert_close(ub, ph * za, 1e-9, "eigen design up to phase")


@pytest.mark.parametrize("name", ["torus", "sphere"])
def test_vertex_eigen_design_orientation_exact(name):
    """The requested orientation is realized identically on both numberings. With the
    corner-0 anchoring each numbering read the face frame its own way, and the fields
    differed by that offset (global phase −0.0089 rad on the torus, −0.061 on the sphere
    with n = 4)."""
    r = case(name)
    n, ua, ub, _, _ = _eigen_pair(r, name)
    assert_close(ub, ua[r.pv] * r.vertex_gauge() ** n, 1e-8, "eigen design, exact")


def _folded_fans(mesh):
    """(nV,) bool: vertices whose one-ring, projected onto the plane of ``vertex_frames``,
    is not star-shaped (some CCW step between consecutive neighbours is not in (0, π), or the
    steps do not add up to one turn) — computed here from positions only."""
    V = np.asarray(mesh.V)
    ro = np.asarray(mesh.one_ring_offsets)
    rv = np.asarray(mesh.one_ring_vertices)
    cnt = np.diff(ro)
    own = np.repeat(np.arange(mesh.n_vertices), cnt)
    nrm = np.asarray(mesh.vertex_normals)[own]
    d = V[rv] - V[own]
    d -= np.einsum("ij,ij->i", d, nrm)[:, None] * nrm
    nxt = np.arange(len(rv)) + 1
    last = ro[1:] - 1
    nxt[last] = ro[:-1]  # closing step back to the first neighbour (interior fans)
    step = np.arctan2(np.einsum("ij,ij->i", np.cross(d, d[nxt]), nrm),
                      np.einsum("ij,ij->i", d, d[nxt]))
    bnd = np.asarray(mesh.is_boundary_vertex)
    backwards = (step <= 0) & ~bnd[own]  # boundary fans start at the boundary in any numbering
    turn = np.bincount(own, weights=np.mod(step, 2 * np.pi), minlength=mesh.n_vertices)
    return (np.bincount(own, weights=backwards, minlength=mesh.n_vertices) > 0) | \
        (~bnd & (np.abs(turn - 2 * np.pi) > 1e-9))


@pytest.mark.parametrize("name", ALL)
def test_vertex_to_world(name):
    """vertex_to_world maps rescaled angles piecewise linearly onto the projected one-ring,
    which its docstring restricts to star-shaped projected fans. There the world vector does not
    depend on where the ring starts; on a folded fan (13 of 502 vertices on decimated-knight)
    it may (measured: 7 of the 13 disagree, up to |Δw| = 2|w|, i.e. reversed), a documented
    limitation and not a numbering bug: the disagreement must stay there."""
    r = case(name)
    z = 0.5 + np.random.default_rng(0).random(r.a.n_vertices)
    z = z * np.exp(1j * np.random.default_rng(1).uniform(0, 2 * np.pi, r.a.n_vertices))
    wa = Vx.vertex_to_world(r.a, z)[r.pv]
    wb = Vx.vertex_to_world(r.b, z[r.pv] * r.vertex_gauge())
    err = np.linalg.norm(wb - wa, axis=1) / np.abs(z[r.pv])
    folded = _folded_fans(r.b)
    assert err[~folded].max(initial=0.0) <= 1e-10
    assert np.array_equal(_folded_fans(r.a)[r.pv], folded)
    if name == "knight":
        assert folded.sum() > 0
    # and back: world_to_vertex inverts it on the same vertices
    zb = Vx.world_to_vertex(r.b, wb)
    assert np.abs(zb - z[r.pv] * r.vertex_gauge())[~folded].max() <= 1e-10


@pytest.mark.parametrize("which, norm", [("torus", "l2"), ("annulus-delaunay", "circumcentric"),
                                         ("annulus-delaunay", "l2")])
def test_face_trivial_connection_is_least_norm(which, norm):
    """The generator targets are the least-norm choice among all lattice points: brute force
    over 7^k targets (k = 2 on the torus, 1 on the annulus), each a least-norm solve of the
    full linear constraint system written here from the constraint rows, in the ℓ2 norm or
    the DEC norm Σ φ²/w_e (the generated annulus is locally Delaunay, so w_e exists)."""
    import itertools
    r = case("torus") if which == "torus" else relabel(families.annulus(0.5, 1.0, 4))
    m, n = r.a, 1
    sing = _face_singularities(r, n)
    tc = Fc.trivial_connection_solve(m, sing, n, norm=norm, check=False)
    C = Fc.vertex_incidence(m).toarray()
    interior = ~np.asarray(m.is_boundary_vertex)
    keep = interior.copy()
    if m.n_boundary_loops == 0:
        keep[0] = False  # one redundant row on a closed mesh
    kn = np.zeros(m.n_vertices)
    for v, k in sing.items():
        kn[v] = float(k)
    b_v = (2 * np.pi * kn - np.asarray(m.angle_defects))[keep]
    Z = Fc.dual_generators(m).cycles.toarray()
    base = -Z.T @ Fc.levi_civita_connection(m)
    A = np.vstack([C[keep], Z.T])
    w = Fc.dual_edge_weights(m) if norm == "circumcentric" else np.ones(A.shape[1])
    sq = np.sqrt(w)  # φ = sq ψ turns Σ φ²/w into |ψ|²
    best = np.inf
    # targets base + 2πj/n within 3 lattice steps of a zero generator adjustment (the sum of
    # wrapped ρ around a loop can be many turns: 10π on this annulus)
    j0 = np.rint(-base / (2 * np.pi / n))
    for j in itertools.product(range(-3, 4), repeat=Z.shape[1]):
        rhs = np.concatenate([b_v, base + 2 * np.pi / n * (j0 + np.array(j))])
        phi = sq * np.linalg.lstsq(A * sq[None, :], rhs, rcond=None)[0]
        assert np.abs(A @ phi - rhs).max() < 1e-9
        best = min(best, float(phi @ (phi / w)))
    got = float(tc.adjustment @ (tc.adjustment / w))
    assert abs(got - best) <= 1e-9 * best
    # and the same adjustment on the relabelled copy
    sing_b = {int(r.ivx[v]): k for v, k in sing.items()}
    tb = Fc.trivial_connection_solve(r.b, sing_b, n, norm=norm, check=False)
    pd, sd = _dual_edge_map(r)
    assert_close(tb.adjustment, sd * tc.adjustment[pd], 1e-9, "adjustment φ")


@pytest.mark.parametrize("name", ALL)
def test_vertex_connection(name):
    """Rescale factors and face curvature are per element; the edge transport ρ_e (canonical
    direction, Eq. 21–22) changes by the frame gauge at its two ends and flips sign with the
    edge direction: ρ' = s ρ + arg g_j' − arg g_i' (mod 2π)."""
    r = case(name)
    assert_close(Vx.rescale_factors(r.b), Vx.rescale_factors(r.a)[r.pv], 1e-14, "r_v")
    assert_close(Vx.face_curvature(r.b), Vx.face_curvature(r.a)[r.pf], 1e-12,
                 "K_t", scale=1.0)
    g = np.angle(r.vertex_gauge())
    Eb = np.asarray(r.b.edges)
    want = r.se * Vx.edge_transport(r.a)[r.pe] + g[Eb[:, 1]] - g[Eb[:, 0]]
    # both sides are sums of up to a valence's worth of rescaled corner angles (≤ 2π each
    # step): a few thousand ulps of 2π on decimated-knight (measured 1.3e-12 rad)
    assert np.abs(Vx.wrap_angle(Vx.edge_transport(r.b) - want)).max() <= 1e-11


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_face_rosy_quantities(name, n):
    """Frame-free quantities of a given face n-field: the polyvector smoothness of its
    polyvector, the boundary winding, the per-vertex indices."""
    r = case(name)
    u, u2 = _face_field(r, 2)
    if _rosy_weights(r.a) == "circumcentric":
        sa = Fc.polyvector_smoothness(r.a, Fc.rosy_to_polyvector(r.a, u, n))
        sb = Fc.polyvector_smoothness(r.b, Fc.rosy_to_polyvector(r.b, u2, n))
        assert abs(sb - sa) <= 1e-12 * sa
    assert abs(Fc.boundary_winding(r.b, u2, n) - Fc.boundary_winding(r.a, u, n)) <= 1e-12
    assert np.array_equal(Fc.singularity_index(r.b, u2, n),
                          Fc.singularity_index(r.a, u, n)[r.pv])


@pytest.mark.parametrize("name", ALL)
def test_vertex_basis_energies_and_connection_jump(name):
    """Quantities of the Ψ field that do not see the face frames: the energies of Eq. 5–6
    (per-face rotations cancel in |∇u|², |∂u|², |∂̄u|²) and the jump measured through the
    simplicial connection (zero: Ψ is continuous)."""
    from refimpl.vertex import basis as Bs
    r = case(name)
    u, _ = Vx.smoothest_field(r.a, 1)
    ub = u[r.pv] * r.vertex_gauge()
    ea, eb = Bs.energies(r.a, u, 1), Bs.energies(r.b, ub, 1)
    # the field is normalized to ∫|u|² = area (O(1) here), so energies are O(1) or zero
    # (flat meshes: parallel fields)
    for key in ("dirichlet", "antiholomorphic", "holomorphic"):
        assert abs(eb[key] - ea[key]) <= 1e-11 * max(abs(ea[key]), 1.0), key
    assert Bs.edge_jump(r.b, ub, 1)["connection"] <= 1e-12
    assert Bs.edge_jump(r.a, u, 1)["connection"] <= 1e-12


@pytest.mark.parametrize("name", [
    "disk", "sphere", "torus", "knight"])
def test_vertex_basis_hinge_jump(name):
    """The world-vector ('hinge') jump of the same field: with the corner-0 anchoring it was
    0.0722 vs 0.0802 on the icosphere, 0.169 vs 0.146 on the torus, 0.659 vs 0.530 on
    decimated-knight (smoothest field), because it turns face-frame values into world
    vectors; with the corner-symmetric transitions both numberings agree."""
    from refimpl.vertex import basis as Bs
    r = case(name)
    u, _ = Vx.smoothest_field(r.a, 1)
    ub = u[r.pv] * r.vertex_gauge()
    ja, jb = Bs.edge_jump(r.a, u, 1)["hinge"], Bs.edge_jump(r.b, ub, 1)["hinge"]
    assert abs(jb - ja) <= 1e-10 * max(ja, 1.0)


@pytest.mark.parametrize("name", ["sphere", "torus", "knight"])
def test_vertex_basis_hinge_jump_vertex_permutation(name):
    """Vertices permuted only (faces and corners kept, so the corner-0 anchoring is the same):
    the canonical edge directions, hence which face is ``edge_faces[e, 0]``, change. The hinge
    jump took the largest *coordinate* of the world difference, which is not invariant under
    the hinge rotation between the two faces (measured on the icosphere before the fix:
    0.0395 vs 0.0406 on a relabelled copy with the same per-sample distances to 6e-15); it
    is now the Euclidean length."""
    from refimpl.vertex import basis as Bs
    a = case(name).a
    u, _ = Vx.smoothest_field(a, 1)
    ja = Bs.edge_jump(a, u, 1)["hinge"]
    assert ja > 1e-3  # curved: a genuine O(K) jump
    # five numberings: the coordinate max changed on at least one of them for each mesh here
    for seed in range(2, 7):
        r = relabel(a, seed=seed, faces=False, corners=False)
        jb = Bs.edge_jump(r.b, u[r.pv] * r.vertex_gauge(), 1)["hinge"]
        assert abs(jb - ja) <= 1e-12 * ja, seed


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_element_integrals(name, n):
    """The phase-stripped element integrals are per face and corner (row 0) or local edge
    (row 1, the half-edge F[k+1] → F[k+2], whose direction the rotation keeps): rotating the
    corners permutes them, nothing else."""
    r = case(name)
    for kind in ("mass", "stiffness", "dz", "dzbar"):
        Ya = Vx.element_integrals(r.a, n, kind)
        Yb = Vx.element_integrals(r.b, n, kind)
        assert_close(Yb, Ya[r.pf][:, :, r.cperm], 1e-12, f"{kind} n={n}")


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_face_deviation_angles(name, n):
    """δ_e of a given field (n × the turn between neighbouring faces relative to the transport)
    is an angle per dual edge: it follows the dual-edge map and flips with its direction."""
    r = case(name)
    u, u2 = _face_field(r, 3)
    pd, sd = _dual_edge_map(r)
    da, db = Fc.deviation_angles(r.a, u, n), Fc.deviation_angles(r.b, u2, n)
    assert np.abs(Fc.wrap_angle(db - sd * da[pd])).max(initial=0.0) <= 1e-10


@pytest.mark.parametrize("name", ["sphere", "disk", "torus"])
def test_edge_design_resolve(name):
    """Design.resolve (Woodbury update on the stored factor) with constraints added and
    removed, given on the original mesh and mapped."""
    r = case(name)
    da, db = _design_pair(r, "tangential", cons="vector")
    rng = np.random.default_rng(12)
    es = rng.choice(r.a.n_edges, 4, replace=False)
    vals = rng.standard_normal(4)
    add_a = E.edge_constraints(r.a, es, vals)
    add_b = E.edge_constraints(r.b, r.ied[es], r.se[r.ied[es]] * vals)
    assert_close(db.resolve(add=add_b), r.form(da.resolve(add=add_a)), 1e-9, "resolve add")
    faces = rng.choice(r.a.n_faces, 3, replace=False)
    U = rng.standard_normal((3, 3))
    more_a = E.vector_constraints(r.a, faces, U)
    more_b = E.vector_constraints(r.b, r.ifc[faces], U)
    ca = E.design(r.a, None, None, more_a + add_a).resolve(remove=add_a)
    cb = E.design(r.b, None, None, more_b + add_b).resolve(remove=add_b)
    assert_close(cb, r.form(ca), 1e-9, "resolve remove")
