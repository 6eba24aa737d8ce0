"""Fault tests (docs/reliability.md): a killed write, a full disk or a read-only folder lose nothing.

Each fault happens to a real child process: it writes a file through the project's own writer (the RL
runner's checkpoint save, the object manifest writer, the recording writer), is SIGKILLed in the middle of
the second write, or runs under a file-size limit (RLIMIT_FSIZE: writes fail with EFBIG as on a full disk),
or as an unprivileged user on a read-only folder. The previous file must be intact and loadable.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import signal
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

CHILD = r'''
import json, pathlib, sys, time, types
import numpy as np
import torch

mode, target = sys.argv[1], pathlib.Path(sys.argv[2])


def stall(write_half):
    """Write half of the data, say so, and wait to be killed."""
    write_half()
    print("HALF", flush=True)
    time.sleep(600)


if mode in ("checkpoint", "full"):
    from dexmani_warp.rl.runner import DexOnPolicyRunner

    def save(version, size):
        w = torch.full((size,), float(version))
        alg = types.SimpleNamespace(save=lambda: {"actor_state_dict": {"w": w}})
        log = types.SimpleNamespace(save_model=lambda *a: None)
        fake = types.SimpleNamespace(alg=alg, gpu_global_rank=0, current_learning_iteration=version,
                                     shard_bytes=None, logger=log)
        DexOnPolicyRunner.save(fake, str(target), {"version": version})

    save(1, 1000)
    if mode == "full":
        import resource
        from dexmani_warp.cli import run_main
        resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))  # the disk is full past 20 kB
        sys.exit(run_main(lambda argv: save(2, 100000), []))

    def half_bytes(self, data):
        with open(self, "wb") as fh:
            stall(lambda: (fh.write(bytes(data)[: len(data) // 2]), fh.flush()))

    pathlib.Path.write_bytes = half_bytes
    save(2, 1000)
elif mode == "manifest":
    from dexmani_warp.objects.loader import load_manifest
    from dexmani_warp.objects.manifest import write_manifest

    entries = load_manifest("cap", "seen")
    write_manifest(target, entries)
    real = pathlib.Path.write_text

    def half_text(self, text, *a, **k):
        with open(self, "w") as fh:
            stall(lambda: (fh.write(text[: len(text) // 2]), fh.flush()))

    pathlib.Path.write_text = half_text
    write_manifest(target, entries[:2])
elif mode == "recording":
    import h5py
    from dexmani_warp.human.format import Recording, write_recording

    def rec(seed):
        g = np.random.default_rng(seed)
        T = 30
        q = g.normal(size=(T, 4)); q /= np.linalg.norm(q, axis=1, keepdims=True)
        return Recording(keypoints=g.normal(size=(T, 21, 3)).astype(np.float32),
                         wrist_pose=np.concatenate([g.normal(size=(T, 3)), q], 1).astype(np.float32),
                         taxels=g.integers(0, 256, size=(T, 256), dtype=np.uint8), fps=30.0,
                         task="unscrew_cap", object_id=seed, subject_id=0, axis=np.array([0.0, 0.0, 1.0]))

    write_recording(target, rec(1))
    real = h5py.Group.create_dataset

    def half_dataset(self, name, *a, **k):
        ds = real(self, name, *a, **k)
        if name == "keypoints":  # one dataset in, the rest not yet
            stall(lambda: self.file.flush())
        return ds

    h5py.Group.create_dataset = half_dataset
    write_recording(target, rec(2))
'''


def _child(tmp_path, mode, target, **kw):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.Popen(
        [sys.executable, str(script), mode, str(target)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, **kw,
    )  # fmt: skip


def _kill_in_the_middle(proc) -> None:
    line = proc.stdout.readline()  # "HALF" once the second write is half done
    assert line.strip() == "HALF", proc.stderr.read()[-3000:]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL


def _temps(folder: pathlib.Path, name: str) -> list[pathlib.Path]:
    return [p for p in folder.iterdir() if p.name.startswith(f".{name}.")]


def test_sigkill_during_a_checkpoint_write_keeps_the_previous_checkpoint(tmp_path):
    from dexmani_warp.rl.runner import read_checkpoint

    target = tmp_path / "checkpoint.pt"
    _kill_in_the_middle(_child(tmp_path, "checkpoint", target))
    ck = read_checkpoint(target)  # the complete first version
    assert ck["infos"] == {"version": 1} and float(ck["actor_state_dict"]["w"][0]) == 1.0
    (half,) = _temps(tmp_path, "checkpoint.pt")  # the interrupted temp file: never read by anything
    with pytest.raises(ValueError, match="not a readable checkpoint") as e:
        read_checkpoint(half)
    assert str(half) in str(e.value) and "\n" not in str(e.value)


def test_sigkill_during_a_manifest_write_keeps_the_previous_manifest(tmp_path):
    from dexmani_warp.objects.loader import load_manifest
    from dexmani_warp.objects.manifest import read_manifest

    target = tmp_path / "cap" / "seen" / "manifest.json"
    _kill_in_the_middle(_child(tmp_path, "manifest", target))
    names = [e.name for e in read_manifest(target)]
    assert names == [e.name for e in load_manifest("cap", "seen")]  # all entries, not the 2 of the new one
    (half,) = _temps(target.parent, "manifest.json")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_manifest(half)


def test_sigkill_during_a_recording_write_keeps_the_previous_recording(tmp_path):
    from dexmani_warp.human.format import RecordingFile, RecordingFormatError, read_recording

    target = tmp_path / "rec_00000.h5"
    _kill_in_the_middle(_child(tmp_path, "recording", target))
    rec = read_recording(target)  # validated on read
    assert rec.num_frames == 30 and rec.object_id == 1  # the first version, complete
    (half,) = _temps(tmp_path, "rec_00000.h5")
    with pytest.raises(RecordingFormatError, match=str(half)):
        RecordingFile(half)


def test_a_full_disk_gives_one_line_and_keeps_the_previous_checkpoint(tmp_path):
    from dexmani_warp.rl.runner import read_checkpoint

    target = tmp_path / "checkpoint.pt"
    proc = _child(tmp_path, "full", target)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err[-3000:]
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{target}: not written (File too large); the previous file is unchanged" in err
    assert read_checkpoint(target)["infos"] == {"version": 1}
    assert not _temps(tmp_path, "checkpoint.pt")  # the failed temp file is removed


@contextlib.contextmanager
def read_only_folder(path: pathlib.Path):
    """``path`` made read-only for this user: mode 0555, and for root (who ignores modes) the immutable
    attribute (``chattr +i``; skipped where the file system has none)."""
    os.chmod(path, 0o555)
    immutable = os.geteuid() == 0
    try:
        if immutable and subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode:
            pytest.skip("root, and no immutable attribute on this file system: no read-only folder to test")
        yield path
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(path)], capture_output=True)
        os.chmod(path, 0o755)


def test_a_read_only_output_folder_is_refused_before_any_work(tmp_path):
    """train/run.py into a folder it may not write: one line naming it; nothing there changes."""
    ro = tmp_path / "runs"
    ro.mkdir()
    (ro / "keep.txt").write_text("earlier work")
    argv = [sys.executable, str(ROOT / "train" / "run.py"), "--method", "ppo", "--device", "cpu"]
    argv += ["--out", str(ro / "cap")]
    with read_only_folder(ro):
        env = dict(os.environ, OMP_NUM_THREADS="1")
        proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert sorted(p.name for p in ro.iterdir()) == ["keep.txt"]
    assert proc.returncode == 1, proc.stderr[-3000:]
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and f"{ro / 'cap'}: the output folder is not writable" in err[0], proc.stderr
    assert (ro / "keep.txt").read_text() == "earlier work"


def test_a_training_run_killed_between_checkpoints_resumes(tmp_path, monkeypatch):
    """SIGKILL of train/run.py after some checkpoints: --resume continues at the last one, same curve."""
    import json
    import time

    from dexmani_warp.rl.runner import read_checkpoint

    out = tmp_path / "run"
    tiny = [
        "--method",
        "ppo",
        "--device",
        "cpu",
        "--preset",
        "cpu",
        "--num-envs",
        "2",
        "--episode-length",
        "6",
    ]
    tiny += ["--save-every", "1", "--no-eval", "--out", str(out)]
    env = {k: v for k, v in os.environ.items() if k not in ("RANK", "LOCAL_RANK", "WORLD_SIZE")}
    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "train" / "run.py"), *tiny, "--iterations", "500"], cwd=ROOT,
        env=dict(env, OMP_NUM_THREADS="1"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.time() + 300
    try:
        while time.time() < deadline and proc.poll() is None:
            ck = out / "checkpoint.pt"
            if ck.is_file() and read_checkpoint(ck)["infos"]["next_iter"] >= 2:
                break
            time.sleep(0.5)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    n = read_checkpoint(out / "checkpoint.pt")["infos"]["next_iter"]
    assert n >= 2
    from dexmani_warp.commands import train as run

    for k in ("RANK", "LOCAL_RANK", "WORLD_SIZE"):
        monkeypatch.delenv(k, raising=False)
    assert run.main([*tiny, "--iterations", "1", "--resume"]) == 0  # one more
    curve = json.loads((out / "curve.json").read_text())
    assert [r["iteration"] for r in curve] == list(range(1, n + 2))
    assert read_checkpoint(out / "checkpoint.pt")["infos"]["next_iter"] == n + 1
