"""The candidate-energy landscape of one state (paper Fig. 4, right), probed during a rollout."""

from __future__ import annotations

import dataclasses
import math

import torch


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
            return [[finite_or_none(v) for v in row] for row in x.reshape(self.G, self.G).tolist()]

        picks = {"zero": {"s": 0.0, "t": 0.0, "off_plane": 0.0, "energy": finite_or_none(e_true[0])}}
        for m, a in pick.items():
            cs, ct = (float(x) for x in coords(a))
            off = float((a - base - cs * e1 - ct * e2).norm())
            picks[m] = {
                "s": cs,
                "t": ct,
                "off_plane": off,
                "energy": finite_or_none(e_true[int(draws[m].index[w])]),
            }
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
            "candidates": {"s": cs.tolist(), "t": ct.tolist(), "energy": [finite_or_none(v) for v in e_true]},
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


def finite_or_none(x) -> float | None:
    v = float(x)
    return v if math.isfinite(v) else None


def has_landscape(asm) -> bool:
    """Whether the policy of ``asm`` (a ``TrainingAssembly``) has a landscape: a manipulability guidance with
    an energy prior."""
    g = asm.guidance
    return g is not None and g.cfg.descriptor == "manipulability" and g.prior is not None
