"""dexmani_warp.cli: one-line errors, --debug for the traceback, SystemExit and Ctrl-C pass as they should."""

import pytest

from dexmani_warp.cli import one_line, run_main


def _fails(exc):
    def main(argv):
        raise exc

    return main


def test_errors_become_one_line_naming_the_value(capsys):
    assert run_main(_fails(ValueError("data/x.h5: field 'keypoints': frame 3: NaN\nmore")), []) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "data/x.h5: field 'keypoints': frame 3: NaN" in err
    assert "Traceback" not in err and "--debug" in err
    assert run_main(_fails(KeyError("actor")), []) == 1
    assert "KeyError: 'actor'" in capsys.readouterr().err


def test_debug_shows_the_traceback_and_is_not_passed_on():
    seen = []

    def main(argv):
        seen.append(argv)
        raise ValueError("bad")

    with pytest.raises(ValueError, match="bad"):
        run_main(main, ["--x", "--debug"])
    assert seen == [["--x"]]


def test_exit_status_systemexit_and_interrupt(capsys):
    assert run_main(lambda argv: None, []) == 0
    assert run_main(lambda argv: 3, []) == 3
    with pytest.raises(SystemExit, match="--out: refused"):
        run_main(_fails(SystemExit("--out: refused")), [])
    assert run_main(_fails(KeyboardInterrupt()), []) == 130
    assert "interrupted" in capsys.readouterr().err
    assert one_line(OSError(28, "No space left on device")) == "[Errno 28] No space left on device"


def test_usd_errors_become_their_messages():
    """pxr's multi-line 'Error in <C++ function> ... : <message>' text: the messages, naming file and line."""
    msg = (
        "\n\tError in 'pxr::Sdf_TextFileFormatParser::_RaiseErrorPEGTL' at line 48 in file /opt/x.h : "
        "'/data/hand.usda:3:3: Expected ) at 'garbage' in </>\n'\n"
        "\tError in 'pxr::UsdStage::Open' at line 1276 in file /opt/stage.cpp : "
        "'Failed to open layer @/data/hand.usda@'\n"
    )
    assert one_line(RuntimeError(msg)) == (
        "/data/hand.usda:3:3: Expected ) at 'garbage' in </>; Failed to open layer @/data/hand.usda@"
    )


#: commands whose owners switch them to run_main separately (remove an entry once it is switched)
PENDING: set[str] = set()


def test_every_command_reports_errors_through_run_main():
    """Each ``if __name__ == "__main__":`` block of the project ends in ``run_main(main)``."""
    import ast
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    missing = []
    for folder in ("dexmani_warp", "kernels", "tasks", "train", "bench"):
        for f in sorted((root / folder).rglob("*.py")):
            tree = ast.parse(f.read_text(encoding="utf-8"))
            for node in tree.body:
                if isinstance(node, ast.If) and "__main__" in ast.unparse(node.test):
                    if "run_main(main" not in ast.unparse(node) and str(f.relative_to(root)) not in PENDING:
                        missing.append(str(f.relative_to(root)))
    assert not missing, f"commands without one-line errors (dexmani_warp.cli.run_main): {missing}"


def test_start_up_is_quiet_unless_verbose(tmp_path):
    """Warp's greeting, its kernel-cache lines and its C-level CUDA-driver warning stay off by default."""
    import subprocess
    import sys

    script = tmp_path / "k.py"  # Warp reads a kernel's source from its file
    script.write_text(
        "import sys\nfrom dexmani_warp.cli import quiet_startup\nquiet_startup(sys.argv[1] == 'v')\n"
        "import warp as wp\n\n\n@wp.kernel\ndef k(a: wp.array(dtype=float)):\n    a[wp.tid()] = 1.0\n\n\n"
        "wp.launch(k, dim=2, inputs=[wp.zeros(2, dtype=float, device='cpu')], device='cpu')\nprint('done')\n"
    )
    for mode in ("q", "v"):
        r = subprocess.run([sys.executable, str(script), mode], capture_output=True, text=True, timeout=300)
        text = r.stdout + r.stderr
        assert r.returncode == 0 and "done" in r.stdout, text
        if mode == "q":
            assert "Warp" not in text and "Module" not in text, text
        else:
            assert "Warp " in text and "initialized" in text, text
