"""The ceiling of the guidance's signal (``bench/signal_ceiling.py``; the method is in its docstring):
small energies trained on the robot's own turns of the probe's states, held out by object and by episode,
beside the probe's own scores. ``ceiling`` returns the figures, ``figure_rows`` the rows of the record."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from dexmani_warp.benchmarks.stats import mean_sem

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


def score_gap(score: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """S(a0) - min over the valid candidates of S, per state [S] (+inf where a0 is invalid): what
    ``GuidanceConfig.min_gap`` compares."""
    s = np.where(valid, score, np.inf)
    return s[:, 0] - s.min(1)


def gated(st: dict, keys, gates) -> dict:
    """Per score key and gate G: the probe's figures on the states whose gap S(a0) - S(a*) is >= G (where a
    ``guidance.min_gap=G`` bias speaks) and on the rest, with their counts."""
    V, dt, rand = st["valid"], st["dtheta"], st["score_random"]
    out = {}
    for k in keys:
        score = st[f"score_{k}"]
        per = per_state(score, dt, V, rand)
        gap = score_gap(score, V)
        out[k] = {}
        for g in gates:
            above = gap >= g
            out[k][f"{g:g}"] = {
                side: {**{f: mean_sem(v[m]) for f, v in per.items()}, "states": int(m.sum())}
                for side, m in (("above", above), ("below", ~above))
            }
    return out


def ceiling(paths: list[str], seeds: int = 3, folds: int = 5, epochs: int = 200, episode_share: float = 0.2,
            b_max: float = 0.1, gates=()) -> dict:  # fmt: skip
    """The figures of the ceiling on the states of ``paths`` (states.npz of the probe); ``gates``: gaps G
    at which the human prior's scores are also split (``gated``)."""
    st = load_states(paths)
    S = st["dtheta"].shape[0]
    n_obj = np.unique(st["object"]).size
    folds = min(folds, n_obj)
    if S < 10 or folds < 2:
        raise SystemExit(f"{paths}: {S} states of {n_obj} objects; the ceiling needs >= 10 and >= 2")
    V, dt, rand = st["valid"], st["dtheta"], st["score_random"]
    res: dict = {"states": int(S), "objects": int(n_obj), "folds": folds}
    res["probe"] = {k: summarize(per_state(st[f"score_{k}"], dt, V, rand)) for k in PROBE_SCORES}
    res["oracle_gain_vs_mean"] = mean_sem([dt[s, V[s]].max() - dt[s, V[s]].mean() for s in range(S)])
    res["rungs"] = {}
    for rung in RUNGS:
        runs = cross_validate(st, rung, seeds, folds, epochs, episode_share)
        by_seed = [summarize(per_state(e, dt, V, rand)) for e, _, _ in runs]
        ep = runs[0][1]
        by_seed_ep = [summarize(per_state(e[ep], dt[ep], V[ep], rand[ep])) for _, _, e in runs]
        pooled = summarize(per_state(np.mean([e for e, _, _ in runs], 0), dt, V, rand))
        res["rungs"][rung] = {
            "object_heldout": pooled, "episode_heldout": by_seed_ep[0],
            "seed_spread": {k: float(np.std([b[k]["mean"] for b in by_seed])) for k in pooled},
            "per_seed": [{k: b[k]["mean"] for k in b} for b in by_seed],
        }  # fmt: skip
    res["bias"] = {k: bias_cosines(st, st[f"score_{k}"], b_max) for k in PROBE_SCORES}
    if gates:
        res["gates"] = gated(st, [k for k in PROBE_SCORES if k.startswith("energy")], gates)
    return res


def figure_rows(paths: list[str], res: dict) -> list[dict]:
    """One row per scorer (the rungs on held-out objects, the probe's scores); task, hand and protocol from
    the probe's signal.json beside the first states file."""
    probe = Path(paths[0]).with_name("signal.json")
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
    for name, by_gate in res.get("gates", {}).items():  # the states a min_gap gate keeps, and the rest
        for g, sides in by_gate.items():
            for side, sign in (("above", "≥"), ("below", "<")):
                r = sides[side]
                rows.append({**base, "scorer": f"{name}, gap {sign} {g}", "trained_on": "human",
                             "states": r["states"], **_figs(r)})  # fmt: skip
    return rows


def _figs(r: dict) -> dict:
    return {f"{k}{sfx}": r[k][stat] for k in ("spearman", "gain_vs_mean", "gain_vs_random")
            for sfx, stat in (("", "mean"), ("_sem", "sem"))}  # fmt: skip
