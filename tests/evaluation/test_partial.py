"""dexmani_warp.evaluation.partial: what an interrupted evaluation measured, read without its checkpoint."""

import json

import pytest

from dexmani_warp import evaluation
from dexmani_warp.commands import evaluate as evaluate_command


def test_an_interrupted_evaluation_is_summarized_without_its_checkpoint(tmp_path, capsys):

    def eps(rate, obj):
        return [{"object": obj, "success": i < 10 * rate, "angle": 6.3, "length": 100, "tci": 0.1,
                 "ldlj": -20.0, "sparc": -4.0} for i in range(10)]  # fmt: skip

    pieces = {  # seen: seeds 1000 and 1001 finished both groups, 1002 one; unseen: seed 1000 only
        "mean/seen/1000/0": eps(0.2, "a"), "mean/seen/1000/1": eps(0.4, "b"),
        "mean/seen/1001/0": eps(0.6, "a"), "mean/seen/1001/1": eps(0.2, "b"),
        "mean/seen/1002/0": eps(1.0, "a"), "mean/unseen/1000/0": eps(0.5, "c"),
    }  # fmt: skip
    data = {"format": evaluation.FORMAT + "/partial", "fingerprint": {}, "pieces": {}}
    data["pieces"] = {k: {"episodes": v, "counts": {}} for k, v in pieces.items()}
    (tmp_path / "eval_10x3.partial.json").write_text(json.dumps(data))
    res = evaluation.partial_results(tmp_path / "eval_10x3.partial.json")
    seen, unseen = res["mean"]["seen"], res["mean"]["unseen"]
    assert seen["seeds"] == [1000, 1001] and seen["success_rate"]["mean"] == pytest.approx(0.35)
    assert unseen["seeds"] == [1000] and unseen["success_rate"]["mean"] == pytest.approx(0.5)
    argv = [str(tmp_path), "--episodes-per-object", "10", "--seeds", "3", "--summarize-partial"]
    assert evaluate_command.main(argv) == 0
    out = capsys.readouterr().out
    assert "seen (mean action), seeds [1000, 1001]: success 35.0 ± 7.1 %" in out
    (tmp_path / "eval_10x3.partial.json").write_text("{}")
    with pytest.raises(SystemExit, match="not a partial evaluation"):
        evaluate_command.main(argv)
