"""Manifests: counts, size ranges, the seen/unseen split, validation errors, deterministic rebuild."""

import filecmp
import json

import pytest

from dexmani_warp.objects import build
from dexmani_warp.objects.loader import load_manifest
from dexmani_warp.objects.manifest import ASSETS_ROOT, read_manifest
from dexmani_warp.objects.spec import JointSpec

COUNTS = {"cap": (10, 4), "rotate": (30, 10), "faucet": (5, 3)}


@pytest.mark.parametrize("task", list(COUNTS))
def test_split_counts_and_disjoint(task):
    seen, unseen = load_manifest(task, "seen"), load_manifest(task, "unseen")
    assert (len(seen), len(unseen)) == COUNTS[task]
    assert not {e.name for e in seen} & {e.name for e in unseen}
    assert not {e.usd for e in seen} & {e.usd for e in unseen}
    assert all(e.split == "seen" for e in seen) and all(e.split == "unseen" for e in unseen)
    # no unseen object is a geometric copy of a seen one
    files = {e.name: e.usd_path.read_text().replace(e.name, "") for e in seen + unseen}
    assert len(set(files.values())) == len(files)


def test_cap_ranges():
    unseen = load_manifest("cap", "unseen")
    for e in load_manifest("cap", "seen") + unseen:
        r = e.params["cap_radius"]
        lo, hi = (0.012, 0.041) if e.name.startswith("cap_u") else (0.015, 0.037)
        assert lo - 1e-9 <= r <= hi + 1e-9, e.name
        assert 0.015 <= e.params["cap_height"] <= 0.025, e.name
        assert 0.010 <= e.body_mass <= 0.030, e.name
        assert 0.05 <= e.joint["damping"] <= 0.1 and 0 < e.joint["friction"] <= 0.01, e.name
        assert e.joint["limit_deg"] is None and e.axis == (0.0, 0.0, 1.0)
        assert e.ref_point[2] == pytest.approx(e.height - 0.02, abs=1e-6)  # 2 cm below the cap top
        assert e.params["bottle_radius"] > r
    radii = [e.params["cap_radius"] for e in unseen]
    assert min(radii) < 0.015 and max(radii) > 0.037  # some unseen caps lie outside the seen range


def test_rotate_ranges():
    families = set()
    for e in load_manifest("rotate", "seen") + load_manifest("rotate", "unseen"):
        size = max(e.params["width"], e.height)
        assert 0.06 <= size <= 0.09, (e.name, size)
        assert e.joint is None and 0.03 < e.body_mass < 0.4, e.name
        assert e.height / e.params["width"] < 1.6, f"{e.name} would topple easily"
        assert e.top_z - e.height == pytest.approx(e.body_pos[2], abs=2e-6), f"{e.name}: base not at z = 0"
        assert 0 < e.body_pos[2] <= 0.001  # starts just above the table
        families.add(e.category)
    assert families == {"cylinder", "box", "prism", "ellipsoid", "bottle", "can", "mug"}


def test_faucet_shapes_and_joint():
    seen = {e.category for e in load_manifest("faucet", "seen")}
    unseen = {e.category for e in load_manifest("faucet", "unseen")}
    assert seen == {"lever", "cross", "round_knob", "t_bar", "three_spoke"}
    assert unseen == {"two_spoke_balls", "hex_knob", "offset_lever"}
    for e in load_manifest("faucet", "seen") + load_manifest("faucet", "unseen"):
        assert e.axis == (0.0, 0.0, -1.0)  # positive angle = clockwise seen from above
        assert e.joint["damping"] == 0.1 and e.joint["limit_deg"] == [-30.0, 390.0]
        lo, hi = e.joint["limit_deg"]
        assert hi - 360.0 > 0 and lo <= 0  # a full turn is reachable from rest
        # fingertip targets lie close to the handle (within its reach + a fingertip)
        for p in e.fingertip_targets:
            assert (p[0] ** 2 + p[1] ** 2) ** 0.5 <= e.radius + 0.02, e.name


def test_bad_manifest_names_file_and_field(tmp_path):
    good = ASSETS_ROOT / "cap" / "seen" / "manifest.json"
    doc = json.loads(good.read_text())
    doc["objects"][1]["radius"] = -1.0
    bad = tmp_path / "cap" / "seen" / "manifest.json"
    bad.parent.mkdir(parents=True)
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"manifest\.json: objects\[1\] \(cap_01\): field radius"):
        read_manifest(bad)
    del doc["objects"][0]["axis"]
    bad.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"missing field\(s\) \['axis'\]"):
        read_manifest(bad)
    with pytest.raises(ValueError, match="task: expected one of"):
        load_manifest("screw", "seen")
    with pytest.raises(ValueError, match="JointSpec.axis"):
        JointSpec(axis=(0.0, 0.0, 2.0), damping=0.1, friction=0.0, armature=0.0)


def test_build_is_deterministic_and_matches_committed(tmp_path):
    build.build(tmp_path, progress=False)
    ours = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(
        p.relative_to(ASSETS_ROOT)
        for p in ASSETS_ROOT.rglob("*")
        if p.is_file() and "coacd_cache" not in p.parts
    )
    assert ours == committed
    diff = [str(p) for p in ours if not filecmp.cmp(tmp_path / p, ASSETS_ROOT / p, shallow=False)]
    assert not diff, f"regenerated files differ from the committed ones: {diff[:5]}"
    total = sum((ASSETS_ROOT / p).stat().st_size for p in committed)
    assert total < 5e6
