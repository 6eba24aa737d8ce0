"""The guidance benchmark (``bench/guidance.py``): the guidance cost per control step (Algorithm 1: 9
candidates x N envs: FK, J, G+, log, energy), then the robot-vision cost (``guidance_vision``) and the seconds
per training iteration of PPO, DexMani and VT (``guidance_iteration``). ``run`` measures what the arguments
ask for, reporting each figure to a ``Progress`` as it is measured, and returns them; ``figure_rows`` turns
them into the rows of the measurement record."""

from __future__ import annotations

import torch

from dexmani_warp.benchmarks.guidance_iteration import Progress, bench_iteration, load_prior
from dexmani_warp.benchmarks.guidance_vision import bench_vision
from dexmani_warp.benchmarks.timing import median_ms


def _timer(device: torch.device):
    return lambda fn, steps: median_ms(fn, device, steps)


def bench_guidance(args, device, run, out: dict, show: Progress | None = None) -> None:
    import newton

    from dexmani_warp.hands import add_hand, load_hand
    from dexmani_warp.manipulability import candidate_manipulability_change, contact_manipulability
    from dexmani_warp.rl.candidate_kinematics import CandidateKinematics
    from dexmani_warp.rl.guidance import Guidance, GuidanceConfig, GuidanceContext

    spec = load_hand(args.hand)
    b = newton.ModelBuilder()
    inst = add_hand(b, spec)
    model = b.finalize(device=str(device))  # FK / J need only the (world-independent) joint tree
    kin = CandidateKinematics.from_instance(model, inst)
    prior, src = load_prior(args.prior, "dexmani", device)
    N, D, K = args.num_envs, spec.num_dofs, args.candidates
    g = torch.Generator(device=device).manual_seed(0)
    lo = torch.tensor(spec.joint_lower, device=device)
    hi = torch.tensor(spec.joint_upper, device=device)
    q = lo + (hi - lo) * torch.rand(N, D, device=device, generator=g)
    p, J = (x.clone() for x in kin(q))
    active = torch.rand(N, 5, device=device, generator=g) < 0.7
    active[:, 4] &= torch.tensor(spec.active_slots[4], device=device)
    m = contact_manipulability(p, J, active, validate=False)[1]
    d = torch.tensor([0.0, 0.0, 1.0], device=device).expand(N, 3).contiguous()
    z = torch.randn(N, prior.z_dim, device=device, generator=g)
    ctx = GuidanceContext(q, p, J, active, m, d, z)
    a0 = torch.rand(N, D, device=device, generator=g) * 2 - 1

    def to_target(a):  # the task's affine action scaling, limits cached on the device
        return lo + 0.5 * (a.clamp(-1.0, 1.0) + 1.0) * (hi - lo)

    guid = Guidance(GuidanceConfig(num_candidates=K), prior, kin, to_target)
    cand = guid.sample_candidates(a0)
    q_tar = to_target(cand)
    u = q_tar - q[:, None]
    _, J_c = kin(q_tar)
    _, v, _ = candidate_manipulability_change(p, J, J_c, u, active, m_t=m, validate=False)

    parts = {
        "candidate FK + J (Warp, 1 launch)": lambda: kin(q_tar),
        "manipulability change (Warp, 1 launch)": lambda: candidate_manipulability_change(
            p, J, J_c, u, active, m_t=m, validate=False
        ),
        "energy E(v | z, m, d) (torch)": lambda: prior.energy(v, z, m, d),
        "whole guidance step (Algorithm 1)": lambda: guid(ctx, a0),
    }
    for fn in parts.values():  # warm-up (kernel compile, cuBLAS)
        for _ in range(3):
            fn()
    show = show or Progress()
    show.guidance_header(spec.name, D, N, K + 1, src, prior.z_dim, prior.config.energy_hidden)
    res = out.setdefault("guidance_ms", {})
    for name, fn in parts.items():
        res[name] = run(fn, args.steps)
        show.guidance_part(name, res[name])
    if device.type == "cuda":  # prove the step never waits on the host: any synchronising op raises here
        torch.cuda.synchronize()
        torch.cuda.set_sync_debug_mode("error")
        try:
            guid(ctx, a0)
            verdict = "none (torch.cuda.set_sync_debug_mode('error') passed)"
        except RuntimeError as e:
            verdict = f"FOUND: {e}"
        finally:
            torch.cuda.set_sync_debug_mode("default")
        show.guidance_syncs(verdict)
        out["guidance_host_syncs"] = verdict


def versions(device) -> dict:
    from importlib.metadata import version

    import newton
    import warp as wp

    return {
        "device": torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU",
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "warp": wp.__version__,
        "newton": newton.__version__,
        "rsl_rl": version("rsl-rl-lib"),
    }


def run(args, show: Progress | None = None) -> dict:
    """Every figure of the guidance benchmark for the parsed ``args`` of ``bench/guidance.py``, each reported
    to ``show`` as it is measured: {"versions", "args", "guidance_ms", "vision_ms", "iterations", ...}."""
    device = torch.device(args.device)
    out = {"versions": versions(device), "args": vars(args)}
    show = show or Progress()
    show.device(out["versions"])
    run = _timer(device)
    env, priors = None, {}
    if args.vision_envs > 0 or args.iterations > 0:
        from dexmani_warp.tasks import make_env
        from dexmani_warp.tasks.cfg import sim_cfg_from_strings

        n = args.vision_envs if args.vision_envs > 0 else args.iter_envs
        sim = sim_cfg_from_strings(args.sim)
        env = make_env(args.task, args.hand, num_envs=n, device=str(device), sim=sim)
    if args.vision_envs > 0:  # made outside inference mode: the iteration runs use it too
        priors["dexmani"], src = load_prior(args.prior, "dexmani", device)
    with torch.inference_mode():
        if args.num_envs > 0:
            bench_guidance(args, device, run, out, show)
        if args.vision_envs > 0:
            bench_vision(args, device, run, env, priors["dexmani"], src, out, show)
    if args.iterations > 0:
        if env.num_envs != args.iter_envs:
            from dexmani_warp.tasks import make_env
            from dexmani_warp.tasks.cfg import sim_cfg_from_strings

            del env
            env = make_env(
                args.task, args.hand, num_envs=args.iter_envs, device=str(device),
                sim=sim_cfg_from_strings(args.sim),
            )  # fmt: skip
        bench_iteration(args, device, env, priors, out, show)
    return out


def figure_rows(out: dict) -> list[dict]:
    """The figure rows of ``run``'s result (kind ``guidance``), at the precision of the printed report:
    section guidance / vision (ms per step, or seconds) and iteration (s per iteration, its rollout split)."""
    a = out["args"]
    rows = []
    for name, ms in out.get("guidance_ms", {}).items():
        rows.append({"section": "guidance", "part": name, "num_envs": a["num_envs"], "hand": a["hand"],
                     "ms_per_step": round(ms, 3)})  # fmt: skip
    if str(out.get("guidance_host_syncs", "")).startswith("none"):
        rows.append({"section": "guidance", "part": "host synchronisations in the guidance step",
                     "num_envs": a["num_envs"], "hand": a["hand"], "count": 0})  # fmt: skip
    vis = out.get("vision_ms", {})
    for key, label in out.get("vision_labels", {}).items():
        rows.append({"section": "vision", "part": label, "num_envs": a["vision_envs"], "hand": a["hand"],
                     "ms_per_step": round(vis[key], 3)})  # fmt: skip
    if "compile_s" in vis:
        rows.append({"section": "vision", "part": "torch.compile of the encoder (first call)",
                     "num_envs": a["vision_envs"], "hand": a["hand"], "seconds": round(vis["compile_s"], 1)})
    compiled = "compile" in a["encoder"]
    for r in out.get("iterations", []):
        part = {"ppo": "PPO", "dexmani": "DexMani", "vt": "VT"}.get(r["method"], r["method"])
        if r["method"] != "ppo":
            every = "step" if r["encode_every"] == 1 else f"{r['encode_every']} steps"
            part += f", z every {every}" + (", compiled encoder" if compiled else ", eager")
        if r["nan_check"]:
            part += ", NaN check on"
        row = {"section": "iteration", "part": part, "num_envs": a["iter_envs"], "hand": a["hand"],
               "task": a["task"], "s_per_iteration": round(r["s_per_iter"], 3),
               "rollout_s": round(r["rollout_s"], 3), "update_s": round(r["update_s"], 3),
               "guidance_s": round(r["parts_s"].get("guidance", 0.0), 3),
               "x_ppo": round(r["x_ppo"], 2)}  # fmt: skip
        if r["method"] != "ppo":
            row.update(encode_every=r["encode_every"], compiled_encoder=compiled)
        row["rollout_parts_s"] = {name.strip(): round(sec, 3) for name, sec in r["rollout_split"]}
        rows.append(row)
    return rows
