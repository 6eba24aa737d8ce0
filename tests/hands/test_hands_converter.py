"""URDF -> USD converter: error cases (named file and element, no partial output), determinism, drift of the
committed assets, capsules, meshes (coacd, cached), mimic joints, package:// paths and the CLI."""

import filecmp
import pathlib

import newton
import numpy as np
import pytest
import trimesh
from hand_helpers import HANDS, REPO, body_poses, finalize, tail

from dexmani_warp import convert_urdf
from dexmani_warp.convert_urdf import convert
from dexmani_warp.hands import HandMeta, load_hand
from dexmani_warp.hands.build_assets import build
from dexmani_warp.hands.urdf_model import ConversionError

LINK = """<link name="{n}"><inertial><mass value="0.1"/>
  <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>{geo}</link>"""
COL = '<collision><origin xyz="0 0 0.02"/><geometry>{g}</geometry></collision>'


def _urdf(
    tmp: pathlib.Path,
    *,
    joint_type="revolute",
    tip_geo='<capsule radius="0.01" height="0.03"/>',
    extra_joint="",
    name="toy.urdf",
) -> pathlib.Path:
    """Palm -> finger (revolute about y) -> tip (fixed), optionally a mimic follower."""
    text = f"""<?xml version="1.0"?><robot name="toy">
{LINK.format(n="palm", geo=COL.format(g='<box size="0.05 0.08 0.02"/>'))}
{LINK.format(n="finger", geo=COL.format(g=tip_geo))}
{LINK.format(n="tip", geo="")}
<joint name="j1" type="{joint_type}"><parent link="palm"/><child link="finger"/>
  <origin xyz="0 0 0.05" rpy="0.1 0 0"/><axis xyz="0 1 0"/>
  <limit lower="-0.5" upper="1.5" effort="2" velocity="3"/>
</joint>
<joint name="tip_joint" type="fixed"><parent link="finger"/><child link="tip"/>
  <origin xyz="0 0 0.04"/></joint>
{extra_joint}
</robot>"""
    p = tmp / name
    p.write_text(text)
    return p


def _meta(**kw) -> HandMeta:
    base = dict(
        name="toy",
        urdf="",
        fingertips={"index": "tip"},
        pad_offsets={"index": (0.01, 0.0, 0.0)},
        wrist_link="palm",
        wrist_pose=(0, 0, 0, 0, 0, 0, 1),
        kp=2.0,
        kd=0.05,
    )
    base.update(kw)
    return HandMeta(**base)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda p: p.write_text(p.read_text().replace("</robot>", "")), "malformed XML"),
        (lambda p: p.write_text(p.read_text().replace('type="revolute"', 'type="planar"')), "joint 'j1'"),
        (lambda p: p.write_text(p.read_text().replace('type="revolute"', 'type="floating"')), "floating"),
        (
            lambda p: p.write_text(
                p.read_text().replace(
                    '<capsule radius="0.01" height="0.03"/>', '<mesh filename="meshes/gone.stl"/>'
                )
            ),
            "gone.stl",
        ),
        (
            lambda p: p.write_text(p.read_text().replace('<child link="tip"/>', '<child link="nowhere"/>')),
            "nowhere",
        ),
        (
            lambda p: p.write_text(p.read_text().replace('lower="-0.5" upper="1.5"', 'lower="1" upper="0"')),
            "lower limit",
        ),
    ],
    ids=[
        "malformed-xml",
        "planar-joint",
        "floating-joint",
        "missing-mesh",
        "unknown-link-in-joint",
        "bad-limits",
    ],
)
def test_bad_urdf_names_file_and_element_and_writes_nothing(tmp_path, mutate, message):
    urdf = _urdf(tmp_path)
    mutate(urdf)
    out = tmp_path / "out.usda"
    with pytest.raises(ConversionError) as e:
        convert(str(urdf), str(out), _meta())
    assert str(urdf) in str(e.value) and message in str(e.value)
    assert not out.exists() and not list(tmp_path.glob(".tmp_*"))


@pytest.mark.parametrize(
    "meta, message",
    [
        (dict(fingertips={"index": "no_such_link"}), "--fingertips index names link 'no_such_link'"),
        (dict(wrist_link="ghost"), "--wrist-link names link 'ghost'"),
        (dict(wrist_link="finger"), "moves with joint 'j1'"),
        (dict(fingertips={"pinky": "tip"}), "unknown finger slot 'pinky'"),
        (dict(default_q={"tip_joint": 0.1}), "--default-q names joint 'tip_joint'"),
    ],
    ids=[
        "unknown-fingertip-link",
        "unknown-wrist-link",
        "moving-wrist-link",
        "unknown-slot",
        "fixed-default-q",
    ],
)
def test_bad_metadata_is_rejected_and_existing_output_kept(tmp_path, meta, message):
    urdf = _urdf(tmp_path)
    out = tmp_path / "out.usda"
    out.write_text("previous")
    with pytest.raises(ConversionError, match=message):
        convert(str(urdf), str(out), _meta(**meta))
    assert out.read_text() == "previous"


def test_output_is_deterministic_and_committed_assets_do_not_drift(tmp_path):
    written = build(str(tmp_path), None)
    assert sorted(pathlib.Path(p).name for p in written) == sorted(f"{h}.usda" for h in HANDS)
    for h in HANDS:
        committed = REPO / "assets_usd" / "hands" / f"{h}.usda"
        assert filecmp.cmp(tmp_path / f"{h}.usda", committed, shallow=False), (
            f"{committed} drifted from the converter: run python -m dexmani_warp.hands.build_assets"
        )
    again = build(str(tmp_path / "again"), ["leap"])[0]
    assert pathlib.Path(again).read_bytes() == (tmp_path / "leap.usda").read_bytes()


def test_toy_hand_roundtrip_capsule_metadata_and_fk(tmp_path):
    urdf = _urdf(tmp_path)
    out = tmp_path / "toy.usda"
    convert(str(urdf), str(out), _meta(default_q={"j1": 0.3}))
    spec = load_hand(str(out))
    assert spec.joint_names == ("j1",) and spec.default_q == pytest.approx((0.3,))
    assert spec.joint_lower == pytest.approx((-0.5,)) and spec.joint_upper == pytest.approx((1.5,))
    assert spec.stiffness == (2.0,) and spec.effort_limit == (2.0,)
    assert spec.fingertip_bodies == (None, "tip", None, None, None)
    assert spec.tactile_bodies[1] == ("tip",) and spec.fingertip_offsets[0] is None
    b_usd, b_urdf = newton.ModelBuilder(), newton.ModelBuilder()
    b_usd.add_usd(spec.usd_path, floating=False)
    b_urdf.add_urdf(str(urdf), floating=False)
    m_usd, m_urdf = finalize(b_usd), finalize(b_urdf)
    assert m_usd.shape_type.numpy().tolist() == m_urdf.shape_type.numpy().tolist()  # box + capsule
    assert int(newton.GeoType.CAPSULE) in m_usd.shape_type.numpy().tolist()
    for q in (-0.4, 0.0, 1.2):
        pa, pb = body_poses(m_usd, {"j1": q}), body_poses(m_urdf, {"j1": q})
        np.testing.assert_allclose(pa["tip"][:3], pb["tip"][:3], atol=1e-6)
    # the drive is per degree in USD and per radian in Newton
    assert m_usd.joint_target_ke.numpy()[0] == pytest.approx(2.0, rel=1e-5)


def test_prismatic_and_mimic_joints(tmp_path):
    follower = """<link name="f2"><inertial><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
    <joint name="j2" type="revolute"><parent link="finger"/><child link="f2"/><origin xyz="0 0 0.03"/>
      <axis xyz="0 1 0"/><limit lower="-1" upper="3" effort="1" velocity="3"/>
      <mimic joint="j1" multiplier="2" offset="0.1"/></joint>
    <link name="slider"><inertial><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
    <joint name="s1" type="prismatic"><parent link="palm"/><child link="slider"/><axis xyz="0 0 -1"/>
      <limit lower="0" upper="0.02" effort="5" velocity="1"/></joint>"""
    urdf = _urdf(tmp_path, extra_joint=follower)
    out = tmp_path / "toy.usda"
    convert(str(urdf), str(out), _meta())
    spec = load_hand(str(out))
    assert set(spec.joint_names) == {"j1", "j2", "s1"}
    assert spec.mimic == {"j2": ("j1", pytest.approx(0.1), pytest.approx(2.0))}
    k = spec.joint_names.index("j2")
    assert spec.stiffness[k] == 0.0  # followers are not driven
    assert spec.joint_upper[spec.joint_names.index("s1")] == pytest.approx(0.02)
    b = newton.ModelBuilder()
    b.add_usd(spec.usd_path, floating=False)
    m = finalize(b)
    assert m.joint_type.numpy().tolist().count(int(newton.JointType.PRISMATIC)) == 1
    names = [tail(n) for n in b.joint_label]
    assert b.joint_mimic_joint[names.index("j2")] == names.index("j1")
    assert tuple(b.joint_mimic_coeffs[names.index("j2")]) == pytest.approx((0.1, 2.0))


def test_nonconvex_mesh_is_decomposed_with_coacd_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("DEXMANI_CACHE", str(tmp_path / "cache"))
    (tmp_path / "meshes").mkdir()
    ell = [(0, 0), (0.04, 0), (0.04, 0.01), (0.01, 0.01), (0.01, 0.04), (0, 0.04)]
    trimesh.creation.extrude_polygon(trimesh.path.polygons.Polygon(ell), 0.01).export(
        tmp_path / "meshes" / "ell.stl"
    )
    urdf = _urdf(tmp_path, tip_geo='<mesh filename="package://toy/meshes/ell.stl"/>')
    (tmp_path / "toy").mkdir()
    (tmp_path / "toy" / "meshes").symlink_to(tmp_path / "meshes")
    out = tmp_path / "mesh.usda"
    convert(str(urdf), str(out), _meta())
    text = out.read_text()
    hulls = text.count('def Mesh "hull_')
    assert hulls >= 2 and 'physics:approximation = "convexHull"' in text
    assert len(list((tmp_path / "cache" / "coacd").glob("*.npz"))) == 1
    out2 = tmp_path / "mesh2.usda"
    convert(str(urdf), str(out2), _meta(), mesh_mode="coacd")
    assert out2.read_text() == text  # cached decomposition gives identical output
    convert(str(urdf), str(out2), _meta(), mesh_mode="convex_hull")
    assert out2.read_text().count('def Mesh "hull_') == 1
    b = newton.ModelBuilder()
    b.add_usd(str(out), floating=False, load_visual_shapes=False)
    assert sum(1 for n in b.shape_label if "hull_" in tail(n)) == hulls


def test_cli_converts_and_reports_errors(tmp_path, capsys):
    urdf = _urdf(tmp_path)
    out = tmp_path / "cli.usda"
    rc = convert_urdf.main(
        [
            str(urdf),
            "--out",
            str(out),
            "--name",
            "toy",
            "--fingertips",
            "index=tip",
            "--fingertip-offset",
            "index=0.01,0,0",
            "--wrist-link",
            "palm",
            "--wrist-pose",
            "0",
            "0",
            "0.01",
            "0",
            "0",
            "0",
            "--kp",
            "4",
            "--limit-ke",
            "500",
            "--limit-kd",
            "2",
            "--default-q",
            "j1=0.2",
        ]
    )
    assert rc == 0 and out.exists()
    spec = load_hand(str(out))
    assert spec.stiffness == (4.0,) and spec.default_q == pytest.approx((0.2,))
    assert spec.limit_ke == (500.0,) and spec.limit_kd == (2.0,)
    assert spec.root_to_wrist == pytest.approx((0, 0, 0.01, 0, 0, 0, 1))
    bad = tmp_path / "bad.usda"
    rc = convert_urdf.main([str(urdf), "--out", str(bad), "--fingertips", "index=nope"])
    assert rc == 2 and not bad.exists()
    assert "nope" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        convert_urdf.main(["--help"])
    assert e.value.code == 0
