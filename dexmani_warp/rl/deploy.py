"""Deployment export of a trained residual policy *with its guidance*: TorchScript and ONNX.

The training-time guidance runs Warp kernels; the exported graph re-implements the same math in plain torch
ops that both TorchScript and ONNX (opset 18) can express: fingertip FK/Jacobians over the padded finger
chains (a loop over chain depth only), the manipulability kernel's closed form
``M = T^-1 Q T^-1 + eps_m I`` (T = S + lambda_G I, Q = W W^T, W = sum_i r_i x J_i; kernels/manipulability.py),
3x3 inverse by adjugate, log M by 6 cyclic Jacobi sweeps, and the frozen energy. Input: the actor's
observation groups concatenated in ``actor.export_groups`` order (one row per env) and the candidate noise
xi ~ N(0, I) [N, K, A] from the caller's RNG (so the graph itself is deterministic); output: the executed
action ``clip(mu0 + lambda_R mu_r)`` [N, A] with the deterministic base action a0 = mu0.

A plain MLP actor (ppo, and the encoder baselines vt / vtm / vta, whose z comes from the frozen encoder
outside the graph) exports as its normalised MLP: obs [N, F] -> clip(mean action) [N, A]
(:func:`export_mlp_policy`). This module only exports a given actor; ``train/export.py`` is the command that
rebuilds the actor from a checkpoint.
"""

from __future__ import annotations

import copy
import os

import torch
from torch import nn

from dexmani_warp.atomic import atomic_path

from ..quat import quat_mul, quat_rotate
from .candidate_kinematics import CandidateKinematics
from .guidance import local_displacement, sym3_eigh

JOINT_REVOLUTE, JOINT_PRISMATIC = 1, 0


def _tmul(a_p, a_q, b_p, b_q):
    """(a_p, a_q) * (b_p, b_q) for transforms (position, xyzw quaternion)."""
    return a_p + quat_rotate(a_q, b_p), quat_mul(a_q, b_q)


class TorchFingertipKinematics(nn.Module):
    """``CandidateKinematics`` in pure torch: q [N,K,D] -> p [N,K,5,3], J [N,K,5,3,D] (same chains)."""

    def __init__(self, kin: CandidateKinematics):
        super().__init__()
        f = lambda a: torch.as_tensor(a.numpy()).float()  # noqa: E731
        self.register_buffer("ctype", torch.as_tensor(kin._type.numpy()).long())
        dof = torch.as_tensor(kin._dof.numpy()).long()
        self.register_buffer("dof", dof.clamp_min(0))
        self.register_buffer("moves", (dof >= 0).float())  # [5,L]
        Xp, Xc = f(kin._Xp), f(kin._Xc)
        self.register_buffer("Xp_p", Xp[..., :3])
        self.register_buffer("Xp_q", Xp[..., 3:])
        inv_q = Xc[..., 3:] * torch.tensor([-1.0, -1.0, -1.0, 1.0])
        self.register_buffer("Xci_q", inv_q)
        self.register_buffer("Xci_p", -quat_rotate(inv_q, Xc[..., :3]))
        self.register_buffer("axis", f(kin._axis))
        self.register_buffer("off", f(kin._off))
        wr = kin.X_wrist_root
        self.register_buffer("wr_p", torch.tensor([wr.p[0], wr.p[1], wr.p[2]]).float())
        self.register_buffer("wr_q", torch.tensor([wr.q[0], wr.q[1], wr.q[2], wr.q[3]]).float())
        self.register_buffer("valid_slot", (torch.as_tensor(kin._len.numpy()) > 0).float())
        self.L, self.D = int(self.ctype.shape[1]), kin.num_dofs

    def forward(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        N, K = q.shape[0], q.shape[1]
        qs = q[:, :, self.dof.view(-1)].view(N, K, 5, self.L) * self.moves  # [N,K,5,L]
        P = torch.zeros(N, K, 5, 3, dtype=q.dtype, device=q.device)
        Q = torch.zeros(N, K, 5, 4, dtype=q.dtype, device=q.device) + torch.tensor([0.0, 0.0, 0.0, 1.0])
        anchors_p, axes_w = [], []
        for i in range(self.L):
            ap, aq = _tmul(P, Q, self.Xp_p[:, i], self.Xp_q[:, i])
            ax = self.axis[:, i]
            half = 0.5 * qs[..., i : i + 1]
            rev = (self.ctype[:, i] == JOINT_REVOLUTE).float()[:, None]
            pri = (self.ctype[:, i] == JOINT_PRISMATIC).float()[:, None]
            jq = torch.cat([ax * torch.sin(half) * rev, 1.0 - rev + rev * torch.cos(half)], -1)
            jp = ax * qs[..., i : i + 1] * pri
            anchors_p.append(ap)
            axes_w.append(quat_rotate(aq, ax.expand_as(ap)) * self.moves[:, i, None])
            jp_w, jq_w = _tmul(ap, aq, jp, jq)
            P, Q = _tmul(jp_w, jq_w, self.Xci_p[:, i], self.Xci_q[:, i])
        tip = P + quat_rotate(Q, self.off.expand_as(P))  # root frame [N,K,5,3]
        J = torch.zeros(N, K, 5, 3, self.D, dtype=q.dtype, device=q.device)
        for i in range(self.L):
            rev = (self.ctype[:, i] == JOINT_REVOLUTE).float()[:, None]
            col = rev * torch.cross(axes_w[i], tip - anchors_p[i], dim=-1) + (1.0 - rev) * axes_w[i]
            onehot = nn.functional.one_hot(self.dof[:, i], self.D).float() * self.moves[:, i, None]  # [5,D]
            J = J + col[..., None] * onehot[:, None, :]
        tip_w = self.wr_p + quat_rotate(self.wr_q.expand_as(Q), tip)
        J_w = quat_rotate(
            self.wr_q.view(1, 1, 1, 1, 4).expand(N, K, 5, self.D, 4), J.transpose(-1, -2)
        ).transpose(-1, -2)
        m = self.valid_slot[:, None]
        return tip_w * m, J_w * m[..., None]


def _inv3(A: torch.Tensor) -> torch.Tensor:
    """Inverse of [...,3,3] by the adjugate (ONNX has no matrix-inverse op)."""
    a, b, c = A[..., 0, 0], A[..., 0, 1], A[..., 0, 2]
    d, e, f = A[..., 1, 0], A[..., 1, 1], A[..., 1, 2]
    g, h, i = A[..., 2, 0], A[..., 2, 1], A[..., 2, 2]
    co = torch.stack(
        [
            e * i - f * h,
            c * h - b * i,
            b * f - c * e,
            f * g - d * i,
            a * i - c * g,
            c * d - a * f,
            d * h - e * g,
            b * g - a * h,
            a * e - b * d,
        ],
        -1,
    ).view(A.shape)
    det = a * co[..., 0, 0] + b * co[..., 1, 0] + c * co[..., 2, 0]
    return co / det[..., None, None]


def vech_log(M: torch.Tensor) -> torch.Tensor:
    """Mandel vech of log M for SPD [...,3,3] -> [...,6]."""
    lam, V = sym3_eigh(M)
    L = (V * torch.log(lam.clamp_min(1e-30))[..., None, :]) @ V.transpose(-1, -2)  # V diag(log lam) V^T
    r2 = 2.0**0.5
    return torch.stack(
        [L[..., 0, 0], L[..., 1, 1], L[..., 2, 2], r2 * L[..., 0, 1], r2 * L[..., 0, 2], r2 * L[..., 1, 2]],
        -1,
    )


def rotational_manipulability(p, J, act, eps_m: float, lambda_g: float) -> torch.Tensor:
    """M [...,3,3] from p [...,5,3], J [...,5,3,D], act [...,5] float (closed form of the kernel)."""
    n = act.sum(-1, keepdim=True).clamp_min(1.0)
    centre = (p * act[..., None]).sum(-2) / n
    r = (p - centre[..., None, :]) * act[..., None]
    eye = torch.eye(3, dtype=p.dtype, device=p.device)
    S = ((r * r).sum(-1)[..., None, None] * eye - r[..., :, None] * r[..., None, :]).sum(-3)
    W = torch.cross(r[..., None].expand_as(J), J, dim=-2).sum(-3)  # [...,3,D]
    Ti = _inv3(S + lambda_g * eye)
    return Ti @ (W @ W.transpose(-1, -2)) @ Ti + eps_m * eye


class DeployedPolicy(nn.Module):
    """obs [N, F] (actor groups concatenated) -> executed action [N, A]; guidance included."""

    def __init__(self, actor, sizes: list[int], names: list[str]):
        super().__init__()
        g = actor.guidance
        self.norm = copy.deepcopy(actor.obs_normalizer)
        self.base, self.res = copy.deepcopy(actor.base), copy.deepcopy(actor.res)
        self.sizes, self.names, self.A, self.lam = sizes, names, actor.A, actor.lam
        self.bias_scale = float(getattr(actor, "bias_scale", 1.0))
        self.in_groups = [names.index(n) for n in actor.base_groups + actor.residual_groups]
        self.has_guidance = g is not None and actor.guidance_group is not None and g.cfg.mode != "zero"
        self.D = actor.num_dofs
        if self.has_guidance:
            if g.cfg.mode == "shuffled":
                raise ValueError("export: mode 'shuffled' is a training ablation (needs other envs' context)")
            c = g.cfg
            self.mode, self.desc = c.mode, c.descriptor
            self.K, self.sigma, self.b_max = c.num_candidates, c.sigma_a, c.b_max
            self.local, self.travel = c.displacement == "local", c.local_travel
            self.eps_m, self.lambda_g, self.stationary, self.min_contacts = (
                c.eps_m,
                c.lambda_g,
                c.stationary,
                c.min_contacts,
            )
            self.kin = TorchFingertipKinematics(g.kinematics)
            self.prior = copy.deepcopy(g.prior).cpu() if c.mode == "energy" else None
            self.retarget = g.retarget
            lo, hi = action_bounds(g.action_to_target, self.A)
            self.register_buffer("q_lo", lo)
            self.register_buffer("q_hi", hi)
            self.gi = names.index(actor.guidance_group)
            self.mi = names.index(actor.manip_group)
            self.zi = names.index(actor.z_group) if actor.z_group else -1

    def _bias(self, parts: list[torch.Tensor], a0: torch.Tensor, xi: torch.Tensor) -> torch.Tensor:
        N, A, D = a0.shape[0], self.A, self.D
        q, p, J, act, d = parts[self.gi].split([D, 15, 15 * D, 5, 3], -1)
        p, J, act, m = p.reshape(N, 5, 3), J.reshape(N, 5, 3, D), (act > 0.5).float(), parts[self.mi]
        cand = torch.cat([a0[:, None], (a0[:, None] + self.sigma * xi).clamp(-1.0, 1.0)], 1)
        q_tar = self.q_lo + 0.5 * (cand + 1.0) * (self.q_hi - self.q_lo)
        u = q_tar - q[:, None]
        if self.local:  # Guidance.evaluation_point: the largest touching fingertip moves local_travel
            u = local_displacement(u, J, act > 0.5, self.travel)
            q_tar = q[:, None] + u
        p_c, J_c = self.kin(q_tar)
        if self.desc == "human_action":
            m_a = self.retarget(p_c)
        else:  # float64: a two-contact grasp has an eps_m eigenvalue that float32 cannot resolve here
            pj = p[:, None] + (J[:, None] @ u[:, :, None, :, None])[..., 0]
            Mc = rotational_manipulability(
                pj.double(), J_c.double(), act[:, None].double(), self.eps_m, self.lambda_g
            )
            m_a = vech_log(Mc).float()
        dm = m_a - m[:, None]
        nrm = dm.norm(dim=-1)
        v = dm / (nrm[..., None] + 1e-8)
        valid = (nrm >= self.stationary) & (act.sum(-1) >= self.min_contacts)[:, None]
        if self.mode == "greedy-m":
            lam, V = sym3_eigh(Mc)
            dv = (V.transpose(-1, -2) @ d[:, None, :, None].double())[..., 0]
            score = (dv * dv / lam).sum(-1).float()
        else:
            score = self.prior.energy(v, parts[self.zi], m, d)
        score = torch.where(valid, score, torch.full_like(score, 1e30))
        idx = score.argmin(-1)
        a_star = torch.gather(cand, 1, idx[:, None, None].expand(N, 1, A))[:, 0]
        has = valid.any(-1, keepdim=True)
        return torch.where(has, (a_star - a0).clamp(-self.b_max, self.b_max), torch.zeros_like(a0))

    def forward(self, obs: torch.Tensor, xi: torch.Tensor) -> torch.Tensor:
        """obs [N,F], xi [N,K,A] standard-normal candidate noise (caller's RNG) -> action [N,A] in [-1,1]."""
        parts = list(obs.split(self.sizes, -1))
        x = self.norm(torch.cat([parts[i] for i in self.in_groups], -1))
        mu0 = self.base(x[:, : self.base[0].in_features])
        b = self._bias(parts, mu0, xi) if self.has_guidance else torch.zeros_like(mu0)
        mur = self.res(torch.cat([x, mu0, self.bias_scale * b], -1))
        return (mu0 + self.lam * mur).clamp(-1.0, 1.0)


def action_bounds(action_to_target, num_actions: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(q(-1), q(+1)) of the task's action scaling; raise unless it is the affine map the export encodes."""
    a = torch.stack([-torch.ones(num_actions), torch.ones(num_actions), torch.zeros(num_actions)])
    dev = getattr(action_to_target, "__self__", None)
    q = torch.as_tensor(action_to_target(a.to(getattr(dev, "device", "cpu")))).float().cpu()
    if not torch.allclose(q[2], 0.5 * (q[0] + q[1]), atol=1e-6):
        raise ValueError("export: action_to_target is not affine in a; the deployment graph cannot encode it")
    return q[0], q[1]


def deployment_module(actor) -> DeployedPolicy:
    """DeployedPolicy (eval, CPU) of a ``ResidualActor``; input = ``actor.export_groups`` concatenated."""
    return DeployedPolicy(actor, list(actor.export_sizes), list(actor.export_groups)).cpu().eval()


def _atomic(path: str, write) -> None:
    with atomic_path(path) as tmp:
        write(str(tmp))


def trace(mod: DeployedPolicy) -> torch.jit.ScriptModule:
    """TorchScript by tracing (the guidance's loops are over static sizes; the env count stays dynamic)."""
    with torch.no_grad():
        return torch.jit.trace(mod, dummy_inputs(mod), check_trace=False)


def dummy_inputs(mod: DeployedPolicy, n: int = 2) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.zeros(n, sum(mod.sizes)), torch.zeros(n, getattr(mod, "K", 8), mod.A)


def _write_exports(mod: nn.Module, ts, inputs: tuple, names: list[str], out_dir: str, onnx: bool) -> dict:
    """``policy.pt`` (the TorchScript module ``ts``) and, with ``onnx``, ``policy.onnx`` (opset 18) of ``mod``
    traced on ``inputs`` (named ``names``, the env count dynamic), each written atomically."""
    paths = {"torchscript": os.path.join(out_dir, "policy.pt")}
    _atomic(paths["torchscript"], lambda p: ts.save(p))
    if onnx:
        paths["onnx"] = os.path.join(out_dir, "policy.onnx")
        axes = {k: {0: "num_envs"} for k in (*names, "actions")}
        _atomic(
            paths["onnx"],
            lambda p: torch.onnx.export(
                mod,
                inputs,
                p,
                input_names=names,
                output_names=["actions"],
                opset_version=18,
                dynamo=False,
                dynamic_axes=axes,
            ),
        )
    return paths


def export_policy(actor, out_dir: str, *, onnx: bool = True) -> dict[str, str]:
    """Write ``policy.pt`` (TorchScript) and ``policy.onnx`` (opset 18) with the guidance inside."""
    mod = deployment_module(actor)
    return _write_exports(mod, trace(mod), dummy_inputs(mod), ["obs", "xi"], out_dir, onnx)


class _ClippedMLP(nn.Module):
    """rsl_rl MLPModel's deterministic export (normaliser, MLP, mean), then the env's clip to [-1, 1]."""

    def __init__(self, exported: nn.Module):
        super().__init__()
        self.inner = exported

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.inner(obs).clamp(-1.0, 1.0)


def export_mlp_policy(actor, out_dir: str, *, onnx: bool = True) -> dict[str, str]:
    """Write ``policy.pt`` (TorchScript) and ``policy.onnx`` of an rsl_rl ``MLPModel`` actor.

    Input obs [N, F] (the actor's ``obs_groups`` concatenated), output the executed action clip(mean) [N, A].
    """
    mod = _ClippedMLP(copy.deepcopy(actor).cpu().as_jit()).eval()
    inputs = (torch.zeros(2, int(actor.obs_dim)),)
    return _write_exports(mod, torch.jit.script(mod), inputs, ["obs"], out_dir, onnx)
