"""Scene construction options: lean colliders (the hand's capsules as convex hulls), CPU, N = 2."""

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
