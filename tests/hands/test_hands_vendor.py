"""Vendor URDFs (``<repo>/../shared/assets/hands``, skipped when absent): each converts with one call,
loads in Newton and matches Newton's ``add_urdf`` of the same file; the built-in hands agree with them."""

import warnings

import newton
import numpy as np
import pytest
from hand_helpers import HANDS, body_poses, finalize, tail

from dexmani_warp import convert_urdf
from dexmani_warp.hands import load_hand
from dexmani_warp.hands.usd_writer import usd_name
from dexmani_warp.hands.vendor import compare

VENDOR_FILES = (
    "allegro_hand/allegro_hand_left.urdf",
    "allegro_hand/allegro_hand_right.urdf",
    "leap_hand/leap_hand_left.urdf",
    "leap_hand/leap_hand_right.urdf",
    "shadow_hand/bimanual.urdf",
    "shadow_hand/shadow_hand_left.urdf",
    "shadow_hand/shadow_hand_right.urdf",
    "xhand/xhand_right.urdf",
)


def test_every_vendor_urdf_is_covered(vendor_dir):
    assert sorted(str(p.relative_to(vendor_dir)) for p in vendor_dir.glob("*/*.urdf")) == sorted(VENDOR_FILES)


@pytest.mark.parametrize("rel", VENDOR_FILES)
def test_vendor_urdf_converts_and_matches_add_urdf(vendor_dir, tmp_path, rel):
    urdf = vendor_dir / rel
    out = tmp_path / "vendor.usda"
    argv = [str(urdf), "--out", str(out), "--collision-mesh", "convex_hull"]
    if rel.endswith("bimanual.urdf"):  # unexpanded xacro: its .dae meshes are not in the snapshot
        argv.append("--skip-missing-meshes")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert convert_urdf.main(argv) == 0
    spec = load_hand(str(out))
    b_usd, b_urdf = newton.ModelBuilder(), newton.ModelBuilder()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b_usd.add_usd(str(out), floating=False, load_visual_shapes=False)
        b_urdf.add_urdf(str(urdf), floating=False)
        m_usd, m_urdf = finalize(b_usd), finalize(b_urdf)
    assert m_usd.joint_dof_count == m_urdf.joint_dof_count == spec.num_dofs
    urdf_joint = {usd_name(tail(n)): j for j, n in enumerate(m_urdf.joint_label)}
    usd_joint = {tail(n): j for j, n in enumerate(m_usd.joint_label)}
    qd_u, qd_r = m_usd.joint_qd_start.numpy(), m_urdf.joint_qd_start.numpy()
    for n in spec.joint_names:
        du, dr = qd_u[usd_joint[n]], qd_r[urdf_joint[n]]
        assert m_usd.joint_limit_lower.numpy()[du] == pytest.approx(
            m_urdf.joint_limit_lower.numpy()[dr], abs=1e-5
        )
        assert m_usd.joint_limit_upper.numpy()[du] == pytest.approx(
            m_urdf.joint_limit_upper.numpy()[dr], abs=1e-5
        )
    mass_r = {usd_name(tail(n)): m for n, m in zip(m_urdf.body_label, m_urdf.body_mass.numpy())}
    mass_u = {tail(n): m for n, m in zip(m_usd.body_label, m_usd.body_mass.numpy())}
    assert mass_u.keys() == mass_r.keys()
    for k, v in mass_r.items():
        assert mass_u[k] == pytest.approx(v, rel=1e-5, abs=1e-9), k

    urdf_name = {usd_name(tail(n)): tail(n) for n in m_urdf.joint_label}
    rng = np.random.default_rng(1)
    lo, hi = np.array(spec.joint_lower), np.array(spec.joint_upper)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        pu = body_poses(m_usd, dict(zip(spec.joint_names, q)))
        pr = body_poses(m_urdf, {urdf_name[n]: v for n, v in zip(spec.joint_names, q)})
        pr = {usd_name(k): v for k, v in pr.items()}
        err = max(np.abs(pu[k][:3] - pr[k][:3]).max() for k in pu)
        assert err <= 1e-5


@pytest.mark.parametrize("name", HANDS)
def test_builtin_hands_agree_with_vendor_kinematics(vendor_dir, name):
    d = compare(name, str(vendor_dir), configs=20)
    assert np.nanmax(d) < 2e-3
    assert np.isfinite(d[:, load_hand(name).active_slots]).all()
