#!/usr/bin/env python
"""Evaluate a trained policy by the paper's protocol: exact episodes per object, seeds, quality metrics.

    python train/evaluate.py runs/cap_leap_dexmani                              # paper: 1000 x 3, mean action
    python train/evaluate.py runs/cap_leap_ppo/checkpoint.pt --policy both --seeds 3
    python train/evaluate.py RUN --episodes-per-object 2 --seeds 1 --num-envs 4  # small, on a CPU

Per split (seen, unseen), per object and per evaluation seed: every object gets exactly
``--episodes-per-object`` finished episodes (each world has a fixed quota decided before the rollout, so
quick successes are not over-counted; episodes past a world's quota and those still running at the end are
recorded as not counted). Reported per object and per split as mean ± std over the seeds: success rate, mean
angle reached [rad], episode length [control steps], TCI about the task axis (Chiu 1988), LDLJ and SPARC of
the object's rotation (monalysa). Definitions: docs/evaluation.md. Writes ``eval_<tag>.json`` atomically into
the run folder (git commit, device, library versions, every setting) and, for DexMani, the candidate-energy
landscape of one state (drawn by train/report.py).

The policy, its method wrapper and the env settings are rebuilt from the checkpoint's saved arguments through
train/run.py's own functions (``TrainingAssembly`` below is the one place that imports them).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import hashlib
import importlib.metadata
import math
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from dexmani_warp.atomic import atomic_write_json, atomic_write_text
from dexmani_warp.cli import add_device, add_num_envs
from dexmani_warp.registry import guided_methods, method_spec, task_spec

ROOT = Path(__file__).resolve().parents[1]
FORMAT = "dexmani_warp.eval/1"
POLICIES = ("mean", "sample", "both")
SPLITS = ("seen", "unseen")
METRICS = ("success_rate", "mean_angle", "episode_length", "tci", "ldlj", "sparc")
QUALITY = ("tci", "ldlj", "sparc")
LIBRARIES = ("torch", "warp-lang", "newton", "mujoco-warp", "rsl-rl-lib", "numpy", "monalysa", "dexmani_warp")


@dataclass
class EvalConfig:
    """Settings of one evaluation (the CLI flags); every field is recorded in the JSON."""

    episodes_per_object: int = 1000  # paper: 1,000 finished episodes per object and seed
    seeds: int = 3  # paper: three evaluation seeds; seed i runs TaskCfg.seed = seed_base + i
    # far from the training seeds (0, 1, 2, ...), so no evaluation episode replays a training reset sequence
    seed_base: int = 1000
    policy: str = "mean"  # mean action (the paper's evaluation, as VTDexManip's) | sample | both
    splits: tuple[str, ...] = SPLITS
    num_envs: int | None = None  # worlds per env; None: 4096 on CUDA, 4 on CPU (never more than needed)
    device: str | None = None  # None: cuda when available
    episode_length: int | None = None  # control steps; None: the training run's (its task's default)
    objects: tuple[str, ...] = ()  # only these object names (each split keeps those it has); () = all
    prior: str | None = None  # frozen prior path if the one recorded in the checkpoint moved
    tag: str | None = None  # JSON name eval_<tag>.json; None: "<episodes_per_object>x<seeds>"
    out: str | None = None  # JSON path; None: <run folder>/eval_<tag>.json
    quality: bool = True  # TCI / LDLJ / SPARC (a manipulability solve per step and a buffer per world)
    landscape: bool = True  # residual methods with manipulability guidance: energy landscape of one state
    landscape_candidates: int = 64  # candidates of the landscape's guidance draw (training: 8)
    landscape_grid: int = 33  # grid points per axis of the projected energy landscape
    progress: bool = True  # tqdm bar
    # replace an existing eval_<tag>.json (and partial results of other settings); False = refuse it
    overwrite: bool = False

    def __post_init__(self) -> None:
        if self.episodes_per_object < 1:
            raise ValueError(f"--episodes-per-object: must be >= 1, got {self.episodes_per_object}")
        if self.seeds < 1:
            raise ValueError(f"--seeds: must be >= 1, got {self.seeds}")
        if self.policy not in POLICIES:
            raise ValueError(f"--policy: expected one of {POLICIES}, got {self.policy!r}")
        self.splits = tuple(self.splits)
        bad = [s for s in self.splits if s not in SPLITS]
        if bad or not self.splits or len(set(self.splits)) != len(self.splits):
            raise ValueError(
                f"--splits: expected a comma list of {SPLITS} without repeats, got {self.splits}"
            )
        if self.num_envs is not None and self.num_envs < 1:
            raise ValueError(f"--num-envs: must be >= 1, got {self.num_envs}")
        if self.episode_length is not None and self.episode_length < 1:
            raise ValueError(f"--episode-length: must be >= 1, got {self.episode_length}")
        self.objects = tuple(self.objects)

    @property
    def resolved_tag(self) -> str:
        return self.tag or f"{self.episodes_per_object}x{self.seeds}"


# ---- training-side assembly: the one place that imports train/run.py ---------------------------------------
class TrainingAssembly:
    """Rebuilds what train/run.py built for a checkpoint: method, prior, task settings, wrapper, runner.

    Everything comes from the checkpoint's recorded ``BuildCfg`` (``dexmani_warp.rl.build``): the same task
    env settings (protocol, ``--env``, ``--sim``, objects root, episode length) as training, so the policy
    is evaluated on the env it was trained for.

    Args:
        ckpt: checkpoint.pt written by train/run.py.
        device: torch / warp device of the evaluation.
        prior: overrides the prior path saved in the checkpoint (None: as in training).
    """

    def __init__(self, ckpt: Path, device: str, prior: str | None = None):
        from dexmani_warp.rl.build import checkpoint_build_cfg
        from dexmani_warp.rl.runner import read_checkpoint

        try:
            payload = read_checkpoint(ckpt)
        except (ValueError, FileNotFoundError) as err:
            raise SystemExit(f"{err}: not a train/run.py checkpoint") from None
        infos = payload.get("infos")
        if not isinstance(infos, dict):
            raise SystemExit(f"{ckpt}: not a train/run.py checkpoint (no 'infos' with the run's settings)")
        changes = {"device": device, "compile_encoder": device.startswith("cuda")}
        if prior:
            changes["prior"] = prior
        try:
            self.cfg = checkpoint_build_cfg(ckpt, infos, **changes)
        except ValueError as err:
            raise SystemExit(str(err)) from None
        if method_spec(self.cfg.method).prior is not None and not os.path.isfile(self.cfg.prior):
            raise SystemExit(f"{ckpt}: its prior {self.cfg.prior} does not exist (--prior PATH if it moved)")
        self.ckpt, self.device, self.infos, self._payload = ckpt, device, infos, payload
        self.method, self.prior_path = self.cfg.method, self.cfg.prior
        # residual methods: their guidance mode is part of the run
        self.guidance_mode = self.cfg.guidance if self.method in guided_methods() else None
        self.task, self.hand = self.cfg.task, self.cfg.hand
        self.saved_args = dict(infos.get("args") or {})
        self._wrapper = None  # the first env's method wrapper (its runner holds the policy)
        self.runner_cfg: dict | None = None
        self.policy = None

    def env_overrides(self) -> dict:
        """TaskCfg overrides of the training run (the recorded BuildCfg's)."""
        try:
            return self.cfg.env_overrides()
        except ValueError as err:
            raise SystemExit(f"{self.ckpt}: recorded task settings: {err}") from None

    def wrap(self, env):
        """The env the policy steps: the method wrapper around ``env`` (the task env itself for ppo).

        The first call builds the wrapper and the runner on ``env`` and loads the checkpoint's actor."""
        if self._wrapper is not None:
            w = self._wrapper
            return w.rewrap(env) if hasattr(type(w), "rewrap") else env
        from dexmani_warp.rl.build import build

        built = build(self.cfg, env=env)
        try:
            built.runner.alg.load(self._payload, {"actor": True}, True)
        except (RuntimeError, KeyError) as err:
            first = str(err).strip().splitlines()[0]
            msg = f"{self.ckpt}: its networks do not match its recorded settings ({first})"
            raise SystemExit(msg) from None
        self.preset = self.cfg.preset
        self._wrapper, self.runner_cfg = built.train_env, built.runner_cfg
        self.policy = built.runner.get_inference_policy(device=self.device)
        return built.train_env

    @property
    def guidance(self):
        """The residual actor's ``Guidance`` object (None for methods without one, or before ``wrap``)."""
        actor = (self.runner_cfg or {}).get("actor") or {}
        return actor.get("guidance") if isinstance(actor, dict) else None

    def act(self, mode: str):
        """obs -> rsl_rl action [N, A or 3A]: the mean action or one sampled as in training."""
        pol = self.policy
        return pol if mode == "mean" else (lambda obs: pol(obs, stochastic_output=True))

    def describe(self) -> dict:
        curve = self.infos.get("curve") or []
        return {
            "checkpoint": str(self.ckpt),
            "task": self.task,
            "hand": self.hand,
            "method": self.method,
            "guidance": self.guidance_mode,
            "prior": self.prior_path,
            "prior_sha256": _sha256(self.prior_path) if self.prior_path else None,
            "train_seed": self.cfg.seed,
            "protocol": self.cfg.protocol,
            "env": list(self.cfg.env),
            "iterations": int(self.infos.get("next_iter", 0)),
            "env_steps": int(curve[-1]["env_steps"]) if curve else 0,
            "preset": getattr(self, "preset", None),
            "args": self.saved_args,
        }


# ---- rollout -----------------------------------------------------------------------------------------------
def world_quotas(world_object: torch.Tensor, num_objects: int, episodes: int) -> torch.Tensor:
    """Episodes each world must finish [N] long so that every object gets exactly ``episodes``.

    The c_k worlds of object k share ``episodes`` as evenly as they can (``episodes // c_k``, one more for the
    first ``episodes % c_k``). The quotas are fixed before the rollout: counting the first episodes to finish
    instead would over-represent short ones (successes end early)."""
    quota = torch.zeros_like(world_object)
    for k in range(num_objects):
        idx = torch.nonzero(world_object == k).squeeze(1)
        c = idx.numel()
        if c == 0:
            raise ValueError(f"object {k}: no world holds it (num_envs smaller than the object count?)")
        extra = (torch.arange(c, device=idx.device) < episodes % c).long()
        quota[idx] = episodes // c + extra
    return quota


@torch.inference_mode()
def rollout(env, step_env, act, episodes_per_object: int, *, quality: bool = True, probe=None, bar=None):
    """Step until each object of ``env`` has exactly ``episodes_per_object`` counted episodes.

    Args:
        env: the task env (``DexRotationEnv``) inside ``step_env``; read after every step.
        step_env: what the policy steps (a method wrapper or ``env``).
        act: obs -> action.
        quality: record TCI (steps with >= 2 fingertips in contact) and the angular velocity about the task
            axis per step (LDLJ, SPARC at the end of each episode).
        probe: optional callable ``(obs, action) -> bool`` called before each step until it returns True.
        bar: tqdm bar, advanced by one per control step (and by the steps not needed at the end).

    Returns:
        (episodes: list of dicts {object, success, angle, length, tci, ldlj, sparc}, counts dict)
    """
    from dexmani_warp import metrics
    from dexmani_warp.manipulability import contact_manipulability

    n, dev, L = env.num_envs, env.device, env.max_episode_length
    names = list(env.scene.object_names)
    quota = world_quotas(env.world_object, len(names), episodes_per_object)
    finished = torch.zeros(n, dtype=torch.long, device=dev)
    ep_len = torch.zeros(n, dtype=torch.long, device=dev)
    tci_sum = torch.zeros(n, dtype=torch.float64, device=dev)
    tci_cnt = torch.zeros(n, dtype=torch.long, device=dev)
    omega = torch.zeros(n, L, device=dev) if quality else None
    fs = float(env.cfg.sim.control_hz)
    rows = torch.arange(n, device=dev)
    episodes: list[dict] = []
    max_steps = int(quota.max()) * L  # every episode ends within L control steps
    obs = step_env.get_observations()
    steps = 0
    for steps in range(1, max_steps + 1):  # noqa: B007 - the count is used after the loop
        action = act(obs)
        if probe is not None and probe(obs, action):
            probe = None
        obs, _, dones, _ = step_env.step(action)
        done = dones.bool()
        live = ~done  # the env resets finished worlds inside step: their state is the next episode's
        if quality:
            contact = env.contact & env.active
            two = live & (contact.sum(-1) >= 2)
            M, _ = contact_manipulability(env.fingertip_pos, env.fingertip_jac, contact, validate=False)
            t = metrics.tci(M, env.task_axis).double()
            tci_sum += torch.where(two, torch.nan_to_num(t, 0.0), 0.0)
            tci_cnt += two.long()
            col = ep_len.clamp(max=L - 1)
            omega[rows, col] = torch.where(live, env.theta_dot, 0.0)
        ep_len += 1
        counted = done & (finished < quota)
        idx = torch.nonzero(counted).squeeze(1)
        if idx.numel():
            episodes += _finish(env, names, idx, ep_len, tci_sum, tci_cnt, omega, fs)
        finished += done.long()
        ep_len.masked_fill_(done, 0)
        tci_sum.masked_fill_(done, 0.0)
        tci_cnt.masked_fill_(done, 0)
        if bar is not None:
            bar.update(1)
        if bool((finished >= quota).all()):
            break
    if bar is not None:
        bar.update(max_steps - steps)
    counts = {
        "worlds": n,
        "control_steps": steps,
        "finished_past_quota": int((finished - quota).clamp(min=0).sum()),
        "in_progress_at_end": int((ep_len > 0).sum()),  # started, never finished: not counted
    }
    if len(episodes) != episodes_per_object * len(names):
        raise RuntimeError(
            f"rollout: {len(episodes)} episodes counted, expected {episodes_per_object} x {names}"
        )
    return episodes, counts


def _finish(env, names, idx, ep_len, tci_sum, tci_cnt, omega, fs) -> list[dict]:
    """Records of the counted episodes that ended in this step (worlds ``idx``), on the host."""
    from dexmani_warp import metrics

    obj = env.world_object[idx].tolist()
    success = env.last_success[idx].tolist()
    angle = env.last_episode_angle[idx].tolist()
    length = ep_len[idx].tolist()
    cnt = tci_cnt[idx]
    tci = torch.where(cnt > 0, tci_sum[idx] / cnt.clamp(min=1), torch.nan).tolist()
    w = omega[idx].cpu().numpy() if omega is not None else None
    out = []
    for j in range(len(obj)):
        ldlj = sparc = float("nan")
        if w is not None:  # the last step's velocity is the reset state's, so an episode of L steps has L-1
            ldlj, sparc = metrics.rotation_smoothness(w[j, : max(length[j] - 1, 0)], fs)
        out.append(
            {
                "object": names[obj[j]],
                "success": bool(success[j]),
                "angle": float(angle[j]),
                "length": int(length[j]),
                "tci": float(tci[j]) if w is not None else float("nan"),
                "ldlj": ldlj,
                "sparc": sparc,
            }
        )
    return out


# ---- energy landscape of one state -------------------------------------------------------------------------
class LandscapeProbe:
    """The candidate-energy landscape of the first state where the guidance is active (paper Fig. 4, right).

    At that state (world w, base action a0 = the policy's mean a0): one candidate draw (``candidates`` + a0,
    the same noise for every mode) scored by each guidance mode, and a grid of actions a0 + s e1 + t e2 in
    the plane spanned by the energy mode's pick (e1) and greedy-M's pick (e2, orthogonalised), scored by the
    energy (true context) and by greedy-M's objective. Zero guidance keeps a0 (b = 0).
    """

    def __init__(self, guidance, actor_cfg: dict, num_candidates: int, grid: int, seed: int, meta: dict):
        self.g, self.cfg, self.K, self.G, self.seed, self.meta = (
            guidance,
            actor_cfg,
            num_candidates,
            grid,
            seed,
            meta,
        )
        self.result: dict | None = None
        self.steps = 0

    def _guidance(self, mode: str, fixed: torch.Tensor | None = None, device=None):
        from dexmani_warp.rl.guidance import Guidance

        g = self.g
        cfg = dataclasses.replace(g.cfg, mode=mode, num_candidates=self.K)
        gen = torch.Generator(device=device).manual_seed(self.seed)
        if fixed is None:
            return Guidance(
                cfg, g.prior, g.kinematics, g.action_to_target, retarget=g.retarget, generator=gen
            )

        class _Fixed(Guidance):  # scores the given candidates instead of drawing them
            def sample_candidates(self, a0):
                return fixed

        return _Fixed(cfg, g.prior, g.kinematics, g.action_to_target, retarget=g.retarget, generator=gen)

    def __call__(self, obs, action) -> bool:
        from dexmani_warp.rl.guidance import GuidanceContext, unpack_context

        self.steps += 1
        c = self.cfg
        z = obs[c["z_group"]] if c.get("z_group") and c["z_group"] in obs.keys() else None
        ctx = unpack_context(obs[c["guidance_group"]], c["num_dofs"], obs[c["manip_group"]], z)
        A = action.shape[-1] // 3
        a0 = action[:, :A].float()
        dev = a0.device
        draws = {m: self._guidance(m, device=dev)(ctx, a0) for m in ("energy", "shuffled", "greedy-m")}
        ok = draws["energy"].has_guidance & draws["greedy-m"].has_guidance
        hits = torch.nonzero(ok).squeeze(1)
        if hits.numel() == 0:
            return False
        w = int(hits[0])
        cand = draws["energy"].candidates[w]  # [K+1, A], identical for every mode (same generator seed)
        e_true = draws["energy"].score[w]  # [K+1] energy under the true context (+inf invalid)
        base = cand[0]
        pick = {m: cand[int(draws[m].index[w])] for m in draws}
        e1 = _unit(pick["energy"] - base)
        e2 = pick["greedy-m"] - base
        e2 = _unit(e2 - (e2 @ e1) * e1) if e1 is not None else _unit(e2)
        gen = torch.Generator(device="cpu").manual_seed(self.seed)
        if e1 is None:
            e1 = _unit(torch.randn(A, generator=gen).to(dev))
        if e2 is None:  # greedy-M picked a0 or a point on e1: any direction orthogonal to e1
            r = torch.randn(A, generator=gen).to(dev)
            e2 = _unit(r - (r @ e1) * e1)
        coords = lambda a: ((a - base) @ e1, (a - base) @ e2)  # noqa: E731
        span = max(3.0 * self.g.cfg.sigma_a, *(1.2 * abs(float(x)) for a in pick.values() for x in coords(a)))
        ticks = torch.linspace(-span, span, self.G, device=dev)
        s, t = torch.meshgrid(ticks, ticks, indexing="xy")  # [G, G]: row = t (e2), column = s (e1)
        grid = (base + s.reshape(-1, 1) * e1 + t.reshape(-1, 1) * e2).clamp(-1.0, 1.0)
        fixed = torch.cat([base[None], grid], 0)[None]  # [1, 1 + G^2, A]
        fields = [getattr(ctx, f.name) for f in dataclasses.fields(ctx)]
        one = GuidanceContext(*(x[w : w + 1] if x is not None else None for x in fields))
        e_grid = self._guidance("energy", fixed, dev)(one, a0[w : w + 1]).score[0, 1:]
        g_grid = self._guidance("greedy-m", fixed, dev)(one, a0[w : w + 1]).score[0, 1:]

        def rows(x: torch.Tensor) -> list[list[float | None]]:  # [G*G] -> G rows (t) of G values (s)
            return [[_num(v) for v in row] for row in x.reshape(self.G, self.G).tolist()]

        picks = {"zero": {"s": 0.0, "t": 0.0, "off_plane": 0.0, "energy": _num(e_true[0])}}
        for m, a in pick.items():
            cs, ct = (float(x) for x in coords(a))
            off = float((a - base - cs * e1 - ct * e2).norm())
            picks[m] = {"s": cs, "t": ct, "off_plane": off, "energy": _num(e_true[int(draws[m].index[w])])}
        cs, ct = coords(cand)
        self.result = {
            **self.meta,
            "step": self.steps - 1,
            "world": w,
            "object": self.meta["objects"][int(self.meta["world_object"][w])],
            "sigma_a": self.g.cfg.sigma_a,
            "b_max": self.g.cfg.b_max,
            "num_candidates": self.K,
            "axes": {"e1": e1.tolist(), "e2": e2.tolist()},
            "grid": {
                "ticks": ticks.tolist(),
                "energy": rows(e_grid),
                # greedy-M's objective d^T M(a)^-1 d (lower = larger transmission ratio about the task axis)
                "greedy_score": rows(g_grid),
            },
            "candidates": {"s": cs.tolist(), "t": ct.tolist(), "energy": [_num(v) for v in e_true]},
            "picks": picks,
        }
        for k in ("objects", "world_object"):
            self.result.pop(k)
        return True


def _unit(v: torch.Tensor):
    """v / |v|, or None for |v| <= 1e-6: in action units (|a| <= 1) that is float32 rounding, e.g. what is
    left of greedy-M's pick after removing its part along the energy pick when both pick one candidate."""
    n = float(v.norm())
    return v / n if n > 1e-6 else None


def _num(x) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


# ---- statistics --------------------------------------------------------------------------------------------
def _mean_std(values: list[float]) -> dict:
    """{"mean", "std" (sample std over seeds, ddof 1; None for one seed), "per_seed"}; NaN seeds -> None."""
    vals = [v for v in values if v is not None and math.isfinite(v)]
    mean = float(np.mean(vals)) if vals else None
    std = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
    return {"mean": mean, "std": std, "per_seed": [_num(v) if v is not None else None for v in values]}


def _episode_stats(eps: list[dict]) -> dict:
    """Means over the episodes of one seed (quality metrics over the episodes where they are defined)."""
    out = {
        "episodes": len(eps),
        "success_rate": float(np.mean([e["success"] for e in eps])),
        "mean_angle": float(np.mean([e["angle"] for e in eps])),
        "episode_length": float(np.mean([e["length"] for e in eps])),
    }
    for k in QUALITY:
        vals = [e[k] for e in eps if math.isfinite(e[k])]
        out[k] = float(np.mean(vals)) if vals else float("nan")
        out[f"{k}_episodes"] = len(vals)
        succ = [e[k] for e in eps if e["success"] and math.isfinite(e[k])]
        out[f"{k}_success"] = float(np.mean(succ)) if succ else float("nan")
    return out


def aggregate(per_seed: list[list[dict]], objects: list[str]) -> dict:
    """Split statistics from the episodes of each seed: mean ± std over seeds, per object and overall."""
    keys = [*METRICS, *(f"{k}_success" for k in QUALITY)]

    def block(seed_eps: list[list[dict]]) -> dict:
        stats = [_episode_stats(e) for e in seed_eps]
        out = {k: _mean_std([s[k] for s in stats]) for k in keys}
        out["episodes_per_seed"] = [s["episodes"] for s in stats]
        for k in QUALITY:
            out[f"{k}_defined_per_seed"] = [s[f"{k}_episodes"] for s in stats]
        return out

    res = block(per_seed)
    res["per_object"] = {
        o: block([[e for e in eps if e["object"] == o] for eps in per_seed]) for o in objects
    }
    return res


# ---- provenance --------------------------------------------------------------------------------------------
def _sha256(path: str) -> str | None:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError:
        return None


def _git(*args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def provenance(device: str) -> dict:
    """Git commit (and whether tracked files differ from it), device, library versions, time of the run."""
    versions = {}
    for lib in LIBRARIES:
        try:
            versions[lib] = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            versions[lib] = None
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    name = (
        torch.cuda.get_device_name(torch.device(device))
        if device.startswith("cuda")
        else platform.processor()
    )
    return {
        "git_commit": _git("rev-parse", "HEAD"),
        "git_dirty": None if dirty is None else bool(dirty),
        "device": device,
        "device_name": name or platform.machine(),
        "python": platform.python_version(),
        "versions": versions,
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": _COMMAND,
    }


_COMMAND: list[str] | None = None  # set by main(): the JSON records the command line of CLI runs


# ---- the evaluation ----------------------------------------------------------------------------------------
def resolve_checkpoint(path: str | os.PathLike) -> tuple[Path, Path]:
    """(checkpoint file, run folder) for a run folder or a checkpoint path."""
    p = Path(path)
    ckpt = p / "checkpoint.pt" if p.is_dir() else p
    if not ckpt.is_file():
        raise SystemExit(f"{path}: no checkpoint (expected a run folder with checkpoint.pt, or a .pt file)")
    return ckpt, ckpt.parent


def _split_objects(task: str, split: str, root: str, only: tuple[str, ...]) -> list[str]:
    from dexmani_warp.objects.loader import load_manifest

    names = [e.name for e in load_manifest(task_spec(task).objects, split, root or None)]
    return [n for n in names if n in only] if only else names


def evaluate_run(run_dir_or_ckpt: str | os.PathLike, cfg: EvalConfig | None = None) -> dict:
    """Evaluate the checkpoint of a train/run.py run by the protocol of ``cfg``; writes and returns the JSON.

    Returns the dict written to ``eval_<tag>.json``: ``run`` (what was evaluated), ``settings``,
    ``provenance``, ``results[policy][split]`` (mean ± std over seeds of every metric, overall and
    ``per_object``, with the counts of episodes not counted) and ``landscape`` (or None).
    """
    from dexmani_warp.tasks import make_env, task_cfg
    from tqdm import tqdm

    cfg = cfg or EvalConfig()
    torch.set_num_threads(min(torch.get_num_threads(), 4))
    ckpt, run_dir = resolve_checkpoint(run_dir_or_ckpt)
    tag = cfg.resolved_tag
    out = Path(cfg.out) if cfg.out else run_dir / f"eval_{tag}.json"
    check_out(out, cfg.overwrite)  # before the checkpoint is read or an env built
    device = cfg.device or ("cuda" if torch.cuda.is_available() else "cpu")
    asm = TrainingAssembly(ckpt, device, cfg.prior)
    env_kw = asm.env_overrides()
    if cfg.episode_length:
        env_kw["episode_length"] = cfg.episode_length
    episode_length = task_cfg(asm.task, **{k: v for k, v in env_kw.items() if k != "sim"}).episode_length
    objects = {}
    for split in cfg.splits:
        objects[split] = _split_objects(asm.task, split, env_kw["objects_root"], cfg.objects)
        if not objects[split]:
            raise SystemExit(f"--objects {','.join(cfg.objects)}: none of them in {asm.task}/{split}")
    num_envs = cfg.num_envs or (4096 if device.startswith("cuda") else 4)
    E = cfg.episodes_per_object
    groups = {s: _groups(objects[s], num_envs) for s in cfg.splits}
    modes = ["mean", "sample"] if cfg.policy == "both" else [cfg.policy]
    seeds = [cfg.seed_base + i for i in range(cfg.seeds)]
    worlds = {(s, gi): world_count(E, len(g), num_envs) for s in cfg.splits for gi, g in enumerate(groups[s])}
    total = (
        len(seeds)
        * len(modes)
        * episode_length
        * sum(-(-E // (worlds[(s, gi)] // len(g))) for s in cfg.splits for gi, g in enumerate(groups[s]))
    )  # control steps at most: the largest world quota x the episode length, per env
    pieces = [(worlds[(s, gi)], len(g)) for s in cfg.splits for gi, g in enumerate(groups[s])]
    # env-steps at most (every world of every env stepped to its largest quota)
    env_steps = len(seeds) * len(modes) * episode_length * sum(w * -(-E // (w // k)) for w, k in pieces)
    partial = Partial(out, _fingerprint(cfg, ckpt, device, num_envs, episode_length), cfg.overwrite)
    if device == "cpu":
        hours = env_steps / CPU_ENV_STEPS_PER_S / 3600
        if hours > 0.25:
            print(
                f"[evaluate] NOTE: {E} episodes per object x {len(seeds)} seed(s) x {len(modes)} policy(ies) "
                f"on the CPU: up to {env_steps:,} env-steps, about {hours:.1f} h at ~{CPU_ENV_STEPS_PER_S} "
                f"env-steps/s; each finished rollout is kept in {partial.path} (the same command continues "
                "there); for a quick look: --episodes-per-object 2 --seeds 1"
            )
    bar = tqdm(total=total, desc=f"eval {run_dir.name}", unit="step", disable=not cfg.progress)
    results: dict = {}
    counts: dict = {}
    landscape = partial.landscape
    for mode in modes:
        results[mode] = {}
        for split in cfg.splits:
            per_seed: list[list[dict]] = []
            for seed in seeds:
                eps: list[dict] = []
                for gi, group in enumerate(groups[split]):
                    env_seed = seed + 7919 * gi
                    key = f"{mode}/{split}/{seed}/{gi}"
                    if key in partial.pieces:  # finished by an earlier, interrupted run of these settings
                        eps += partial.pieces[key]["episodes"]
                        counts[key] = partial.pieces[key]["counts"]
                        continue
                    bar.set_postfix_str(f"{mode} {split} seed {seed} objects {gi + 1}/{len(groups[split])}")
                    env = make_env(
                        asm.task, asm.hand, worlds[(split, gi)], device, split=split, objects=tuple(group),
                        seed=env_seed, **env_kw,
                    )  # fmt: skip
                    step_env = asm.wrap(env)
                    torch.manual_seed(env_seed)  # sampled actions
                    if asm.guidance is not None:  # the guidance's candidate noise
                        asm.guidance.generator = torch.Generator(device=device).manual_seed(env_seed)
                    # the landscape: in the first policy's rollouts, until a state with guidance turns up
                    if landscape is None and cfg.landscape and mode == modes[0] and _has_landscape(asm):
                        meta = {"split": split, "seed": seed, "policy": mode}
                        meta.update(
                            objects=list(env.scene.object_names), world_object=env.world_object.tolist()
                        )
                        probe = LandscapeProbe(
                            asm.guidance,
                            asm.runner_cfg["actor"],
                            cfg.landscape_candidates,
                            cfg.landscape_grid,
                            env_seed,
                            meta,
                        )
                    else:
                        probe = None
                    ep, cnt = rollout(
                        env, step_env, asm.act(mode), E, quality=cfg.quality, probe=probe, bar=bar
                    )
                    if probe is not None:
                        landscape = probe.result
                    eps += ep
                    counts[key] = cnt
                    partial.add(key, ep, cnt, landscape)
                    del env, step_env
                per_seed.append(eps)
            results[mode][split] = aggregate(per_seed, objects[split])
            results[mode][split]["not_counted"] = {
                k: sum(c[k] for key, c in counts.items() if key.startswith(f"{mode}/{split}/"))
                for k in ("finished_past_quota", "in_progress_at_end")
            }
    bar.close()
    settings = dataclasses.asdict(cfg)
    settings.pop("overwrite")
    settings.update(
        tag=tag,
        device=device,
        num_envs=num_envs,
        episode_length=episode_length,
        control_hz=_control_hz(env_kw),
        seed_values=seeds,
        env_seed="seed + 7919 * object group",
        objects=objects,
        object_groups=groups,
        env_overrides={
            k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v) for k, v in env_kw.items()
        },
        rollouts=counts,
    )
    report = {
        "format": FORMAT,
        "run": asm.describe(),
        "settings": settings,
        "provenance": provenance(device),
        "results": results,
        "landscape": landscape,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out, _jsonable(report), indent=1)
    partial.remove()
    report["path"] = str(out)
    return report


#: env-steps per second assumed for the CPU estimate: Rotate Object, 38 worlds, 0.35 s per control step on a
#: 2-core VM shared with training runs (2026-12-22); the estimate only says whether to expect minutes or days
CPU_ENV_STEPS_PER_S = 100


def check_out(out: Path, overwrite: bool) -> None:
    """The JSON path can be written and holds no earlier evaluation (unless ``overwrite``); SystemExit."""
    from dexmani_warp.runs import OutputError, check_writable

    if out.is_dir():
        raise SystemExit(f"[evaluate] --out {out}: is a folder, not a JSON file")
    if out.exists() and not overwrite:
        raise SystemExit(
            f"[evaluate] {out}: exists (an earlier evaluation); pass --overwrite to replace it, or --tag / "
            "--out for another file"
        )
    try:
        check_writable(out.parent)
    except OutputError as err:
        raise SystemExit(f"[evaluate] {err}") from None


def _fingerprint(cfg: EvalConfig, ckpt: Path, device: str, num_envs: int, episode_length: int) -> dict:
    """What decides the rollouts' results: a partial file of another fingerprint is never continued."""
    d = dataclasses.asdict(cfg)
    for k in ("progress", "out", "overwrite", "tag"):
        d.pop(k)
    d.update(device=device, num_envs=num_envs, episode_length=episode_length, checkpoint=_sha256(str(ckpt)))
    return _jsonable(d)


class Partial:
    """The finished rollouts of an evaluation, kept beside its JSON (``eval_<tag>.partial.json``, atomic
    after every rollout) until the JSON is written: a killed evaluation continues where it stopped when the
    same command runs again. A partial file of other settings or of another checkpoint is refused (one
    line) unless ``overwrite``, which starts again."""

    def __init__(self, out: Path, fingerprint: dict, overwrite: bool):
        import json

        self.path = out.with_name(out.stem + ".partial.json")
        self.fingerprint = fingerprint
        self.pieces: dict = {}
        self.landscape = None
        if not self.path.exists():
            return
        try:
            data = json.loads(self.path.read_text())
            same = data.get("fingerprint") == fingerprint
        except (OSError, ValueError) as err:
            if not overwrite:
                msg = f"[evaluate] {self.path}: unreadable partial results ({err}); --overwrite starts again"
                raise SystemExit(msg) from None
            return
        if not same:
            if not overwrite:
                raise SystemExit(
                    f"[evaluate] {self.path}: partial results of other settings or another checkpoint; pass "
                    "--overwrite to start again"
                )
            return
        self.pieces, self.landscape = data["pieces"], data.get("landscape")
        print(f"[evaluate] continuing {self.path}: {len(self.pieces)} rollout(s) already done")

    def add(self, key: str, episodes: list[dict], counts: dict, landscape) -> None:
        import json

        self.pieces[key] = {"episodes": episodes, "counts": counts}
        self.landscape = landscape
        data = {"format": FORMAT + "/partial", "fingerprint": self.fingerprint, "pieces": self.pieces}
        data["landscape"] = landscape
        atomic_write_text(self.path, json.dumps(data, default=_plain))  # NaN kept (read back as NaN)

    def remove(self) -> None:
        if self.path.exists():
            self.path.unlink()


def _plain(x):
    """json default: numpy scalars and arrays as Python values."""
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON-serialisable: {type(x).__name__}")


def _has_landscape(asm: TrainingAssembly) -> bool:
    g = asm.guidance
    return g is not None and g.cfg.descriptor == "manipulability" and g.prior is not None


def world_count(episodes: int, objects: int, num_envs: int) -> int:
    """Worlds of an env holding ``objects`` objects: the fewest that keep the largest per-world quota as small
    as ``num_envs`` worlds would (q = ceil(episodes x objects / num_envs) episodes per world at most), e.g.
    1000 episodes x 10 caps on 4096 worlds: q = 3, so 10 x 334 = 3340 worlds; never more than the episodes."""
    if not 1 <= objects <= num_envs:
        raise ValueError(f"world_count: {objects} objects do not fit {num_envs} worlds (one each at least)")
    q = -(-episodes * objects // num_envs)
    while objects * -(-episodes // q) > num_envs:  # rounding up per object can pass num_envs: one more each
        q += 1
    return objects * -(-episodes // q)


def _groups(names: list[str], num_envs: int) -> list[list[str]]:
    """Objects in near-equal groups of at most ``num_envs`` (each object needs at least one world)."""
    k = max(1, -(-len(names) // num_envs))
    return [list(g) for g in np.array_split(np.array(names, dtype=object), k)]


def _control_hz(env_kw: dict) -> float:
    from dexmani_warp.tasks.cfg import SimCfg

    return float(env_kw.get("sim", SimCfg()).control_hz)


def _jsonable(x):
    """NaN / Inf -> None (strict JSON), tuples -> lists, numpy scalars -> Python."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


# ---- CLI ---------------------------------------------------------------------------------------------------
def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    d = EvalConfig()
    p.add_argument("run", help="run folder of train/run.py (with checkpoint.pt) or a checkpoint file")
    p.add_argument(
        "--summarize-partial",
        action="store_true",
        help="print what the interrupted evaluation of these settings finished (its eval_<tag>.partial.json; "
        "the checkpoint is not needed) and evaluate nothing",
    )
    p.add_argument(
        "--episodes-per-object", type=int, default=d.episodes_per_object, help="per object and seed"
    )
    p.add_argument("--seeds", type=int, default=d.seeds, help="evaluation seeds (mean ± std over them)")
    p.add_argument("--seed-base", type=int, default=d.seed_base, help="seed i is TaskCfg.seed = base + i")
    p.add_argument("--policy", choices=POLICIES, default=d.policy, help="mean action (paper), sampled, both")
    p.add_argument("--splits", default=",".join(d.splits), help="comma list of seen, unseen")
    add_num_envs(p, None, "per env (default: 4096 CUDA, 4 CPU)")
    add_device(p)
    p.add_argument("--episode-length", type=int, default=None, help="control steps (default: the run's)")
    p.add_argument("--objects", default="", help="comma list of object names to evaluate (default: all)")
    p.add_argument("--prior", default=None, help="frozen prior .pt, if the one in the checkpoint moved")
    p.add_argument("--tag", default=None, help="writes eval_<tag>.json (default: <episodes>x<seeds>)")
    p.add_argument("--out", default=None, help="JSON path (default: <run folder>/eval_<tag>.json)")
    p.add_argument("--no-quality", action="store_true", help="skip TCI / LDLJ / SPARC")
    p.add_argument("--no-landscape", action="store_true", help="skip the energy landscape (DexMani)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an existing eval_<tag>.json (default: refuse it)"
    )
    from dexmani_warp.cli import add_verbose_flag

    add_verbose_flag(p)
    return p.parse_args(argv)


def config_from_args(a: argparse.Namespace) -> EvalConfig:
    try:
        return EvalConfig(
            episodes_per_object=a.episodes_per_object,
            seeds=a.seeds,
            seed_base=a.seed_base,
            policy=a.policy,
            splits=tuple(s for s in a.splits.split(",") if s),
            num_envs=a.num_envs,
            device=a.device,
            episode_length=a.episode_length,
            objects=tuple(o for o in a.objects.split(",") if o),
            prior=a.prior,
            tag=a.tag,
            out=a.out,
            quality=not a.no_quality,
            landscape=not a.no_landscape,
            overwrite=a.overwrite,
        )
    except ValueError as err:
        raise SystemExit(f"[evaluate] {err}") from None


def _fmt(stats: dict, key: str, scale: float = 1.0, nd: int = 3) -> str:
    m, sd = stats[key]["mean"], stats[key]["std"]
    if m is None:
        return "n/a"
    return f"{m * scale:.{nd}f}" + (f" ± {sd * scale:.{nd}f}" if sd is not None else "")


def partial_results(path: Path) -> dict:
    """What an evaluation cut short measured, from its ``eval_<tag>.partial.json`` (no checkpoint needed):
    ``{policy: {split: aggregate(...) | {"seeds": [...]}}}`` over the evaluation seeds whose rollouts are all
    in the file (a seed counts when it holds as many finished rollouts as the most complete seed of its
    split; a rollout still running when the evaluation stopped is not in the file)."""
    import json

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise SystemExit(f"[evaluate] {path}: cannot read partial results ({err})") from None
    if not str(data.get("format", "")).endswith("/partial") or "pieces" not in data:
        raise SystemExit(f"[evaluate] {path}: not a partial evaluation (format {data.get('format')!r})")
    rollouts: dict = {}  # (policy, split) -> seed -> group -> episodes
    for key, piece in data["pieces"].items():
        mode, split, seed, group = key.split("/")
        rollouts.setdefault((mode, split), {}).setdefault(int(seed), {})[int(group)] = piece["episodes"]
    out: dict = {}
    for (mode, split), seeds in sorted(rollouts.items()):
        most = max(len(groups) for groups in seeds.values())
        done = sorted(s for s, groups in seeds.items() if len(groups) == most)
        per_seed = [[e for g in sorted(seeds[s]) for e in seeds[s][g]] for s in done]
        objects = sorted({e["object"] for eps in per_seed for e in eps})
        out.setdefault(mode, {})[split] = aggregate(per_seed, objects) | {"seeds": done}
    return out


def summary_lines(report: dict) -> list[str]:
    """One line per (policy, split): success mean ± std over seeds and the quality metrics."""
    lines = []
    r = report["run"]
    for mode, splits in report["results"].items():
        for split, s in splits.items():

            def f(*a, s=s):
                return _fmt(s, *a)

            lines.append(
                f"[eval] {r['task']}/{r['hand']} {r['method']} {split} ({mode} action): success "
                f"{f('success_rate', 100, 1)} % | angle {f('mean_angle', 1, 2)} rad | length "
                f"{f('episode_length', 1, 1)} | TCI {f('tci')} | LDLJ {f('ldlj', 1, 2)} | SPARC "
                f"{f('sparc', 1, 2)} ({sum(s['episodes_per_seed'])} episodes)"
            )
    return lines


def main(argv=None) -> int:
    global _COMMAND
    _COMMAND = ["train/evaluate.py", *(sys.argv[1:] if argv is None else argv)]
    a = parse_args(argv)
    from dexmani_warp.cli import quiet_startup

    quiet_startup(a.verbose)
    if a.summarize_partial:
        cfg = config_from_args(a)
        path = Path(cfg.out).with_suffix(".partial.json") if cfg.out else None
        path = path or Path(a.run) / f"eval_{cfg.resolved_tag}.partial.json"
        for mode, splits in partial_results(path).items():
            for split, st in splits.items():
                print(
                    f"[eval] {path}: {split} ({mode} action), seeds {st['seeds']}: success "
                    f"{_fmt(st, 'success_rate', 100, 1)} % | angle {_fmt(st, 'mean_angle', 1, 2)} rad | TCI "
                    f"{_fmt(st, 'tci')} | LDLJ {_fmt(st, 'ldlj', 1, 2)} | SPARC {_fmt(st, 'sparc', 1, 2)} "
                    f"({sum(st['episodes_per_seed'])} episodes)"
                )
        return 0
    rep = evaluate_run(a.run, config_from_args(a))
    for line in summary_lines(rep):
        print(line)
    print(f"[eval] wrote {rep['path']}")
    return 0


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))
