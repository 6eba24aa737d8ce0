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
