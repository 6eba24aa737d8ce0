"""The benchmark scripts (bench/*.py over dexmani_warp.benchmarks) run end to end on the CPU (smoke runs:
what they print and the figures they record)."""

import json
from pathlib import Path

import numpy as np
import pytest
from script_loader import load_script

from dexmani_warp.benchmarks import contact_peaks, suite_steps, trace_summary
from dexmani_warp.benchmarks import guidance_signal as signal

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _load(name: str):
    return load_script(BENCH / f"{name}.py")


def test_sim_profile_reports_every_part(capsys):
    _load("sim_profile").main(
        ["--device", "cpu", "--num-envs", "2", "--steps", "1", "--env", "sim.contact_gap=0.01"]
    )
    out = capsys.readouterr().out
    assert "contact_gap=0.01" in out and "broad-phase pairs to the narrow phase" in out
    parts = ("collide (1 pass)", "solver.step (1 substep)", "full env.step", "solver iterations per world")
    assert all(p in out for p in parts)


def test_sim_throughput_row_and_bad_override(capsys, tmp_path):
    mod = _load("sim_throughput")
    mod.main(["--quick", "--steps", "1", "--env", "sim.iterations=20", "--out", str(tmp_path / "rows.json")])
    out = capsys.readouterr().out
    assert "| leap | cap | 2 |" in out and "iterations=20" in out
    (row,) = json.loads((tmp_path / "rows.json").read_text())
    assert row["sim"] == ["iterations=20"] and row["num_envs"] == 2 and row["control_steps_per_s"] > 0
    assert row["row_overflow"] == 0 and row["contact_overflow"] == 0
    assert 0 <= row["rows_peak"] <= 180 and 0 <= row["contacts_peak"] <= 32  # the default buffers
    # a buffer of 2 rows overflows as soon as a finger touches: counted over warm-up, timed and physics loops;
    # one contact slot per world, as soon as two contacts are found
    tight_json = str(tmp_path / "tight.json")
    args = ["--quick", "--steps", "2", "--env", "sim.njmax=2", "sim.nconmax=1", "--out", tight_json]
    mod.main(args)
    (tight,) = json.loads((tmp_path / "tight.json").read_text())
    assert tight["row_overflow"] > 0 and tight["contact_overflow"] > 0 and tight["contacts_peak"] > 1
    with pytest.raises(ValueError, match="SimCfg.njmax"):
        mod.main(["--quick", "--steps", "1", "--env", "sim.njmax=lots"])
    with pytest.raises(ValueError, match="takes sim.. only"):  # a physics benchmark varies nothing else
        mod.main(["--quick", "--steps", "1", "--env", "action_noise=0"])


def test_sim_throughput_variants_one_row_each(capsys, tmp_path):
    out_json = tmp_path / "rows.json"
    args = ["--quick", "--steps", "1", "--env", "sim.iterations=8", "--out", str(out_json)]
    _load("sim_throughput").main([*args, "--variants", "", "tolerance=1e-6,collide_every=2"])
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| leap | cap | 2 |")]
    assert len(rows) == 2 and rows[1].endswith("| iterations=8 tolerance=1e-6 collide_every=2 |")
    sims = [r["sim"] for r in json.loads(out_json.read_text())]
    assert sims == [["iterations=8"], ["iterations=8", "tolerance=1e-6", "collide_every=2"]]


def test_dt_accuracy_compares_variants_with_the_reference(capsys):
    args = ["--device", "cpu", "--num-envs", "2", "--steps", "4", "--dts", "240", "--ref", "480"]
    _load("dt_accuracy").main([*args, "--variants", "contact_gap=0.01,iterations=20"])
    out = capsys.readouterr().out
    rows = [r for r in out.splitlines() if r.startswith("| ")]
    labels = [r.split("|")[1].strip() for r in rows[1:]]
    assert labels == ["1/240", "contact_gap=0.01,iterations=20", "1/480 (reference)"]
    ref = next(r for r in out.splitlines() if r.startswith("reference: "))
    assert "iterations=10," in ref and "collide_every=1," in ref  # not the defaults' speed cap of 5
    assert "box_hulls=False," in ref  # Newton's exact box-hull depth certificate
    assert rows[-1].split("|")[2].strip() == "0.0000"  # the reference against itself


def test_guidance_bench_vision_and_iteration_parts(capsys, tmp_path):
    """The figures of docs/policy.md "Vision": render per backend, history push vs shift, encoder rows,
    PPO / DexMani (z every 2 and every step) / VT with their rollout split, the summary and the JSON."""
    import torch

    out_json = tmp_path / "vision.json"
    _load("guidance").main(
        ["--device", "cpu", "--num-envs", "4", "--steps", "1", "--vision-envs", "2", "--iterations", "1"]
        + ["--iter-envs", "2", "--encode-every", "2", "--preset", "cpu", "--env", "sim.collide_every=2"]
        + ["--sensor", "--render-orders", "view", "--nan-check", "--json", str(out_json)]
        + ["--result", str(tmp_path / "g")]
    )
    out = capsys.readouterr().out
    parts = ("whole guidance step", "render, raycast", "G-buffer trace", "(Warp kernel)", "as torch ops")
    parts += ("render, SensorCamera", "render_order=view", "frame history push", "frame history shift")
    parts += ("encoder as before", "encoder, eager", "TFLOP/s", "collide_every=2")
    for part in parts:
        assert part in out, part
    rows = [line for line in out.splitlines() if line.lstrip().startswith(("PPO ", "DexMani ", "VT "))]
    assert len(rows) == 6  # PPO, DexMani z every 2 and every step, VT; PPO and VT with the NaN check
    assert "encoder every 2" in rows[1] and "encoder every 1 (the paper)" in rows[2] and "update" in rows[1]
    assert "NaN check on" in rows[4] and "NaN check on" in rows[5] and "NaN" not in rows[3]
    # the rollout split under each run: z every 2 steps -> half as many encoder calls as renders
    split = out.split(rows[1])[1]
    renders = int(split.split("render")[1].split("(")[1].split()[0])
    encodes = int(split.split("encoder")[1].split("(")[1].split()[0])
    assert renders == 2 * encodes > 0 and "frame history" in split and "rest (policy, storage, obs)" in split
    assert "dexmani, z every 1" in out.split("summary")[1]
    data = json.loads(out_json.read_text())
    assert data["versions"]["torch"] == torch.__version__ and len(data["iterations"]) == 6
    assert data["vision_ms"]["render"] > 0 and data["iterations"][1]["encoder_ms_per_call"] > 0
    # the record's rows (what the suite's profile preset reads): one per part and per iteration run
    from dexmani_warp import results as R

    rows = R.load(tmp_path / "g" / "result.json")["figures"]
    assert len([r for r in rows if r["section"] == "iteration"]) == 6
    assert any(r["part"] == "render, raycast (trace + shade, one graph)" for r in rows)


def test_trace_summary_sums_kernels_into_parts(capsys, tmp_path):
    import gzip

    gjk = "create_narrow_phase_kernels_gjk_mpr_split__locals__narrow_phase_gjk_x"
    jtcj = "_update_gradient_JTCJ_dense__locals__kernel_1_cuda_kernel_forward"
    events = [
        {"cat": "kernel", "name": gjk, "dur": 3000.0},
        {"cat": "kernel", "name": jtcj, "dur": 1000.0},
        {"cat": "kernel", "name": jtcj, "dur": 1000.0},
        {"cat": "gpu_memset", "name": "memset32", "dur": 600.0},
        {"cat": "cpu_op", "name": "aten::add", "dur": 9999.0},  # host events are not GPU time
    ]
    path = tmp_path / "trace.json.gz"
    with gzip.open(path, "wt") as f:
        json.dump({"traceEvents": events}, f)
    s = trace_summary.summarize(trace_summary.load(str(path)), steps=2)
    assert s["kernels"] == 2 and s["busy_ms"] == pytest.approx(2.8)
    assert s["parts"]["narrow phase (Newton)"] == pytest.approx(1.5)
    assert s["parts"]["solver passes (MuJoCo-Warp)"] == pytest.approx(1.0)
    assert s["top"][0][0] == "narrow_phase_gjk_x" and s["top"][1][2] == 1
    _load("trace_summary").main([str(path), "--steps", "2"])
    assert "| narrow phase (Newton) | 1.50 | 54% |" in capsys.readouterr().out
    assert trace_summary.figures(str(path), steps=2)["trace_parts_ms"]["narrow phase (Newton)"] == 1.5
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ValueError, match="bad.json"):
        trace_summary.load(str(tmp_path / "bad.json"))


def test_cap_grip_rows_per_contact_model(capsys):
    _load("cap_grip").main(["--seconds", "0.05", "--variants", "", "cone=pyramidal,impratio=1,njmax=300"])
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith("| ")]
    assert [r.split("|")[1].strip() for r in rows[1:]] == ["defaults", "cone=pyramidal,impratio=1,njmax=300"]
    assert "cap_u03" in rows[0] and len(rows[1].split("|")) == len(rows[0].split("|"))


def test_contact_peaks_reports_contacts_and_rows_against_the_buffers(capsys):
    mod = _load("contact_peaks")
    args = ["--device", "cpu", "--num-envs", "2", "--steps", "4", "--hands", "leap", "--tasks", "cap"]
    mod.main([*args, "--env", "sim.njmax=150"])
    out = capsys.readouterr().out
    assert "max (njmax 150)" in out and "max (nconmax 32)" in out
    row = next(r for r in out.splitlines() if r.startswith("| leap | cap |"))
    c_mean, c_p99, c_max, r_mean, r_p99, r_max, over = (float(x) for x in row.split("|")[3:10])
    assert 0 <= c_mean <= c_p99 <= c_max and 0 < r_mean <= r_p99 <= r_max <= 150 and over == 0
    mod.main([*args, "--env", "sim.njmax=2", "--actions", "ppo0"])  # a 2-row buffer: every touch is past it
    row = next(r for r in capsys.readouterr().out.splitlines() if r.startswith("| leap | cap |"))
    assert float(row.split("|")[9]) > 0
    from dexmani_warp.tasks import SimCfg

    r = contact_peaks.peaks("cap", "leap", 2, 3, "smooth", "cpu", SimCfg())  # [steps x worlds] samples each
    assert r["contacts"].shape == r["rows"].shape == (6,)


def test_guidance_signal_probe_checks_its_replicas_and_reports(tmp_path):
    """The probe's check group turns the object identically, and it writes its figures and states for the
    states with a bias; the suite's signal preset and the benchmark page read the same file."""
    mod = signal
    out, npz = tmp_path / "signal.json", tmp_path / "states.npz"
    _load("guidance_signal").main(["--random", "--action-std", "0.3", "--device", "cpu", "--groups", "2",
              "--rounds", "2", "--warmup", "4", "--gap", "1", "--protocol", "paper", "--json", str(out),
              "--states-out", str(npz), "--result", str(tmp_path / "m")])  # fmt: skip
    res = json.loads(out.read_text())
    assert res["replica_spread"] <= mod.MAX_REPLICA_SPREAD and res["groups"] == 2
    assert 0.0 <= res["active_share"] <= 1.0 and res["phantom_rate"] <= 0.01
    assert res["prior_sha256"] == mod.file_sha256(res["settings"]["prior"]) and len(res["prior_sha256"]) == 64
    for k in mod.FIGURES:
        assert set(res[k]) == {"mean", "sem", "n"}
    assert res["energy_local_spearman"]["n"] == res["random_spearman"]["n"] == res["states_used"]
    if res["states_used"]:
        import numpy as np

        with np.load(npz) as st:
            assert st["dtheta"].shape == (res["states_used"], 9) and (st["active"].sum(-1) >= 2).all()
    # the suite's signal preset reads the result.json row the probe wrote (--result), and the report
    # tabulates it
    from dexmani_warp import results as R
    from dexmani_warp.benchmarks.report import report

    (row,) = suite_steps.read_result(None, tmp_path / "m", None)
    assert (row["task"], row["hand"], row["states_from"]) == ("cap", "leap", "random (std 0.3)")
    assert row["states_used"] == res["states_used"] and "energy_local_spearman_sem" in row
    assert row == R.finite(mod.signal_row(res))  # the same row as the figures of --json give
    assert all(f"{k}_gain_vs_random_sem" in row for k in mod.SCORES)  # every score reaches the record
    page = report(R.load_all(tmp_path), R.sim_defaults(), tmp_path)
    assert "The guidance's signal on the robot" in page and "| cap | random (std 0.3) |" in page


def test_probe_groups_hold_one_object_and_cover_all():
    mod = signal
    world_object = np.repeat(np.arange(3), 18)  # 3 objects, 2 groups of 9 each
    g = mod.object_groups(world_object, 9, 5)
    assert g.shape == (5, 9) and all(len(set(world_object[row])) == 1 for row in g)
    assert set(world_object[g[:3, 0]]) == {0, 1, 2}  # round-robin over the objects
    with pytest.raises(ValueError, match="only 6 groups"):
        mod.object_groups(world_object, 9, 7)


def test_human_pace_reports_switches_and_fixed_windows(tmp_path, capsys):
    from dexmani_warp.human.synth import SynthConfig, generate_dataset

    cfg = SynthConfig(recordings=2, frames_min=150, frames_max=150, image_size=0, objects=("cap_r20",))
    generate_dataset(cfg, tmp_path / "h", progress=False)
    _load("human_pace").main([str(tmp_path / "h"), "--json", str(tmp_path / "pace.json")])
    res = json.loads((tmp_path / "pace.json").read_text())
    assert res["all"]["recordings"] == 2 and res["+z"]["recordings"] == res["-z"]["recordings"] == 1
    assert 0.0 < res["all"]["fixed_window_share"] <= 1.0 and res["all"]["switches_per_s"]["max"] < 12.0
    assert "fixed contact set" in capsys.readouterr().out


def test_residual_usage_probe_on_a_dexmani_checkpoint(tmp_path):
    """Train DexMani one tiny iteration, then the probe reports the residual's response to b."""
    from dexmani_warp.prior.config import make_config
    from dexmani_warp.prior.frozen import export_frozen
    from dexmani_warp.prior.model import PriorModel

    cfg = make_config(variant="dexmani", image_size=32, dim=32, depth=1, heads=2, history=2, decoder_dim=32,
                      decoder_heads=2, context_hidden=32, energy_hidden=32)  # fmt: skip
    prior = tmp_path / "p.pt"
    export_frozen(PriorModel(cfg), prior)
    from dexmani_warp.commands import train as run

    out = tmp_path / "run"
    tiny = ["--device", "cpu", "--preset", "cpu", "--num-envs", "2", "--iterations", "1"]
    tiny += ["--episode-length", "6"]
    run.main(["--method", "dexmani", "--prior", str(prior), *tiny, "--no-eval", "--out", str(out)])
    mod = _load("residual_usage")
    # --envs: the older name of --num-envs still works
    mod.main([str(out), "--envs", "2", "--steps", "3", "--json", str(tmp_path / "use.json")])
    res = json.loads((tmp_path / "use.json").read_text())
    assert res["method"] == "dexmani" and res["states"] == 6
    assert set(res["db_gain"]) == {"mean", "sem", "n"}
    assert res["std_residual"] > 0
    assert res["score_gap"]["n"] == res["states_with_bias"]
    q = mod.gap_quantiles([float("inf"), 1.0, 2.0, 3.0])  # a0 invalid on one of four: the rest ranked
    assert q["a0_invalid_share"] == 0.25 and q["q50"] == 2.0 and q["q10"] < q["q90"]
    # the signal probe on the DexMani policy's own states: it acts through its own wrapper (z, m_t, b)
    sig = tmp_path / "signal.json"
    _load("guidance_signal").main(["--checkpoint", str(out / "checkpoint.pt"), "--prior", str(prior),
              "--device", "cpu", "--groups", "1", "--rounds", "1", "--warmup", "2", "--k-steps", "1",
              "--json", str(sig)])  # fmt: skip
    got = json.loads(sig.read_text())
    assert got["replica_spread"] <= signal.MAX_REPLICA_SPREAD and got["settings"]["checkpoint"]
    import torch

    from dexmani_warp.rl.build import BuildCfg

    vt = tmp_path / "vt.pt"
    build = BuildCfg(method="vt", prior=str(prior)).to_dict()
    torch.save({"actor_state_dict": {}, "infos": {"build": build}}, vt)
    with pytest.raises(ValueError, match="a vt checkpoint"):
        signal.checkpoint_cfg(str(vt), "cpu")


def test_guidance_signal_takes_task_hand_and_protocol_from_the_checkpoint(tmp_path):
    """A PPO checkpoint decides the probe's env (a cap checkpoint cannot drive the rotate task); an option
    that disagrees with it is refused by name."""
    import argparse

    import torch

    from dexmani_warp.rl.build import BuildCfg

    mod = signal
    ck = tmp_path / "checkpoint.pt"
    cfg = BuildCfg(task="rotate", hand="allegro", protocol="paper", env=["reset.joint_noise=0.2"])
    torch.save({"actor_state_dict": {}, "infos": {"build": cfg.to_dict()}}, ck)

    def args(**kw):
        return argparse.Namespace(**{"checkpoint": str(ck), "task": None, "hand": None, "protocol": None,
                                     "device": "cpu", **kw})  # fmt: skip

    a = args()
    got, _ = mod.resolve_source(a)
    assert (a.task, a.hand, a.protocol) == ("rotate", "allegro", "paper") and got.env == cfg.env
    with pytest.raises(ValueError, match="--task cap: the checkpoint .* was trained with rotate"):
        mod.resolve_source(args(task="cap"))
    a = args(checkpoint=None)
    assert mod.resolve_source(a) == (None, None)
    assert (a.task, a.hand, a.protocol) == ("cap", "leap", "default")
