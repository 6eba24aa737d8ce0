"""How much of the next control step's turn can any advice of this kind predict? The ceiling of the signal.

    python bench/signal_ceiling.py results/<probe>/states.npz --json ceiling.json

Reads the states that ``bench/guidance_signal.py --states-out`` wrote (exact replicas, each state's K + 1
candidates with the turn Δθ each made) and trains small energies on them, robot data only, as the human prior
would be trained if the robot's own turns were its labels: one listwise InfoNCE per state over its valid
candidates, with soft targets softmax(Δθ / T) (T: the median within-state std of Δθ of the training states).
Rungs, each a different input per candidate:

- ``a_m_eq9``: m_t, d and the Eq. 9 direction v_hat with u = q_tar - q (what the shipped guidance reads);
- ``b_m_local``: m_t, d and the local direction (u at the human windows' fingertip travel);
- ``c_kinematic``: the kinematic cue: touching contact points p, their predicted moves J u, contact set, d;
- ``d_actions``: q, a0 and the perturbation xi, no manipulability bottleneck.

Held out by object (folds over the objects: every object is tested once, by a model that never saw it) and by
episode (a share of the training objects' groups, whose worlds and episodes the model never saw). Per rung:
Spearman(-E, Δθ) and its pick's gain over the candidates' mean [rad], over held-out states, mean ± standard
error over states, and the spread over training seeds; beside them the same figures of the probe's own
scores (the human prior's energy, greedy-M, random, the kinematic rule) on the same states. How to read it:
(a) fails where (c) and (d) succeed: the representation or candidate model is the limit; (a) succeeds where
the human prior does not: the transfer from human to robot is; (d) fails: the turn of the next control step
is not predictable from the state.

``bias``: for each score's pick, the cosine of the bias b = clip(a* - a0, b_max) with the least-squares
gradient of Δθ over the state's perturbations (g = pinv(Xi) (Δθ_k - Δθ_0)), for the argmin and for a
softmin-weighted b = clip(sum_k w_k xi_k) with w = softmax(-(E - min E) / (tau std E)).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import torch
from stats import mean_sem  # bench/stats.py

from dexmani_warp import results as R

RUNGS = ("a_m_eq9", "b_m_local", "c_kinematic", "d_actions")
PROBE_SCORES = ("energy_target", "energy_local", "greedy_m_target", "greedy_m_local", "kinematic", "random")
PROBE_SCORES += ("realized_contacts",)
HIDDEN = 64  # units per hidden layer of a rung's energy: ~10^3 states x 9 candidates train it in seconds


def load_states(paths: list[str]) -> dict[str, np.ndarray]:
    """Concatenate the probe's npz files (object ids kept per file: file i's objects become i * 1000 + id)."""
    parts = []
    for i, path in enumerate(paths):
        try:
            with np.load(path) as f:
                d = {k: f[k] for k in f.files}
        except (OSError, ValueError) as err:
            raise SystemExit(f"{path}: not a probe states file ({err})") from None
        missing = {"dtheta", "valid", "xi", "object", "group"} - set(d)
        if missing:
            raise SystemExit(f"{path}: no {sorted(missing)} (write it with guidance_signal.py --states-out)")
        d["object"] = d["object"].astype(np.int64) + 1000 * i
        d["group"] = d["group"].astype(np.int64) + 1000 * i
        parts.append(d)
    keys = set.intersection(*(set(p) for p in parts))
    return {k: np.concatenate([p[k] for p in parts]) for k in sorted(keys)}


def features(st: dict[str, np.ndarray], rung: str) -> np.ndarray:
    """[S, C, F] float32 input of one rung per candidate."""
    S, C = st["dtheta"].shape
    rep = lambda x: np.broadcast_to(x.reshape(S, 1, -1), (S, C, x.reshape(S, -1).shape[1]))  # noqa: E731
    act = st["active"].astype(np.float32)
    if rung == "a_m_eq9":
        parts = [rep(st["m"]), rep(st["d"]), st["v_target"]]
    elif rung == "b_m_local":
        parts = [rep(st["m"]), rep(st["d"]), st["v_local"]]
    elif rung == "c_kinematic":
        p = st["p"] * act[..., None]
        ju = st["Ju"] * act[:, None, :, None]
        parts = [rep(p), ju.reshape(S, C, 15), rep(act), rep(st["d"])]
    elif rung == "d_actions":
        parts = [rep(st["q"]), rep(st["a0"]), st["xi"]]
    else:
        raise ValueError(f"rung: expected one of {RUNGS}, got {rung!r}")
    return np.concatenate(parts, -1).astype(np.float32)


def _spearman(x, y) -> float:
    from scipy.stats import spearmanr

    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(spearmanr(x, y).statistic)


def per_state(score: np.ndarray, dtheta: np.ndarray, valid: np.ndarray, rand: np.ndarray) -> dict:
    """Spearman(-score, Δθ), gain of the argmin over the mean and over a random pick, per state [S]."""
    out = {"spearman": [], "gain_vs_mean": [], "gain_vs_random": []}
    for s in range(score.shape[0]):
        idx = np.flatnonzero(valid[s])
        pick, rpick = idx[np.argmin(score[s, idx])], idx[np.argmin(rand[s, idx])]
        out["spearman"].append(_spearman(-score[s, idx], dtheta[s, idx]))
        out["gain_vs_mean"].append(dtheta[s, pick] - dtheta[s, idx].mean())
        out["gain_vs_random"].append(dtheta[s, pick] - dtheta[s, rpick])
    return {k: np.asarray(v) for k, v in out.items()}


def train_energy(x: np.ndarray, dtheta: np.ndarray, valid: np.ndarray, seed: int, epochs: int,
                 val: np.ndarray) -> torch.nn.Module:  # fmt: skip
    """A small MLP energy [S, C, F] -> [S, C] by listwise InfoNCE with soft targets softmax(Δθ / T); the
    epoch with the best mean Spearman on the ``val`` states (bool [S]) is kept."""
    torch.manual_seed(seed)
    mu, sd = x[~val].reshape(-1, x.shape[-1]).mean(0), x[~val].reshape(-1, x.shape[-1]).std(0) + 1e-6
    X = torch.as_tensor((x - mu) / sd)
    Y, V = torch.as_tensor(dtheta, dtype=torch.float32), torch.as_tensor(valid)
    std = np.array([dtheta[s, valid[s]].std() for s in np.flatnonzero(~val)])
    T = float(np.median(std[std > 0])) if (std > 0).any() else 1.0
    target = torch.softmax(torch.where(V, Y / T, -torch.inf), -1)
    h = HIDDEN
    net = torch.nn.Sequential(torch.nn.Linear(X.shape[-1], h), torch.nn.ELU(), torch.nn.Linear(h, h),
                              torch.nn.ELU(), torch.nn.Linear(h, 1))  # fmt: skip
    net.mu, net.sd = mu, sd
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)
    tr = torch.as_tensor(~val)
    best, best_state = -np.inf, None
    for ep in range(epochs):
        e = net(X).squeeze(-1)
        logp = torch.log_softmax(torch.where(V, -e, -torch.inf), -1)
        loss = -(target * torch.where(V, logp, 0.0)).sum(-1)[tr].mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        if ep % 10 == 9 and val.any():
            with torch.no_grad():
                ev = net(X[torch.as_tensor(val)]).squeeze(-1).numpy()
            sp = np.nanmean(per_state(ev, dtheta[val], valid[val], np.zeros_like(ev))["spearman"])
            if sp > best:
                best, best_state = sp, {k: v.clone() for k, v in net.state_dict().items()}
    if best_state is not None:
        net.load_state_dict(best_state)
    return net


def energy_of(net, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return net(torch.as_tensor((x - net.mu) / net.sd)).squeeze(-1).numpy()


def cross_validate(st: dict, rung: str, seeds: int, folds: int, epochs: int, episode_share: float):
    """-> per seed: (held-out-object energies [S, C], held-out-episode mask [S], their energies [S, C])."""
    objs = np.unique(st["object"])
    rng = np.random.default_rng(0)
    fold_of = {o: i % folds for i, o in enumerate(rng.permutation(objs))}
    fold = np.array([fold_of[o] for o in st["object"]])
    groups = np.unique(st["group"])
    ep_groups = set(rng.choice(groups, max(1, int(episode_share * groups.size)), replace=False).tolist())
    held_ep = np.array([g in ep_groups for g in st["group"]])
    x = features(st, rung)
    out = []
    for seed in range(seeds):
        e_obj = np.zeros(st["dtheta"].shape, np.float32)
        e_ep = np.zeros(st["dtheta"].shape, np.float32)
        for f in range(folds):
            test = fold == f
            train = ~test & ~held_ep
            if not train.any() or not test.any():
                continue
            vrng = np.random.default_rng(seed)
            val = np.zeros(st["dtheta"].shape[0], bool)
            val[np.flatnonzero(train)] = vrng.random(train.sum()) < 0.15
            idx = train | val
            net = train_energy(x[idx], st["dtheta"][idx], st["valid"][idx], seed, epochs, val[idx])
            e_obj[test] = energy_of(net, x[test])
            ep = held_ep & ~test
            e_ep[ep] = energy_of(net, x[ep])
        out.append((e_obj, held_ep, e_ep))
    return out


def bias_cosines(st: dict, score: np.ndarray, b_max: float, taus=(0.1, 0.3, 1.0)) -> dict:
    """Cosine of the bias with the least-squares gradient of Δθ over the perturbations, per state."""
    xi, dt, V = st["xi"], st["dtheta"], st["valid"]
    res = {"argmin": [], **{f"softmin_{t:g}": [] for t in taus}}
    for s in range(xi.shape[0]):
        idx = np.flatnonzero(V[s])
        others = idx[idx > 0]
        if others.size < 2 or not V[s, 0]:
            continue
        g = np.linalg.pinv(xi[s, others]) @ (dt[s, others] - dt[s, 0])
        if not np.linalg.norm(g) > 0:
            continue
        e = score[s, idx]

        def cos(b, g=g):
            n = np.linalg.norm(b)
            return float(b @ g / (n * np.linalg.norm(g))) if n > 0 else 0.0

        res["argmin"].append(cos(np.clip(xi[s, idx[np.argmin(e)]], -b_max, b_max)))
        for t in taus:
            w = np.exp(-(e - e.min()) / (t * (e.std() + 1e-12)))
            res[f"softmin_{t:g}"].append(cos(np.clip((w / w.sum()) @ xi[s, idx], -b_max, b_max)))
    return {k: mean_sem(v) for k, v in res.items()}


def summarize(per: dict) -> dict:
    return {k: mean_sem(v) for k, v in per.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("states", nargs="+", help="states.npz files of bench/guidance_signal.py --states-out")
    ap.add_argument("--seeds", type=int, default=3, help="training seeds per rung (3)")
    ap.add_argument("--folds", type=int, default=5, help="folds over the objects (5; at most the objects)")
    ap.add_argument("--epochs", type=int, default=200, help="full-batch epochs per model (200)")
    ap.add_argument("--episode-share", type=float, default=0.2, help="groups held out as unseen episodes")
    ap.add_argument("--b-max", type=float, default=0.1, help="the bias clip (GuidanceConfig.b_max)")
    ap.add_argument("--json", default=None, help="write the figures here")
    ap.add_argument("--out", default=None,
                    help="also record them as FOLDER/result.json (kind signal_ceiling)")  # fmt: skip
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    st = load_states(args.states)
    S = st["dtheta"].shape[0]
    n_obj = np.unique(st["object"]).size
    folds = min(args.folds, n_obj)
    if S < 10 or folds < 2:
        raise SystemExit(f"{args.states}: {S} states of {n_obj} objects; the ceiling needs >= 10 and >= 2")
    V, dt, rand = st["valid"], st["dtheta"], st["score_random"]
    res: dict = {"states": int(S), "objects": int(n_obj), "folds": folds, "settings": vars(args)}
    res["probe"] = {k: summarize(per_state(st[f"score_{k}"], dt, V, rand)) for k in PROBE_SCORES}
    res["oracle_gain_vs_mean"] = mean_sem([dt[s, V[s]].max() - dt[s, V[s]].mean() for s in range(S)])
    res["rungs"] = {}
    for rung in RUNGS:
        runs = cross_validate(st, rung, args.seeds, folds, args.epochs, args.episode_share)
        by_seed = [summarize(per_state(e, dt, V, rand)) for e, _, _ in runs]
        ep = runs[0][1]
        by_seed_ep = [summarize(per_state(e[ep], dt[ep], V[ep], rand[ep])) for _, _, e in runs]
        pooled = summarize(per_state(np.mean([e for e, _, _ in runs], 0), dt, V, rand))
        res["rungs"][rung] = {
            "object_heldout": pooled, "episode_heldout": by_seed_ep[0],
            "seed_spread": {k: float(np.std([b[k]["mean"] for b in by_seed])) for k in pooled},
            "per_seed": [{k: b[k]["mean"] for k in b} for b in by_seed],
        }  # fmt: skip
        r = res["rungs"][rung]["object_heldout"]
        print(f"{rung:12s} Spearman {r['spearman']['mean']:+.3f} ± {r['spearman']['sem']:.3f}  gain "
              f"{1e3 * r['gain_vs_mean']['mean']:+.2f} ± {1e3 * r['gain_vs_mean']['sem']:.2f} mrad  "
              f"(held-out objects, {S} states)")  # fmt: skip
    for k in PROBE_SCORES:
        r = res["probe"][k]
        print(
            f"{k:18s} Spearman {r['spearman']['mean']:+.3f} ± {r['spearman']['sem']:.3f}  gain "
            f"{1e3 * r['gain_vs_mean']['mean']:+.2f} ± {1e3 * r['gain_vs_mean']['sem']:.2f} mrad"
        )
    res["bias"] = {k: bias_cosines(st, st[f"score_{k}"], args.b_max) for k in PROBE_SCORES}
    for k, v in res["bias"].items():
        print(f"bias cos with dΔθ/da, {k:18s} " + "  ".join(
            f"{n} {r['mean']:+.3f} ± {r['sem']:.3f}" for n, r in v.items()))  # fmt: skip
    if args.json:
        from dexmani_warp.atomic import atomic_write_json

        atomic_write_json(args.json, res, indent=1)
    if args.out:
        record(args, res)
    return 0


def record(args, res: dict) -> None:
    """``args.out``/result.json: one row per scorer (the rungs on held-out objects, the probe's scores)."""
    import json
    from pathlib import Path

    probe = Path(args.states[0]).with_name("signal.json")
    s = json.loads(probe.read_text())["settings"] if probe.exists() else {}
    base = {"task": s.get("task", "?"), "hand": s.get("hand", "?"), "protocol": s.get("protocol", "?"),
            "states": res["states"], "objects": res["objects"]}  # fmt: skip
    rows = []
    for name, r in res["rungs"].items():
        o, e = r["object_heldout"], r["episode_heldout"]
        rows.append(
            {
                **base,
                "scorer": name,
                "trained_on": "robot",
                **_figs(o),
                "episode_spearman": e["spearman"]["mean"],
                "seed_spread": r["seed_spread"]["spearman"],
            }
        )
    for name, o in res["probe"].items():
        rows.append({**base, "scorer": name, "trained_on": "human" if name.startswith("energy") else "—",
                     **_figs(o), "bias_cosine": res["bias"][name]["argmin"]["mean"]})  # fmt: skip
    date, time = R.now()
    R.write(args.out, {
        "schema": R.SCHEMA, "kind": "signal_ceiling", "topic": f"the ceiling of the signal on {base['task']}",
        "date": date, "time": time, "commit": R.git_commit(), "device": R.device_info("cpu"),
        "versions": R.versions(), "command": ["python bench/signal_ceiling.py " + " ".join(sys.argv[1:])],
        "settings": {k: v for k, v in vars(args).items() if k not in ("json", "out")}, "figures": rows,
    })  # fmt: skip


def _figs(r: dict) -> dict:
    return {f"{k}{sfx}": r[k][stat] for k in ("spearman", "gain_vs_mean", "gain_vs_random")
            for sfx, stat in (("", "mean"), ("_sem", "sem"))}  # fmt: skip


if __name__ == "__main__":
    from dexmani_warp.cli import run_main

    sys.exit(run_main(main))
