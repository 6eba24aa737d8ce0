"""Shape builders: hull conversion limits, mass properties against closed forms, the coacd cache."""

import json

import numpy as np
import pytest
import trimesh

from dexmani_warp.objects import shapes as S


def test_box_mass_properties_match_closed_form():
    hx, hy, hz, m = 0.03, 0.02, 0.01, 0.2
    mp = S.mass_properties((S.box(hx, hy, hz, pos=(0.01, 0.0, 0.0)),), m)
    want = m / 3.0 * np.diag([hy**2 + hz**2, hx**2 + hz**2, hx**2 + hy**2])
    assert np.allclose(mp.com, [0.01, 0.0, 0.0]) and np.allclose(mp.inertia, want, rtol=1e-6)


def test_two_parts_use_parallel_axis():
    """Two equal cubes 4 cm apart: I_yy = 2 (I_cube + (m/2) d^2)."""
    a, m, d = 0.01, 0.1, 0.02
    mp = S.mass_properties((S.box(a, a, a, pos=(-d, 0, 0)), S.box(a, a, a, pos=(d, 0, 0))), m)
    i_cube = (m / 2) / 3.0 * (2 * a**2)
    assert np.allclose(mp.com, 0.0, atol=1e-12)
    assert mp.inertia[1, 1] == pytest.approx(2 * (i_cube + (m / 2) * d**2), rel=1e-6)


@pytest.mark.parametrize(
    "part",
    [
        S.cylinder(0.03, 0.01),
        S.capsule(0.007, 0.02),
        S.sphere(0.012),
        S.box(0.01, 0.02, 0.03),
        S.prism(9, 0.03, 0.02),
    ],
)
def test_as_hull_keeps_geometry_and_vertex_limit(part):
    h = S.as_hull(part)
    assert h.kind == "hull" and 4 <= len(h.vertices) <= S.MAX_HULL_VERTICES
    v_true, v_hull = S.part_mesh(part).volume, S.part_mesh(h).volume
    assert v_hull == pytest.approx(v_true, rel=0.07)  # polygonal approximations lose a few per cent
    assert trimesh.convex.is_convex(S.part_mesh(h))


def test_part_validation_names_the_field():
    with pytest.raises(ValueError, match="Part.kind"):
        S.Part("torus", (0.1,))
    with pytest.raises(ValueError, match="Part.size for box"):
        S.Part("box", (0.1, 0.1))
    with pytest.raises(ValueError, match="hull: .* vertices"):
        pts = np.random.default_rng(0).normal(size=(200, 3))
        S.hull(pts / np.linalg.norm(pts, axis=1, keepdims=True))  # 200 points on a sphere: all on the hull


def test_convex_decomposition_is_cached(tmp_path, monkeypatch):
    """An L-shaped solid splits into convex pieces; the second call reads the cache, not coacd."""
    ell = trimesh.util.concatenate(
        [trimesh.creation.box((1.0, 0.3, 0.3)), trimesh.creation.box((0.3, 1.0, 0.3))]
    )
    fast = dict(threshold=0.05, max_hulls=4, resolution=300, mcts_iterations=30)
    pieces = S.convex_decomposition(ell, tmp_path, **fast)
    files = list(tmp_path.glob("coacd_*.json"))
    assert len(files) == 1 and len(json.loads(files[0].read_text())["pieces"]) == len(pieces)
    assert 2 <= len(pieces) <= 4
    lo, hi = np.concatenate(pieces).min(0), np.concatenate(pieces).max(0)
    assert np.allclose(lo, ell.bounds[0], atol=0.05) and np.allclose(hi, ell.bounds[1], atol=0.05)

    import coacd

    monkeypatch.setattr(coacd, "run_coacd", lambda *a, **k: (_ for _ in ()).throw(AssertionError("no cache")))
    again = S.convex_decomposition(ell, tmp_path, **fast)
    assert all(np.array_equal(a, b) for a, b in zip(pieces, again))
