"""objects.add: meshes made here (a box, a torus) become objects of every task that step in the task env;
bad input stops with an error naming the file and leaves the objects folder byte for byte as it was."""

import hashlib
import json
import pathlib

import numpy as np
import pytest
import torch
import trimesh
import warp as wp

from dexmani_warp.objects import add
from dexmani_warp.objects.loader import load_manifest

torch.set_num_threads(1)
wp.config.quiet = True
ROOT = pathlib.Path(__file__).resolve().parents[2]
BOX = (0.05, 0.04, 0.03)  # m, extents along x, y, z
TORUS = dict(major_radius=0.03, minor_radius=0.01, major_sections=16, minor_sections=8)  # coacd: ~5 s


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    """Mesh files in millimetres (STL box, OBJ torus, GLB box), plus bad files; one coacd cache."""
    d = tmp_path_factory.mktemp("meshes")
    trimesh.creation.box(extents=[1000 * e for e in BOX]).export(d / "box.stl")
    trimesh.creation.torus(**{k: v * 1000 if "radius" in k else v for k, v in TORUS.items()}).export(
        d / "torus.obj"
    )
    glb = trimesh.creation.box(extents=[BOX[0], BOX[2], BOX[1]])  # glTF is +y up: z extent along y
    glb.export(d / "glb_box.glb")
    (d / "empty.obj").write_text("")
    (d / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    (d / "nan.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    (d / "scan.xyz3").write_bytes(b"\x00\x01binary")
    return d


def run_add(meshes, root, *files, extra=()):
    argv = [*(str(meshes / f) for f in files), "--objects-root", str(root), "--hand", "leap"]
    return add.main([*argv, "--cache", str(meshes / "coacd"), *extra])


def folder_hash(root: pathlib.Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in root.rglob("*")
            if p.is_file()} if root.exists() else {}  # fmt: skip


def model_mass_and_inertia(task: str, entry):
    """(mass kg, inertia [3, 3] kg m^2) of the moving body as Newton loads the USD."""
    import newton

    from dexmani_warp.objects.loader import add_object

    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    inst = add_object(b, entry)
    m = b.finalize(device="cpu")
    return float(m.body_mass.numpy()[inst.body]), np.asarray(m.body_inertia.numpy()[inst.body])


@pytest.mark.parametrize("task", ["rotate", "cap", "faucet"])
def test_meshes_become_objects_that_step(task, meshes, tmp_path, capsys):
    root = tmp_path / "objects"
    flags = ["--task", task, "--split", "seen", "--scale", "0.001"]
    assert run_add(meshes, root, "box.stl", "torus.obj", extra=flags) == 0
    assert "in reach of leap" in capsys.readouterr().out
    entries = {e.name: e for e in load_manifest(task, "seen", root)}
    assert sorted(entries) == ["box", "torus"]
    box, torus = entries["box"], entries["torus"]
    assert torus.params["hulls"] > 1 and box.params["hulls"] == 1  # coacd pieces vs the box's own hull
    # rotate keeps the mesh's +z up; cap / faucet turn about the axis of largest inertia (the box's z, the
    # torus' axis), so both stand on their 3 cm / 2 cm side
    assert box.height == pytest.approx(BOX[2], abs=1e-6) and torus.height == pytest.approx(0.02, abs=1e-4)
    assert box.radius == pytest.approx(0.5 * np.hypot(BOX[0], BOX[1]), abs=1e-6)
    assert torus.radius == pytest.approx(0.04, abs=1e-3)
    density = add.DEFAULTS[task].density
    assert box.body_mass == pytest.approx(density * np.prod(BOX), rel=1e-6)
    mass, inertia = model_mass_and_inertia(task, box)
    assert mass == pytest.approx(box.body_mass, rel=1e-5)
    a, b, c = BOX  # inertia from the mesh: the box's own, m/12 (b^2 + c^2), ...
    want = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(inertia)), np.sort(want), rtol=1e-3)
    if task == "faucet":  # fingertip targets around the handle (rim or arm), not all on the axis
        assert len({tuple(p) for p in box.fingertip_targets}) == 5

    from dexmani_warp.tasks import make_env

    env = make_env(task, "leap", 2, "cpu", objects_root=str(root), split="seen")
    assert sorted(env.scene.object_names) == ["box", "torus"]
    g = torch.Generator().manual_seed(0)
    for _ in range(20):
        obs, rew, _, _ = env.step(2.0 * torch.rand(2, env.num_actions, generator=g) - 1.0)
        assert torch.isfinite(rew).all() and torch.isfinite(obs["policy"]).all()
    assert torch.isfinite(env.object_pose).all() and torch.isfinite(env.theta).all()


def test_errors_leave_the_folder_unchanged(meshes, tmp_path):
    root = tmp_path / "objects"
    assert (
        run_add(meshes, root, "glb_box.glb", extra=["--task", "rotate", "--split", "seen", "--name", "b"])
        == 0
    )
    e = load_manifest("rotate", "seen", root)[0]
    assert e.height == pytest.approx(BOX[2], abs=1e-6)  # the GLB's +y became +z
    before = folder_hash(root)
    seen = ["--task", "rotate", "--split", "seen"]
    cases = [
        (["missing.stl"], seen, "missing.stl: no such file"),
        (["scan.xyz3"], seen, "scan.xyz3: trimesh cannot read it"),
        (["empty.obj"], seen, "empty.obj: empty mesh"),
        (["nan.obj"], seen, "nan.obj: 1 vertices have non-finite"),
        (["flat.obj"], seen, "flat.obj: zero volume"),
        (["box.stl"], seen, "box.stl: a rotate part of radius 3201.56 cm"),  # mm read as m
        (["box.stl"], [*seen, "--size", "0.004"], "box.stl: a rotate part of radius 0.26 cm"),  # too small
        (["glb_box.glb"], [*seen, "--name", "b"], "already has 'b' (--replace"),
        (["glb_box.glb"], ["--task", "rotate", "--split", "unseen", "--name", "b"], "rotate/seen already"),
        (["torus.obj", "nan.obj"], [*seen, "--scale", "0.001"], "nan.obj"),  # the good one is not written
        (["box.stl"], [*seen, "--scale", "0.001", "--axis", "0", "0", "1"], "--axis: only for the jointed"),
        (
            ["box.stl"],
            ["--task", "cap", "--split", "seen", "--scale", "1e-3", "--up", "stable"],
            "--up stable",
        ),
        (["box.stl", "torus.obj"], [*seen, "--name", "x"], "--name x: names one object"),
    ]
    for files, flags, msg in cases:
        with pytest.raises(SystemExit) as err:
            run_add(meshes, root, *files, extra=flags)
        text = str(err.value)
        assert msg in text and "\n" not in text, (files, text)
        assert folder_hash(root) == before, (files, flags)
    # a folder that does not exist yet is not made by a failing call
    fresh = tmp_path / "fresh"
    with pytest.raises(SystemExit, match="nan.obj"):
        run_add(meshes, fresh, "nan.obj", extra=seen)
    assert not fresh.exists()
    # an existing manifest keeps its entries; --replace overwrites one in place
    assert run_add(meshes, root, "box.stl", extra=[*seen, "--size", "0.06"]) == 0
    assert [x.name for x in load_manifest("rotate", "seen", root)] == ["b", "box"]
    assert (
        run_add(meshes, root, "glb_box.glb", extra=[*seen, "--name", "b", "--size", "0.07", "--replace"]) == 0
    )
    got = {x.name: x for x in load_manifest("rotate", "seen", root)}
    assert list(got) == ["box", "b"] and got["b"].params["scale"] == pytest.approx(0.07 / BOX[0])


def _run_py():
    from dexmani_warp.commands import train

    return train


@pytest.mark.slow
def test_run_trains_and_evaluates_on_an_added_folder(meshes, tmp_path, monkeypatch):
    """The documented path: meshes -> objects.add (seen and unseen) -> train/run.py --objects-root ->
    eval.json with a success rate per mesh; a missing split stops the run before anything is built."""
    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)
    root, out = tmp_path / "objects", tmp_path / "run"
    assert (
        run_add(meshes, root, "box.stl", extra=["--task", "rotate", "--split", "seen", "--scale", "1e-3"])
        == 0
    )
    run = _run_py()
    tiny = ["--task", "rotate", "--method", "ppo", "--device", "cpu", "--preset", "cpu", "--num-envs", "2"]
    tiny += ["--episode-length", "6", "--iterations", "1", "--objects-root", str(root), "--out", str(out)]
    with pytest.raises(SystemExit, match=r"rotate/unseen: .*objects.add MESH --task rotate --split unseen"):
        run.main(tiny)
    assert not out.exists()
    assert (
        run_add(meshes, root, "torus.obj", extra=["--task", "rotate", "--split", "unseen", "--scale", "1e-3"])
        == 0
    )
    assert run.main([*tiny, "--eval-envs", "2", "--eval-policy", "mean"]) == 0
    ev = json.loads((out / "eval.json").read_text())
    assert set(ev["seen"]["per_object"]) == {"box"} and set(ev["unseen"]["per_object"]) == {"torus"}
    assert 0.0 <= ev["unseen"]["success_rate"] <= 1.0 and ev["unseen"]["episodes"] == 2  # quick: 2 per mesh


def test_a_tall_can_stands_on_its_base_and_the_frame_is_printed(meshes, tmp_path, capsys):
    """A cap taller than wide turns about its axis of symmetry (the smallest moment), not a transverse one;
    the command prints the axis and scale it chose and, on the stderr, which hand's reach it is checking;
    an out-of-reach part's error names --size with its current extent."""
    can = meshes / "tall_can.stl"
    trimesh.creation.cylinder(radius=0.012, height=0.04, sections=24).export(can)
    root = tmp_path / "objects"
    assert run_add(meshes, root, "tall_can.stl", extra=["--task", "cap", "--split", "seen"]) == 0
    out = capsys.readouterr()
    (e,) = load_manifest("cap", "seen", root)
    assert e.height == pytest.approx(0.04, abs=1e-4) and e.radius == pytest.approx(0.012, abs=2e-4)
    assert "scale 1, axis (0 0 1) in the mesh frame" in out.out
    assert "[add] tall_can.stl: reach of leap (1/1)" in out.err
    with pytest.raises(SystemExit) as err:
        run_add(meshes, root, "box.stl", extra=["--task", "rotate", "--split", "seen", "--name", "big"])
    assert "pass --size M to scale its largest extent (now 50 m) to M metres" in str(err.value)
