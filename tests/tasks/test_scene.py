"""Scene construction options: the hand's boxes (default) and capsules (lean colliders) as convex hulls, CPU,
N = 2."""

import newton
import numpy as np
import trimesh
from dexmani_warp.tasks.cfg import SimCfg
from dexmani_warp.tasks.scene import capsule_hull_points


def test_capsule_hull_straddles_the_capsule_surface():
    r, hh = 0.0105, 0.0048  # the LEAP fingertip pad
    pts = capsule_hull_points(r, hh)
    hull = trimesh.convex.convex_hull(pts)
    assert pts.shape == (74, 3) and len(hull.vertices) == 74  # every point is a hull vertex
    surf, _ = trimesh.sample.sample_surface(hull, 20000, seed=0)
    x = np.concatenate([surf, hull.vertices])
    z = np.clip(x[:, 2], -hh, hh)
    dev = np.linalg.norm(x - np.stack([0 * z, 0 * z, z], 1), axis=1) - r  # signed distance to the capsule
    assert -0.0004 < dev.min() < 0.0 < dev.max() < 0.0004


def test_lean_colliders_leave_no_capsule_and_select_the_lean_narrow_phase(env_factory):
    plain = env_factory("cap")
    lean = env_factory("cap", sim=SimCfg(lean_colliders=True))
    types = lean.model.shape_type.numpy()
    assert int(newton.GeoType.CAPSULE) in plain.model.shape_type.numpy()
    assert int(newton.GeoType.CAPSULE) not in types and lean.model.shape_count == plain.model.shape_count
    np.testing.assert_allclose(lean.model.body_mass.numpy(), plain.model.body_mass.numpy())
    assert "support_map_lean" in lean._pipe.narrow_phase.narrow_phase_kernel.module.name
    assert "support_map_lean" not in plain._pipe.narrow_phase.narrow_phase_kernel.module.name


def test_box_hulls_are_the_same_boxes(env_factory):
    """``SimCfg.box_hulls`` (the default) swaps each hand box for an 8-vertex hull at the same pose: its
    vertices are the box corners, masses and shape count unchanged; ``box_hulls=False`` keeps Newton boxes."""
    hulls = env_factory("cap")
    boxes = env_factory("cap", sim=SimCfg(box_hulls=False))
    tb, th = boxes.model.shape_type.numpy(), hulls.model.shape_type.numpy()
    box_ids = np.flatnonzero(tb == int(newton.GeoType.BOX))
    assert len(box_ids) > 0 and int(newton.GeoType.BOX) not in th and hulls.model.shape_count == len(tb)
    assert (th[box_ids] == int(newton.GeoType.CONVEX_MESH)).all()
    np.testing.assert_allclose(hulls.model.body_mass.numpy(), boxes.model.body_mass.numpy())
    np.testing.assert_allclose(hulls.model.shape_transform.numpy(), boxes.model.shape_transform.numpy())
    half = boxes.model.shape_scale.numpy()[box_ids[0]]
    verts = hulls.model.shape_source[box_ids[0]].vertices
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    assert len(verts) == 8
    np.testing.assert_allclose(np.sort(verts, axis=0), np.sort(corners, axis=0), atol=1e-7)
