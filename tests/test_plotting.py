"""refimpl.plotting: the shared palette, the camera rule, the combing of n-fields, rate fits and
the files the drawing functions write (rendering itself is exercised by the book build)."""

import numpy as np
import pytest

from refimpl import families, plotting


def test_index_palette_is_warm_for_positive_cool_for_negative_and_darkens_with_size():
    for q in (0.25, 0.5, 1, 2):
        r, g, b = plotting.index_color(q)
        assert r > b, q
        r, g, b = plotting.index_color(-q)
        assert b > r, q
    lum = [sum(plotting.index_color(q)) for q in (0.25, 0.5, 1, 2)]
    assert lum == sorted(lum, reverse=True)
    assert plotting.index_color(0.25) == plotting.index_color(1 / 4)      # one colour per index
    assert [plotting.index_label(q) for q in (0.25, -0.5, 1, -1 / 6)] == ["+1/4", "−1/2", "+1", "−1/6"]


def test_fitted_rate_recovers_a_power_law_and_refuses_nonpositive_errors():
    h = np.array([0.4, 0.2, 0.1, 0.05])
    assert plotting.fitted_rate(h, 3 * h**2) == pytest.approx(2, abs=1e-12)
    with pytest.raises(ValueError, match="positive finite"):
        plotting.fitted_rate(h, np.array([1, 0, 1, 1.0]))


def test_upright_view_keeps_y_up_and_looks_along_the_smallest_extent():
    rng = np.random.default_rng(0)
    V = rng.normal(size=(500, 3)) * [0.3, 1.0, 1.7]       # thin in x, stored upright in y
    eye, focus, up = (np.array(x) for x in plotting.upright_view(V, elevation_deg=0, azimuth_deg=0))
    d = (eye - focus) / np.linalg.norm(eye - focus)
    assert abs(d[0]) > 0.99 and up[1] > 0.99              # side view, not upside down
    V2 = rng.normal(size=(500, 3)) * [1.0, 0.2, 1.5]      # thin in y: z is up instead
    _, _, up2 = plotting.upright_view(V2, elevation_deg=0, azimuth_deg=0)
    assert up2[2] > 0.99


def test_comb_makes_neighbouring_directions_agree_up_to_the_symmetry():
    m = families.flat_disk(4)
    n_ = np.tile([0.0, 0, 1], (m.n_faces, 1))
    theta = 0.3 + 0.1 * m.V[m.F].mean(axis=1)[:, 0]                    # a smooth 4-field
    k = np.random.default_rng(1).integers(0, 4, m.n_faces)              # scrambled representatives
    a = theta + k * np.pi / 2
    vec = np.stack([np.cos(a), np.sin(a), 0 * a], 1)
    ef = m.edge_faces[(m.edge_faces >= 0).all(axis=1)]
    out = plotting._comb(vec, n_, 4, ef)
    assert np.allclose(np.linalg.norm(out, axis=1), 1)
    # every output is one of the four directions of its face ...
    assert np.allclose(np.cos(4 * np.arctan2(out[:, 1], out[:, 0])), np.cos(4 * theta))
    # ... and neighbours now agree as vectors (the field turns slowly)
    assert (np.einsum("ij,ij->i", out[ef[:, 0]], out[ef[:, 1]]) > 0.9).all()


def test_singularities_at_vertices_and_faces():
    m = families.icosphere(1)
    pos, idx = plotting.singularities_at(m, {0: 1, 5: -0.5}, on="vertex")
    assert np.allclose(pos, m.V[[0, 5]]) and idx.tolist() == [1, -0.5]
    pos, _ = plotting.singularities_at(m, {3: 0.25}, on="face")
    assert np.allclose(pos, m.V[m.F[3]].mean(axis=0))
    with pytest.raises(ValueError, match="'vertex' or 'face'"):
        plotting.singularities_at(m, {0: 1}, on="edge")


def test_convergence_plot_writes_the_file_and_returns_the_fitted_rates(tmp_path, monkeypatch):
    monkeypatch.setenv("REFIMPL_FIGURES", str(tmp_path))
    h = np.array([0.3, 0.15, 0.075, 0.0375])
    rates = plotting.convergence_plot(h, {"a": (0.1 * h, 1), "b": (0.5 * h**2, 2)}, "conv.png", title="t")
    assert rates == pytest.approx({"a": 1.0, "b": 2.0}, abs=1e-12)
    assert (tmp_path / "conv.png").stat().st_size > 10_000
