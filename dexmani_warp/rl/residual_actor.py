"""Residual actor for rsl-rl-lib 5.5.1 PPO (paper §3.4; rsl_rl's actor and storage interfaces).

PPO's action is the latent ``u = [a0, Δa, b]`` (3A dims):

    a0 ~ N(mu0(x_base), s0)                     base policy        x_base = [z, proprio]   (normalised)
    b  = Guidance(obs, a0)                      frozen, stop-gradient, random (candidates a0 + xi)
    Δa ~ N(mur(x_base, m, a0, b), sr)           residual policy

``log pi(u|s) = log N(a0) + log N(Δa | a0, b)`` over the first 2A dims; b rides along in the rollout storage
and is never recomputed in the update: ``get_output_log_prob`` re-conditions the residual on the *stored*
a0 and b, so the log-prob ratio is exactly 1 at unchanged parameters. The environment wrapper executes
``clip(a0 + lam_R Δa)`` and ignores b. The residual's output layer is zero-initialised.

In a grad-enabled stochastic call (inside ``PPO.update``, whose sampled output rsl_rl discards) the guidance
is not evaluated; rollouts run under ``torch.inference_mode`` and do evaluate it.
"""

from __future__ import annotations

import torch
from rsl_rl.modules import MLP, EmpiricalNormalization
from tensordict import TensorDict
from torch import nn
from torch.distributions import Normal

from .guidance import Guidance, GuidanceOutput, unpack_context


class ResidualActor(nn.Module):
    """rsl_rl actor: ``forward(obs) -> [a0, Δa, b]``.

    Args (the ``actor`` section of the runner config; rsl_rl passes obs, obs_groups, obs_set, output_dim):
        base_groups: obs groups of the base policy input, e.g. ``["z", "policy"]``.
        residual_groups: extra residual inputs besides base input, a0 and b, e.g. ``["manip"]`` (m_t).
        guidance_group: flat guidance context group (``guidance.pack_context``); None = no guidance (b = 0).
        z_group / manip_group: groups holding z [N,Z] and the descriptor m [N,Dm] for the energy context.
        guidance: the shared ``Guidance`` object (not a submodule: the frozen prior stays out of state_dict).
        num_dofs: hand DOFs D (to unpack the guidance group).
        lam: lambda_R; kept for export (the wrapper executes the action).
        bias_scale: b enters the residual as ``bias_scale * b`` (1 / b_max puts it on the scale of a0 and of
            the normalised inputs, [-1, 1]; the stored b stays unscaled).
    """

    is_recurrent = False

    def __init__(
        self,
        obs: TensorDict,
        obs_groups: dict,
        obs_set: str,
        output_dim: int,
        base_groups=("policy",),
        residual_groups=(),
        guidance_group: str | None = None,
        z_group: str | None = None,
        manip_group: str | None = None,
        guidance: Guidance | None = None,
        num_dofs: int = 0,
        hidden_dims=(256, 256, 128),
        activation: str = "elu",
        obs_normalization: bool = True,
        lam: float = 0.5,
        bias_scale: float = 1.0,
        base_init_std: float = 0.8,
        res_init_std: float = 0.3,
    ):
        super().__init__()
        if output_dim % 3:
            raise ValueError(f"output_dim: the wrapper must expose num_actions = 3A, got {output_dim}")
        self.A = A = output_dim // 3
        for g in (*base_groups, *residual_groups, guidance_group, z_group, manip_group):
            if g is not None and g not in obs.keys():
                raise ValueError(
                    f"actor obs group {g!r} not in the environment's observations {list(obs.keys())}"
                )
        self.base_groups, self.residual_groups = list(base_groups), list(residual_groups)
        self.guidance_group, self.z_group, self.manip_group = guidance_group, z_group, manip_group
        self.num_dofs, self.lam, self.bias_scale = int(num_dofs), float(lam), float(bias_scale)
        object.__setattr__(self, "guidance", guidance)  # plain attribute: not a submodule, not in state_dict
        self.export_groups = (
            self.base_groups + self.residual_groups + ([guidance_group] if guidance_group else [])
        )
        self.export_sizes = [int(obs[g].shape[-1]) for g in self.export_groups]
        self.base_dim = sum(obs[g].shape[-1] for g in self.base_groups)
        self.in_dim = self.base_dim + sum(obs[g].shape[-1] for g in self.residual_groups)
        self.obs_normalization = obs_normalization
        self.obs_normalizer = EmpiricalNormalization(self.in_dim) if obs_normalization else nn.Identity()
        self.base = MLP(self.base_dim, A, list(hidden_dims), activation)
        self.res = MLP(self.in_dim + 2 * A, A, list(hidden_dims), activation)
        nn.init.zeros_(self.res[-1].weight)
        nn.init.zeros_(self.res[-1].bias)
        self.log_std0 = nn.Parameter(torch.full((A,), float(base_init_std)).log())
        self.log_stdr = nn.Parameter(torch.full((A,), float(res_init_std)).log())
        self._cache: tuple[torch.Tensor, torch.Tensor] | None = None
        self._dist: Normal | None = None
        self._sampled: torch.Tensor | None = None  # the last rollout sample, whose residual _dist holds

    # ---- pieces --------------------------------------------------------------------------------------------
    def _raw(self, obs: TensorDict) -> torch.Tensor:
        return torch.cat([obs[g] for g in self.base_groups + self.residual_groups], -1)

    def guide(self, obs: TensorDict, a0: torch.Tensor) -> GuidanceOutput | None:
        """The guidance step for base actions a0 [N,A] (b, candidates, scores), None without guidance."""
        if self.guidance is None or self.guidance_group is None:
            return None
        z = obs[self.z_group] if self.z_group else None
        ctx = unpack_context(obs[self.guidance_group], self.num_dofs, obs[self.manip_group], z)
        return self.guidance(ctx, a0)

    def bias(self, obs: TensorDict, a0: torch.Tensor) -> torch.Tensor:
        """b [N,A] for base actions a0 (zeros without a guidance group or object)."""
        out = self.guide(obs, a0)
        return torch.zeros_like(a0) if out is None else out.b

    def _set_dist(self, mu0: torch.Tensor, mur: torch.Tensor) -> None:
        std = torch.cat([self.log_std0.exp(), self.log_stdr.exp()]).expand(mu0.shape[0], -1)
        self._dist = Normal(torch.cat([mu0, mur], -1), std)

    # ---- rsl_rl model interface ----------------------------------------------------------------------------
    def forward(self, obs, masks=None, hidden_state=None, stochastic_output: bool = False) -> torch.Tensor:
        x = self.obs_normalizer(self._raw(obs))
        mu0 = self.base(x[:, : self.base_dim])
        if not stochastic_output:  # deterministic: a0 = mu0
            b = self.bias(obs, mu0)
            return torch.cat([mu0, self.res(torch.cat([x, mu0.detach(), self.bias_scale * b], -1)), b], -1)
        a0 = mu0 + self.log_std0.exp() * torch.randn_like(mu0)
        self._cache, self._sampled = (x, mu0), None
        if torch.is_grad_enabled():  # PPO.update: the sample is discarded, log-prob uses stored actions
            return torch.cat([a0, torch.zeros_like(a0), torch.zeros_like(a0)], -1).detach()
        b = self.bias(obs, a0)
        mur = self.res(torch.cat([x, a0, self.bias_scale * b], -1))
        self._set_dist(mu0, mur)
        da = mur + self.log_stdr.exp() * torch.randn_like(mur)
        self._sampled = torch.cat([a0, da, b], -1).detach()
        return self._sampled

    def get_output_log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        """Log-prob of stored latent actions [a0, Δa, b]; the residual is re-conditioned on stored a0, b.

        Right after a rollout sample (rsl_rl's ``act``), ``outputs`` is that sample (same storage) and the
        distribution already conditions the residual on its a0 and b: no second residual pass."""
        x, mu0 = self._cache
        A = self.A
        s, self._sampled = self._sampled, None
        if s is not None and outputs.data_ptr() == s.data_ptr() and outputs.shape == s.shape:
            return self._dist.log_prob(outputs[..., : 2 * A]).sum(-1)
        a0, b = outputs[..., :A], outputs[..., 2 * A :]
        self._set_dist(mu0, self.res(torch.cat([x, a0, self.bias_scale * b], -1)))
        return self._dist.log_prob(outputs[..., : 2 * A]).sum(-1)

    @property
    def output_distribution_params(self) -> tuple[torch.Tensor, torch.Tensor]:
        return self._dist.mean, self._dist.stddev

    @property
    def output_entropy(self) -> torch.Tensor:
        return self._dist.entropy().sum(-1)

    @property
    def output_std(self) -> torch.Tensor:
        return torch.cat([self.log_std0.exp(), self.log_stdr.exp()])

    @property
    def output_mean(self) -> torch.Tensor:
        return self._dist.mean

    def get_kl_divergence(self, old, new) -> torch.Tensor:
        return torch.distributions.kl_divergence(Normal(*old), Normal(*new)).sum(-1)

    def reset(self, dones=None, hidden_state=None) -> None:
        pass

    def get_hidden_state(self):
        return None

    def detach_hidden_state(self, dones=None) -> None:
        pass

    def update_normalization(self, obs) -> None:
        if self.obs_normalization:
            self.obs_normalizer.update(self._raw(obs))

    def as_jit(self) -> nn.Module:
        """Traced deployment module (``export_groups`` concatenated, xi) -> executed action, with guidance."""
        from .deploy import deployment_module, trace

        return trace(deployment_module(self))

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        """Deployment module with the attributes ``OnPolicyRunner.export_policy_to_onnx`` reads."""
        from .deploy import deployment_module, dummy_inputs

        mod = deployment_module(self)
        mod.get_dummy_inputs = lambda: dummy_inputs(mod)
        mod.input_names, mod.output_names = ["obs", "xi"], ["actions"]
        return mod
