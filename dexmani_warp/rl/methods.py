"""``build_method(name, env, prior, cfg)``: the wrapped env and rsl_rl runner config of each method.

| method | prior variant | actor input | guidance |
|---|---|---|---|
| ppo | none | task obs | none |
| vt | vt | z, task obs | none |
| vtm | vtm | z, task obs | none (m is a pretraining target only, paper §4.2) |
| vta | vta | z, task obs, retargeted human pose h(q) | none |
| vta-e | vta-e | residual: base(z, obs), res(.., h(q), a0, b) | energy over human-pose changes |
| dexmani | dexmani | residual: base(z, obs), res(.., m_t, a0, b) | energy over manipulability changes |

The methods and their facts (prior variant, guided or not, manipulation input) are the entries of
``dexmani_warp.registry`` (``method_spec``); this module turns an entry into a wrapper and an actor.

Ablations (``MethodConfig.guidance.mode``) apply to the residual methods: energy / zero / shuffled / greedy-m.
PPO hyper-parameters come from ``rl/ppo.py`` (default preset ``paper``: the supplement's table), identical
for every method.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dexmani_warp.registry import method_names, method_spec

from .candidate_kinematics import CandidateKinematics
from .guidance import Guidance, GuidanceConfig
from .ppo import PPOCfg, ppo_preset
from .residual_actor import ResidualActor
from .wrappers import MethodEnv, WrapperConfig


@dataclass
class MethodConfig:
    ppo: PPOCfg = field(
        default_factory=lambda: ppo_preset("paper")
    )  # rl/ppo.py presets: paper | throughput | cpu
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)  # energy guidance, DexMani's
    # lambda_R: executed a = clip(a0 + lam_r * Δa); the residual may correct half the action range
    lam_r: float = 0.5
    # initial std of Δa (the residual mean starts at 0): smaller than the base's 0.8, so the residual explores
    # around a0 rather than replacing it
    res_init_std: float = 0.3
    camera: object | None = None  # vision.CameraConfig; None = defaults at the prior's image size
    # control steps between encoder passes (WrapperConfig.encode_every); 1 = every step, as in the paper
    encode_every: int = 1
    run_name: str = ""  # rsl_rl's run name


def _check_prior(name: str, prior) -> None:
    want = method_spec(name).prior
    if want is None:
        return
    if prior is None:
        raise ValueError(f"method {name!r} needs a frozen prior of variant {want!r} (got prior=None)")
    got = prior.config.variant
    if got != want:
        raise ValueError(f"method {name!r} needs a prior of variant {want!r}, the given prior is {got!r}")


def build_method(name: str, env, prior, cfg: MethodConfig | None = None, *, camera=None, retarget=None):
    """-> (MethodEnv, runner_cfg dict for ``rsl_rl.runners.OnPolicyRunner``).

    Args:
        name: a registered method (``dexmani_warp.registry.method_names()``).
        env: task env (``dexmani_warp.tasks.make_env``) on its device.
        prior: ``FrozenPrior`` of the method's variant (None for ppo).
        cfg: MethodConfig (defaults: paper PPO settings, sigma_a 0.1, b_max 0.1, lambda_R 0.5).
        camera: override the RobotCamera (default: built from env.model at the prior's image size).
        retarget: override the robot->human retargeting (default: ``FingertipRetarget.from_env(env)``).
    """
    if name not in method_names():
        raise ValueError(f"method {name!r}: must be one of {method_names()}")
    spec = method_spec(name)
    cfg = cfg or MethodConfig()
    _check_prior(name, prior)
    residual = spec.guided
    uses_human = spec.manip == "human"
    if uses_human and retarget is None:
        from .retarget import FingertipRetarget

        retarget = FingertipRetarget.from_env(env)
    if spec.prior is not None and camera is None:
        from .vision import CameraConfig, RobotCamera

        cam_cfg = cfg.camera or CameraConfig()
        camera = RobotCamera(env, cam_cfg, image_size=prior.config.image_size)
    wcfg = WrapperConfig(
        residual=residual,
        lam_r=cfg.lam_r,
        use_encoder=spec.prior is not None,
        encode_every=cfg.encode_every,
        manip=spec.manip,
        guidance=residual,
    )
    wenv = MethodEnv(env, wcfg, prior=prior, camera=camera, retarget=retarget)
    p = cfg.ppo
    critic_groups = [wcfg.critic_group] + (["z"] if wcfg.use_encoder else [])
    base_groups = (["z"] if wcfg.use_encoder else []) + [wcfg.policy_group]
    if residual:
        gcfg = cfg.guidance
        if uses_human:  # the guidance scores changes of the same descriptor the policy sees
            gcfg = GuidanceConfig(**{**gcfg.__dict__, "descriptor": "human_action"})
        guidance = Guidance(
            gcfg,
            prior,
            CandidateKinematics.from_spec(env.model, env.hand),
            env.action_to_target,
            retarget=retarget,
        )
        actor = {
            "class_name": ResidualActor,
            "base_groups": base_groups,
            "residual_groups": ["manip"],
            "guidance_group": "guidance",
            "z_group": "z",
            "manip_group": "manip",
            "guidance": guidance,
            "num_dofs": wenv.num_dofs,
            "hidden_dims": list(p.actor_hidden),
            "activation": p.activation,
            "obs_normalization": p.obs_normalization,
            "lam": cfg.lam_r,
            # b in units of its clip: on the scale of a0 and of the normalised inputs (|b| <= 0.1 otherwise)
            "bias_scale": 1.0 / gcfg.b_max,
            "base_init_std": p.init_std,
            "res_init_std": cfg.res_init_std,
        }
        actor_groups = base_groups + ["manip", "guidance"]
    else:
        actor = p.to_runner_cfg()["actor"]
        actor_groups = base_groups + (["manip"] if uses_human else [])
    run_name = cfg.run_name or (f"{name}-{cfg.guidance.mode}" if residual else name)
    runner_cfg = p.to_runner_cfg(run_name=run_name)
    runner_cfg["obs_groups"] = {"actor": actor_groups, "critic": critic_groups}
    runner_cfg["actor"] = actor
    return wenv, runner_cfg
