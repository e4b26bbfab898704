# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# ## Non-Delaunay meshes: what is defined, and the intrinsic Delaunay remedy
#
# *(A self-contained section for Part II or the Conclusion; it needs only `refimpl`, the shared
# mesh corpus and the verification package's sphere jitter.)*
#
# The circumcentric quantities of the notes — `⋆1 = (cot α + cot β)/2` (Part II §3.1), the
# signed Voronoi `⋆0`, the face dual-edge weights `|e|/|e*| = 2/(cot α + cot β)` (Part I §6) —
# are positive exactly where the mesh is Delaunay, and scanned meshes rarely are. Two
# different things can go wrong, and refimpl treats them differently:
#
# * a quantity that is still **defined** is computed. The orthonormal harmonic basis needs
#   only the `k × k` Gram matrix `Hᵀ⋆1H` to be positive definite, whatever the sign of single
#   entries of `⋆1`; the Hodge decomposition needs that and the vertex Poisson system (the P1
#   stiffness matrix, positive semi-definite on every mesh), and is computed without `⋆1⁻¹`
#   where `⋆1` has entries ≤ 0;
# * a quantity that does **not exist** is refused, naming the remedy: the face energy with
#   DEC weights has a negative weight on every non-Delaunay edge (its "smoothest field" is
#   then not a minimum of anything). The uniform weights are not a remedy — they converge to
#   another energy (errata E51).
#
# The remedy is Bobenko and Springborn's (2007) **intrinsic Delaunay triangulation**: the same
# surface (the same edge-length metric) on the same vertices, re-triangulated by flipping
# non-Delaunay edges of the metric until every `cot α + cot β ≥ 0`. Fisher, Springborn,
# Schröder and Bobenko (2007) built DEC on it; `refimpl.intrinsic_delaunay` flips in batches of
# independent edges and returns an `IntrinsicTriMesh` that every circumcentric operator accepts.

# %%
import os
import time
from pathlib import Path

import numpy as np

import refimpl
from refimpl import TriMesh, edge as E, face, families
from refimpl.intrinsic import intrinsic_delaunay, is_delaunay, smoothest_field

SHARED = globals().get("SHARED") or Path(os.environ.get("REFIMPL_SHARED_MESHES",
                                                        "../shared/meshes"))
m = TriMesh.from_file(SHARED / "fertility.off")
s1 = E.star1(m).diagonal()
print(f"fertility: {m.n_faces} faces, genus {m.genus}; {(s1 <= 0).sum()} entries of ⋆1 ≤ 0, "
      f"{(~is_delaunay(m)).sum()} non-Delaunay edges")

# %% [markdown]
# The harmonic basis and the decomposition are defined here, and computed:

# %%
H = E.harmonic_basis(m)  # circumcentric ⋆1, orthonormal
G = H.T @ (s1[:, None] * H)
print(f"{H.shape[1]} harmonic forms, ⋆1-orthonormal to {np.abs(G - np.eye(len(G))).max():.1e}")
c = np.random.default_rng(0).normal(size=m.n_edges)
dec = E.hodge_decomposition(m, c)
print("harmonic part: curl", f"{np.abs(E.d1(m) @ dec.harmonic).max():.1e},",
      "divergence", f"{np.abs(E.d0(m).T @ (s1 * dec.harmonic)).max():.1e}")

# %% [markdown]
# The face smoothest 4-field with DEC weights is not: refused, with the remedy.

# %%
try:
    face.smoothest_field(m, 4)
except face.ConnectionError_ as exc:
    print("refused:", exc)

# %% [markdown]
# The flips: the record says how many, in how many rounds; the surface is unchanged (total
# area, every angle defect) and every edge is now Delaunay.

# %%
t = time.perf_counter()
idt, rec = intrinsic_delaunay(m)
sec = time.perf_counter() - t
s = E.star1(idt).diagonal()
print(f"{rec.n_flips} flips in {rec.n_rounds} rounds ({sec:.2f} s), {len(rec.refused)} refused")
print(f"min ⋆1 = {s.min():.2e}; total area changed by "
      f"{abs(idt.face_areas.sum() - m.face_areas.sum()) / m.face_areas.sum():.1e} (relative); "
      f"angle defects by {np.abs(idt.angle_defects - m.angle_defects).max():.1e} rad")

# %% [markdown]
# The converged result: the smoothest 4-field of the intrinsic Delaunay mesh, read back on
# the input faces (sampled at their centroids, located through the flips), with its
# singularities; their indices sum to χ (Poincaré–Hopf).

# %%
w, lam, idt, rec = smoothest_field(m, 4)
u = face.from_power(m, w, 4, unit=True)
k = face.index_numerators(m, u, 4)
print(f"λ = {lam:.4g}; {np.count_nonzero(k)} singular vertices, index sum "
      f"{k.sum() / 4:g} = χ = {m.euler_characteristic}")

# %% [markdown]
# Why this is the right remedy: on unit spheres whose vertices are jittered tangentially (0.3 ×
# the local edge length; ~6 % of the edges non-Delaunay), the smoothest n-field eigenvalue
# tends to its limit n at O(h²) on the intrinsic Delaunay mesh, while the uniform weights
# stay off by a constant at every level.

# %%
from verification.checks.convergence import fit_rate
from verification.checks.findings import perturbed_sphere

hs, e_dec, e_uni = [], [], []
for level in (1, 2, 3, 4):
    m0 = families.icosphere(level)
    mj = TriMesh(perturbed_sphere(np.asarray(m0.V), np.asarray(m0.F), level), m0.F)
    idt_j, rec_j = intrinsic_delaunay(mj)
    lam_dec = face.smoothest_field(idt_j, 1, return_all=True)[1][0]
    lam_uni = face.smoothest_field(mj, 1, weights="uniform", return_all=True)[1][0]
    hs.append(mj.mean_edge_length)
    e_dec.append(abs(lam_dec - 1.0))
    e_uni.append(abs(lam_uni - 1.0))
    print(f"level {level}: {mj.n_faces:6d} faces, {rec_j.n_flips:5d} flips, "
          f"|λ − 1| intrinsic DEC {e_dec[-1]:.2e}, uniform {e_uni[-1]:.2e}")
print(f"rates: intrinsic DEC {fit_rate(np.array(hs), np.array(e_dec))[0]:.2f}, "
      f"uniform {fit_rate(np.array(hs), np.array(e_uni))[0]:.2f}")
