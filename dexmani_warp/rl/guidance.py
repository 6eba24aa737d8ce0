"""Algorithm 1 (supplement §2.2): the energy-guided action bias b, and its ablations.

Per control step and env, with the base action a0 [N,A] in [-1,1]:

1. candidates  a_0 = a0,  a_k = clip(a0 + xi_k), xi_k ~ N(0, sigma_a^2 I), k = 1..K          [N,K+1,A]
2. q_tar(a) through the task's action scaling;  u = q_tar - q, or its local part (``displacement``) [N,K+1,D]
3. J at the evaluation point from the candidate-kinematics kernel; m(a), v_hat(a), valid from
   ``candidate_manipulability_change`` (contact positions p + J u, current contact set)
4. score S(a) (mode below); a* = argmin over valid candidates;  b = sg(clip_{b_max}(a* - a0))
5. b = 0 where no candidate is valid or fewer than ``min_contacts`` fingers touch, or (``min_gap`` > 0)
   where a* scores less than ``min_gap`` below a0: the bias speaks only where the ranking is decisive.

Modes (each changes only the bias, never the observation or the policy):
  ``energy``    S = E_theta(v_hat | z, m_t, d)            (DexMani; VTA-E with human-action descriptors)
  ``zero``      b = 0 (the residual's bias input carries nothing; the guidance is not evaluated)
  ``shuffled``  S = E_theta(v_hat | context of another env)       (context rolled by a random offset in [1,N))
  ``greedy-m``  S = d^T M_omega(a)^{-1} d, i.e. maximise the velocity transmission ratio about d
                (Chiu 1988: alpha_d = (d^T M^{-1} d)^{-1/2}), the instantaneous rotational manipulability.

The whole step is torch ops on the inputs' device plus one Warp launch: no host synchronisation
(no ``.item()``, no data-dependent shapes; masking by ``torch.where``/``gather``).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import torch

MODES = ("energy", "zero", "shuffled", "greedy-m")
DESCRIPTORS = ("manipulability", "human_action")
DISPLACEMENTS = ("target", "local")


@dataclass
class GuidanceConfig:
    """Hyper-parameters of the guidance (normalised action units unless stated)."""

    num_candidates: int = 8  # K perturbed candidates; a0 itself is candidate 0 (paper: 8, nine in all)
    # std of the candidate perturbation xi: 10 % of the half action range keeps the candidates local, a
    # one-step hint (the paper gives no value)
    sigma_a: float = 0.1
    b_max: float = 0.1  # |b| clip per action dimension: no further than a typical candidate step
    mode: str = "energy"  # one of MODES
    descriptor: str = "manipulability"  # or "human_action" (VTA-E: retargeted 20-d human joint angles)
    min_contacts: int = 2  # b = 0 when fewer fingers touch (M_omega degenerate)
    eps_m: float = 1e-3  # as the env's m_t and the human labels (docs/architecture.md, "Numerical defaults")
    lambda_g: float = 1e-4  # as the env's m_t and the human labels
    stationary: float = 1e-4  # |m(a) - m_t| (or |h(a) - h(q)|) below this: candidate invalid
    # the joint displacement u of Eq. 9: "target" = q_tar(a) - q, the whole distance to the absolute joint
    # target (40-90 mm of fingertip travel on LEAP + cap); "local" = the same direction scaled so that the
    # candidate's largest fingertip move (over the touching fingers) is ``local_travel``, the scale of the
    # 4-frame human windows the prior learned from. On 1,068 states of a PPO policy (LEAP + cap, CPU) the
    # energy ranks the turn at Spearman 0.167 +- 0.012 with "local" against 0.102 +- 0.013 with "target"
    # (docs/findings/2026-12-22_guidance-signal.md)
    displacement: str = "local"
    local_travel: float = 0.002  # [m] fingertip travel of a local candidate (human windows: about 2 mm)
    # b = 0 unless S(a0) - S(a*) >= min_gap (score units: the prior's energy, or greedy-m's d^T M^-1 d):
    # where the nine candidates score nearly alike the bias is noise to the residual (zero guidance led
    # DexMani and shuffled context at 0.59 M env-steps, docs/findings/2026-12-22_decisive-comparison.md);
    # 0 is the paper's rule, a bias wherever a candidate is valid
    min_gap: float = 0.0
    seed: int = 0  # the guidance draws from its own generator, so the mode never shifts the policy's RNG

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"GuidanceConfig.mode: {self.mode!r} is not one of {MODES}")
        if self.descriptor not in DESCRIPTORS:
            raise ValueError(f"GuidanceConfig.descriptor: {self.descriptor!r} is not one of {DESCRIPTORS}")
        if self.displacement not in DISPLACEMENTS:
            raise ValueError(
                f"GuidanceConfig.displacement: {self.displacement!r} is not one of {DISPLACEMENTS}"
            )
        for name in ("num_candidates", "sigma_a", "b_max", "local_travel"):
            if getattr(self, name) <= 0:
                raise ValueError(f"GuidanceConfig.{name}: must be > 0, got {getattr(self, name)}")
        if not self.min_gap >= 0:
            raise ValueError(f"GuidanceConfig.min_gap: must be >= 0, got {self.min_gap}")


# GuidanceConfig fields that ``--env guidance.FIELD=VALUE`` sets; the mode, descriptor and seed come from the
# run's --guidance, --method and --seed
OVERRIDABLE = (
    "num_candidates", "sigma_a", "b_max", "min_contacts", "displacement", "local_travel", "min_gap"
)  # fmt: skip


def guidance_overrides(
    items: list[str] | tuple[str, ...] = (), protocol: str = "default", settings: dict | None = None
) -> dict:
    """GuidanceConfig field overrides from the ``guidance.*`` entries of the protocol's settings and of
    ``items`` (``guidance.min_gap=0.05``, ``guidance.displacement=target``); a ValueError names a bad one."""
    from dataclasses import fields

    from dexmani_warp.tasks.cfg import merged_settings, parse_field

    types = {f.name: f.type for f in fields(GuidanceConfig)}
    out = {}
    for key, text in merged_settings(items, protocol, settings).items():
        grp, _, name = key.rpartition(".")
        if grp != "guidance":
            continue
        if name not in OVERRIDABLE:
            raise ValueError(
                f"--env {key}={text}: unknown guidance setting (guidance.*: {list(OVERRIDABLE)})"
            )
        out[name] = parse_field(f"--env {key}", text, types[name], f"GuidanceConfig.{name}")
    if out:
        GuidanceConfig(**out)  # the field checks, naming the field
    return out


@dataclass
class GuidanceContext:
    """Per-env inputs of one guidance step (all wrist frame)."""

    q: torch.Tensor  # [N,D] rad, current joint positions
    p: torch.Tensor  # [N,5,3] m, fingertip positions
    J: torch.Tensor  # [N,5,3,D] m/rad, fingertip Jacobians at q
    active: torch.Tensor  # [N,5] bool, finger in contact
    m: torch.Tensor  # [N,Dm] current descriptor: m_t [N,6] or retargeted human pose [N,20]
    d: torch.Tensor  # [N,3] unit task axis
    z: torch.Tensor | None  # [N,Z] visual-tactile feature (None for greedy-m / zero)


@dataclass
class GuidanceOutput:
    b: torch.Tensor  # [N,A] bias, clipped, zero where invalid
    candidates: torch.Tensor  # [N,K+1,A] candidate actions (index 0 = a0)
    score: torch.Tensor  # [N,K+1] score, +inf for invalid candidates
    valid: torch.Tensor  # [N,K+1] bool
    v_hat: torch.Tensor  # [N,K+1,Dd] unit descriptor-change directions
    index: torch.Tensor  # [N] int64 argmin
    has_guidance: torch.Tensor  # [N] bool: some candidate valid and >= min_contacts contacts


def local_displacement(u: torch.Tensor, J: torch.Tensor, active: torch.Tensor, travel: float) -> torch.Tensor:
    """u [N,K,D] rad scaled per candidate so that its largest fingertip move max_i |J_i u| over the touching
    fingers (all fingers where none touches) is at most ``travel`` [m]; J [N,5,3,D], active [N,5] bool."""
    tip = (J[:, None] @ u[:, :, None, :, None])[..., 0].norm(dim=-1)  # [N,K,5] m
    touching = active[:, None].expand_as(tip)
    pick = touching | ~touching.any(-1, keepdim=True)
    moved = torch.where(pick, tip, torch.zeros_like(tip)).amax(-1, keepdim=True)
    return (travel / moved.clamp_min(1e-9)).clamp(max=1.0) * u


def _default_manipulability() -> Callable:
    from dexmani_warp.manipulability import candidate_manipulability_change

    return candidate_manipulability_change


def unvech(m: torch.Tensor) -> torch.Tensor:
    """Mandel vech [...,6] -> symmetric [...,3,3]."""
    r = 2.0**-0.5
    a, b, c, xy, xz, yz = m.unbind(-1)
    rows = [
        torch.stack([a, r * xy, r * xz], -1),
        torch.stack([r * xy, b, r * yz], -1),
        torch.stack([r * xz, r * yz, c], -1),
    ]
    return torch.stack(rows, -2)


def sym3_eigh(A: torch.Tensor, sweeps: int = 6) -> tuple[torch.Tensor, torch.Tensor]:
    """Cyclic Jacobi eigen-decomposition of symmetric [...,3,3] -> (eigenvalues [...,3], V [...,3,3])."""
    V = torch.zeros_like(A) + torch.eye(3, dtype=A.dtype, device=A.device)
    for _ in range(sweeps):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            apq = A[..., p, q]
            zero = apq.abs() < 1e-30
            theta = (A[..., q, q] - A[..., p, p]) / (2.0 * torch.where(zero, torch.ones_like(apq), apq))
            sgn = torch.where(theta < 0, -torch.ones_like(theta), torch.ones_like(theta))
            t = torch.where(
                zero, torch.zeros_like(theta), sgn / (theta.abs() + torch.sqrt(theta * theta + 1.0))
            )
            c = 1.0 / torch.sqrt(t * t + 1.0)
            s = t * c
            one, nul = torch.ones_like(c), torch.zeros_like(c)
            rows = [[one, nul, nul], [nul, one, nul], [nul, nul, one]]
            rows[p][p], rows[q][q], rows[p][q], rows[q][p] = c, c, s, -s
            R = torch.stack([torch.stack(r, -1) for r in rows], -2)
            A = R.transpose(-1, -2) @ A @ R
            V = V @ R
    return torch.stack([A[..., 0, 0], A[..., 1, 1], A[..., 2, 2]], -1), V


class Guidance:
    """Energy-guided bias b (Algorithm 1) for one hand, one prior and one mode.

    Args:
        cfg: GuidanceConfig.
        prior: object with ``energy(v [N,K,Dd], z, m [N,Dm], d [N,3]) -> [N,K]`` (a ``FrozenPrior``); may be
            None for ``zero`` / ``greedy-m``.
        kinematics: callable ``q [N,K,D] -> (p [N,K,5,3], J [N,K,5,3,D])`` (``CandidateKinematics``).
        action_to_target: the task's action scaling ``a [...,A] -> q_tar [...,D]`` (broadcasting).
        manipulability: ``candidate_manipulability_change`` (default: ``dexmani_warp.manipulability``).
        retarget: VTA-E only: ``fingertips [...,5,3] -> human joint angles [...,20]``.
        generator: torch.Generator for the candidate noise (on the tensors' device); None = one of its own,
            seeded with ``cfg.seed`` on first use.
    """

    def __init__(
        self,
        cfg: GuidanceConfig,
        prior,
        kinematics: Callable,
        action_to_target: Callable,
        *,
        manipulability: Callable | None = None,
        retarget: Callable | None = None,
        generator: torch.Generator | None = None,
    ):
        self.cfg = cfg
        self.prior = prior
        self.kinematics = kinematics
        self.action_to_target = action_to_target
        self.manipulability = manipulability
        self.retarget = retarget
        self.generator = generator
        if cfg.mode in ("energy", "shuffled") and (prior is None or not getattr(prior, "has_energy", True)):
            raise ValueError(
                f"guidance mode {cfg.mode!r} needs a prior with an energy model (has_energy=True)"
            )
        if cfg.descriptor == "human_action" and retarget is None:
            raise ValueError("GuidanceConfig.descriptor='human_action' needs a retarget function")
        if cfg.descriptor == "human_action" and cfg.mode == "greedy-m":
            raise ValueError("greedy-m scores manipulability; it cannot use descriptor='human_action'")

    def __deepcopy__(self, memo):
        """Frozen and shared: rsl_rl deep-copies the actor config, which must keep this very object."""
        return self

    def _rng(self, device: torch.device) -> torch.Generator:
        if self.generator is None or self.generator.device != device:
            rank = int(os.environ.get("RANK", "0"))  # torchrun: independent candidate noise per process
            self.generator = torch.Generator(device=device).manual_seed(self.cfg.seed + 1000003 * rank)
        return self.generator

    def sample_candidates(self, a0: torch.Tensor) -> torch.Tensor:
        """a0 [N,A] -> [N,K+1,A]: a0 itself, then K clipped Gaussian perturbations."""
        n, a = a0.shape
        self._rng(a0.device)
        xi = torch.randn(
            n, self.cfg.num_candidates, a, device=a0.device, dtype=a0.dtype, generator=self.generator
        )
        return torch.cat([a0[:, None], (a0[:, None] + self.cfg.sigma_a * xi).clamp(-1.0, 1.0)], 1)

    def evaluation_point(self, ctx: GuidanceContext, q_tar: torch.Tensor) -> torch.Tensor:
        """The joints at which Eq. 9 evaluates candidate targets q_tar [N,K,D] -> [N,K,D] rad: q_tar itself
        (``displacement="target"``), or q + s u with u = q_tar - q and s = min(1, local_travel / max_i |J_i
        u|), the largest fingertip move taken over the touching fingers (over all fingers where none
        touches)."""
        if self.cfg.displacement == "target":
            return q_tar
        u = local_displacement(q_tar - ctx.q[:, None], ctx.J, ctx.active, self.cfg.local_travel)
        return ctx.q[:, None] + u

    def _descriptor_change(self, ctx: GuidanceContext, q_tar: torch.Tensor):
        """-> (m_a [N,K,Dd], v_hat [N,K,Dd], valid [N,K]) for candidate targets q_tar [N,K,D] (evaluated at
        ``evaluation_point``)."""
        q_tar = self.evaluation_point(ctx, q_tar)
        u = q_tar - ctx.q[:, None]
        p_cand, J_cand = self.kinematics(q_tar)
        if self.cfg.descriptor == "human_action":
            h = self.retarget(p_cand)  # [N,K,20]
            dh = h - ctx.m[:, None]
            norm = dh.norm(dim=-1, keepdim=True)
            return h, dh / (norm + 1e-8), norm[..., 0] >= self.cfg.stationary  # as the kernel's Eq. 9
        fn = self.manipulability or _default_manipulability()
        return fn(
            ctx.p,
            ctx.J,
            J_cand,
            u,
            ctx.active,
            m_t=ctx.m,
            eps_m=self.cfg.eps_m,
            lambda_g=self.cfg.lambda_g,
            stationary=self.cfg.stationary,
            validate=False,  # validation syncs with the host; inputs come from the simulator
        )

    def _score(self, ctx: GuidanceContext, m_a: torch.Tensor, v_hat: torch.Tensor) -> torch.Tensor:
        mode = self.cfg.mode
        if mode == "greedy-m":  # d^T M^-1 d = sum_i (V^T d)_i^2 exp(-lambda_i) with (lambda, V) = eig(log M)
            lam, V = sym3_eigh(unvech(m_a).double())  # Jacobi: no cuSOLVER info check, i.e. no host sync
            dv = torch.einsum("nkji,nj->nki", V, ctx.d.double())
            return (dv * dv * torch.exp(-lam)).sum(-1).float()
        z, m, d = ctx.z, ctx.m, ctx.d
        if mode == "shuffled":
            n = z.shape[0]
            shift = torch.randint(1, max(n, 2), (1,), device=z.device, generator=self.generator)
            perm = (torch.arange(n, device=z.device) + shift) % n  # never the env itself when n > 1
            z, m, d = z[perm], m[perm], d[perm]
        return self.prior.energy(v_hat, z, m, d)

    @torch.no_grad()
    def score(
        self, ctx: GuidanceContext, cand: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Scores of given candidate actions cand [N,K,A] under this guidance's mode (not ``zero``) ->
        (score [N,K] with +inf where invalid, valid [N,K] bool, v_hat [N,K,Dd])."""
        if self.cfg.mode == "zero":
            raise ValueError("guidance mode 'zero' scores nothing")
        self._rng(cand.device)
        q_tar = self.action_to_target(cand)
        m_a, v_hat, valid = self._descriptor_change(ctx, q_tar)
        enough = ctx.active.sum(-1) >= self.cfg.min_contacts
        valid = valid & enough[:, None]
        return torch.where(valid, self._score(ctx, m_a, v_hat).float(), torch.inf), valid, v_hat

    @torch.no_grad()
    def __call__(self, ctx: GuidanceContext, a0: torch.Tensor) -> GuidanceOutput:
        """One guidance step for base actions a0 [N,A] -> GuidanceOutput (b [N,A] etc.)."""
        a0 = a0.detach()
        cand = self.sample_candidates(a0)
        n, k1, a = cand.shape
        if self.cfg.mode == "zero":
            none = torch.zeros(n, k1, device=a0.device, dtype=torch.bool)
            inf = torch.full((n, k1), torch.inf, device=a0.device)
            v0 = torch.zeros(n, k1, ctx.m.shape[-1], device=a0.device)
            idx = torch.zeros(n, dtype=torch.long, device=a0.device)
            return GuidanceOutput(torch.zeros_like(a0), cand, inf, none, v0, idx, none[:, 0])
        score, valid, v_hat = self.score(ctx, cand)
        index = score.argmin(-1)
        a_star = cand.gather(1, index[:, None, None].expand(n, 1, a))[:, 0]
        has = valid.any(-1)
        if self.cfg.min_gap > 0:  # a0's score is +inf where a0 is invalid: any valid a* is decisive then
            best = score.gather(1, index[:, None])[:, 0]
            has = has & (score[:, 0] - best >= self.cfg.min_gap)
        b = torch.where(has[:, None], (a_star - a0).clamp(-self.cfg.b_max, self.cfg.b_max), 0.0)
        return GuidanceOutput(b, cand, score, valid, v_hat, index, has)


def context_dim(num_dofs: int) -> int:
    """Width of the flat ``guidance`` observation group for a D-DOF hand: q, p, J, active, d."""
    return num_dofs + 15 + 15 * num_dofs + 5 + 3


def pack_context(q, p, J, active, d) -> torch.Tensor:
    """(q [N,D], p [N,5,3], J [N,5,3,D], active [N,5], d [N,3]) -> flat [N, context_dim(D)] float32."""
    n = q.shape[0]
    parts = [q, p.reshape(n, -1), J.reshape(n, -1), active.to(q.dtype), d]
    return torch.cat([x.to(torch.float32) for x in parts], -1)


def unpack_context(
    flat: torch.Tensor, num_dofs: int, m: torch.Tensor, z: torch.Tensor | None
) -> GuidanceContext:
    """Inverse of ``pack_context`` (views, no copies); m and z come from their own observation groups."""
    n, D = flat.shape[0], num_dofs
    if flat.shape[-1] != context_dim(D):
        raise ValueError(f"guidance obs: expected width {context_dim(D)} for D={D}, got {flat.shape[-1]}")
    q, p, J, act, d = flat.split([D, 15, 15 * D, 5, 3], -1)
    return GuidanceContext(q, p.reshape(n, 5, 3), J.reshape(n, 5, 3, D), act > 0.5, m, d, z)
