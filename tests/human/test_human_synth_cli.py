"""``python -m dexmani_warp.human.synth``: an existing dataset is refused, resumed or replaced on request."""

from __future__ import annotations

import pytest

from dexmani_warp.human.synth import main

ARGS = [
    "--recordings",
    "2",
    "--frames-min",
    "40",
    "--frames-max",
    "40",
    "--image-size",
    "0",
    "--workers",
    "1",
]


def test_existing_dataset_is_refused_resumed_or_replaced(tmp_path, capsys):
    out = tmp_path / "human"
    assert main(["--out", str(out), *ARGS]) == 0
    first = {p.name: p.read_bytes() for p in out.glob("rec_*.h5")}
    assert sorted(first) == ["rec_00000.h5", "rec_00001.h5"] and (out / "synth.json").is_file()
    with pytest.raises(SystemExit, match="pass --resume to continue it, --overwrite to replace it"):
        main(["--out", str(out), *ARGS])
    (out / "rec_00001.h5").unlink()  # an interrupted generation
    (out / "rec_00000.h5").write_bytes(first["rec_00000.h5"])
    stamp = (out / "rec_00000.h5").stat().st_mtime_ns
    assert main(["--out", str(out), *ARGS, "--resume"]) == 0
    assert "wrote 1 recordings" in capsys.readouterr().out
    assert (out / "rec_00000.h5").stat().st_mtime_ns == stamp  # kept, not rewritten
    assert (out / "rec_00001.h5").read_bytes() == first["rec_00001.h5"]  # the same recording again
    with pytest.raises(SystemExit, match="generated with other settings"):
        main(["--out", str(out), *ARGS, "--seed", "5", "--resume"])
    assert main(["--out", str(out), *ARGS, "--seed", "5", "--overwrite"]) == 0
    assert (out / "rec_00000.h5").read_bytes() != first["rec_00000.h5"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["human"]
