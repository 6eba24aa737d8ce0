"""dexmani_warp.runs: existing output is refused or replaced only on request; nothing half-made is left."""

import os

import pytest

from dexmani_warp.runs import QUEUE_FILES, OutputError, check_output, check_writable, claim_output


def _run(folder, product=True):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "curve.json").write_text("[]")
    if product:
        (folder / "checkpoint.pt").write_bytes(b"old")


def test_a_new_folder_is_kept_once_it_holds_a_product(tmp_path):
    out = tmp_path / "a" / "run"
    with claim_output(out) as c:
        assert out.is_dir() and not c.existed
        (out / "checkpoint.pt").write_bytes(b"new")
    assert (out / "checkpoint.pt").read_bytes() == b"new"


def test_a_new_folder_is_removed_when_the_command_fails_before_its_product(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), claim_output(out):
        (out / "events.out.tfevents.1").write_bytes(b"x")  # started, then failed
        raise RuntimeError("boom")
    assert not out.exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    with claim_output(empty):  # ends without a product: the user's empty folder stays, emptied again
        (empty / "git").mkdir()
    assert empty.is_dir() and not any(empty.iterdir())


def test_an_existing_run_is_refused_naming_both_flags(tmp_path):
    out = tmp_path / "run"
    _run(out)
    with pytest.raises(OutputError, match="--resume to continue it, --overwrite to replace it") as e:
        with claim_output(out):
            pass
    assert str(out) in str(e.value) and "\n" not in str(e.value)
    assert (out / "checkpoint.pt").read_bytes() == b"old"
    with pytest.raises(OutputError, match="pass one"):
        with claim_output(out, resume=True, overwrite=True):
            pass


def test_resume_needs_a_product_and_never_removes_the_folder(tmp_path):
    out = tmp_path / "run"
    _run(out, product=False)
    with pytest.raises(OutputError, match="holds no run to continue"):
        with claim_output(out, resume=True):
            pass
    (out / "checkpoint.pt").write_bytes(b"old")
    with pytest.raises(RuntimeError), claim_output(out, resume=True):
        raise RuntimeError("crash while resuming")
    assert (out / "checkpoint.pt").read_bytes() == b"old"


def test_overwrite_restores_the_old_run_until_the_new_one_has_a_product(tmp_path):
    out = tmp_path / "run"
    _run(out)
    with pytest.raises(RuntimeError), claim_output(out, overwrite=True, markers=("curve.json",)):
        assert not (out / "checkpoint.pt").exists()  # the old run is aside, the folder fresh
        raise RuntimeError("new run failed early")
    assert (out / "checkpoint.pt").read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    with claim_output(out, overwrite=True, markers=("curve.json",)):
        (out / "checkpoint.pt").write_bytes(b"new")
    assert (out / "checkpoint.pt").read_bytes() == b"new" and not (out / "curve.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # the replaced run is gone


def test_overwrite_never_replaces_unrelated_files(tmp_path):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "thesis.tex").write_text("x")
    with pytest.raises(OutputError, match="not a run"):
        with claim_output(out, overwrite=True, markers=("curve.json",)):
            pass
    assert (out / "thesis.tex").read_text() == "x"


def test_unwritable_or_impossible_folders_are_named(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_writable(f / "run")
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:
        probe = ro / "probe"
        try:  # root writes anyway: then there is nothing to refuse
            probe.write_text("x")
            probe.unlink()
            pytest.skip("this user writes into read-only folders (root)")
        except PermissionError:
            pass
        with pytest.raises(OutputError, match="not writable"):
            check_writable(ro / "run")
    finally:
        os.chmod(ro, 0o755)


def test_inactive_claims_do_nothing(tmp_path):
    out = tmp_path / "run"
    _run(out)
    with claim_output(out, active=False) as c:  # torchrun ranks > 0
        assert c is None
    assert (out / "checkpoint.pt").read_bytes() == b"old"


def test_a_launchers_files_do_not_make_a_run_and_are_never_deleted(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "experiment.json").write_text("{}")  # the queue records its settings, then starts the command
    assert check_output(out, keep=QUEUE_FILES) == "new"
    with pytest.raises(OutputError, match="already holds a run"):
        check_output(out)  # without keep, the same folder holds something
    with pytest.raises(RuntimeError), claim_output(out, keep=QUEUE_FILES):
        (out / "curve.json").write_text("[]")
        raise RuntimeError("failed before its first checkpoint")
    assert sorted(p.name for p in out.iterdir()) == ["experiment.json"]
    _run(out)
    with claim_output(out, overwrite=True, markers=("curve.json",), keep=QUEUE_FILES):
        assert (out / "experiment.json").read_text() == "{}"  # carried into the fresh folder
        (out / "checkpoint.pt").write_bytes(b"new")
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.pt", "experiment.json"]
