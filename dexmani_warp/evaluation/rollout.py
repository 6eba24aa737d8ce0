"""The rollout of one env: fixed per-world quotas so that every object gets exactly its episodes, and the
per-episode records (success, angle, length, TCI, LDLJ, SPARC)."""

from __future__ import annotations

import numpy as np
import torch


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


def object_groups(names: list[str], num_envs: int) -> list[list[str]]:
    """Objects in near-equal groups of at most ``num_envs`` (each object needs at least one world)."""
    k = max(1, -(-len(names) // num_envs))
    return [list(g) for g in np.array_split(np.array(names, dtype=object), k)]
