"""One assembly of task env -> method wrapper -> rsl_rl runner, for training, evaluation and export.

:class:`BuildCfg` is everything that decides the networks and the env a policy sees (task, hand, method,
guidance, prior, PPO preset and its overrides, the protocol and the ``--env`` settings). ``train/run.py``
stores it in every checkpoint (``infos["build"]``), so evaluation and export rebuild the same thing from the
checkpoint alone::

    cfg = BuildCfg(task="cap", hand="leap", method="dexmani", prior="p.pt", preset="cpu", device="cpu")
    built = build(cfg)                           # env, train_env (what the runner steps), runner
    built = build_from_checkpoint("runs/x/checkpoint.pt", num_envs=1)   # networks loaded, CPU
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

from dexmani_warp.registry import method_names, method_spec

from .ppo import PPOCfg, ppo_preset
from .runner import DexOnPolicyRunner, read_checkpoint


@dataclass
class BuildCfg:
    """What a trained policy depends on; stored in checkpoints as a plain dict (``to_dict``)."""

    task: str = "cap"  # cap | rotate | faucet
    hand: str = "leap"  # built-in hand name or a hand .usda path
    method: str = "ppo"  # a registered method (dexmani_warp.registry.method_names())
    guidance: str = "energy"  # bias mode of the residual methods (energy | zero | shuffled | greedy-m)
    prior: str | None = None  # frozen prior file (None for ppo)
    preset: str = "cpu"  # rl/ppo.py preset: paper | throughput | cpu (its fields change by --env ppo.*)
    num_envs: int | None = None  # worlds per process (None = the preset's)
    device: str = "cpu"
    seed: int = 0  # env seed (callers add the rank) and guidance seed
    encode_every: int = 1  # control steps between frozen-encoder passes
    compile_encoder: bool = False  # torch.compile the frozen encoder (CUDA)
    objects_root: str = ""  # objects folder ("" = assets_usd/objects)
    episode_length: int | None = None  # control steps per episode (None = the task's)
    protocol: str = "default"  # tasks.cfg.PROTOCOLS: the experiment's task settings, the same for all methods
    # the protocol's settings as they were when the run started (FIELD: value); a checkpoint rebuilds its
    # env from these, so a later change of PROTOCOLS never changes what an existing run was trained on.
    # None = read PROTOCOLS[protocol] now (filled in on construction)
    protocol_settings: dict | None = None
    # --env entries after the protocol: dotted paths PATH=VALUE into TaskCfg, sim.*, reset.*, obs.*,
    # reward.*, ppo.*, guidance.* (tasks.cfg.task_overrides, rl.ppo.ppo_overrides, rl.guidance)
    env: list[str] = field(default_factory=list)
    run_name: str = ""

    def __post_init__(self) -> None:
        if self.method not in method_names():
            raise ValueError(f"method: expected one of {method_names()}, got {self.method!r}")
        if method_spec(self.method).prior is not None and not self.prior:
            raise ValueError(f"method {self.method!r}: needs a frozen prior file (BuildCfg.prior)")
        if self.protocol_settings is None:
            from dexmani_warp.tasks.cfg import protocol_settings

            self.protocol_settings = protocol_settings(self.protocol)
        from .ppo import ppo_overrides

        # a protocol that fixes the PPO preset (ppo.preset, --env ppo.preset=...) sets it for every run
        fixed, _ = ppo_overrides(list(self.env), self.protocol, settings=self.protocol_settings)
        if fixed is not None:
            self.preset = fixed

    def ppo(self) -> PPOCfg:
        """The preset's PPOCfg with the protocol's ``ppo.*`` settings and the --env ppo.* entries."""
        from .ppo import ppo_overrides

        _, fields = ppo_overrides(list(self.env), self.protocol, settings=self.protocol_settings)
        return ppo_preset(self.preset, **fields)

    def guidance_cfg(self):
        """GuidanceConfig of the guided methods: --guidance, --seed, then the protocol's and --env
        ``guidance.*`` entries (``guidance_overrides``)."""
        from .guidance import GuidanceConfig, guidance_overrides

        extra = guidance_overrides(list(self.env), self.protocol, settings=self.protocol_settings)
        return GuidanceConfig(mode=self.guidance, seed=self.seed, **extra)

    @property
    def envs(self) -> int:
        return self.num_envs or self.ppo().num_envs

    def env_overrides(self) -> dict:
        """TaskCfg overrides shared by the training and evaluation envs (a bad --env entry raises here)."""
        from dexmani_warp.tasks.cfg import task_overrides

        kw: dict = {"objects_root": self.objects_root}
        if self.episode_length:
            kw["episode_length"] = self.episode_length
        # the protocol's settings, then the --env entries
        kw.update(task_overrides(list(self.env), self.protocol, settings=self.protocol_settings))
        return kw

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict, **changes) -> BuildCfg:
        """The BuildCfg of ``to_dict``'s dict, ``changes`` applied. A checkpoint that recorded overrides
        apart from ``env`` (``sim``: SimCfg FIELD=VALUE strings; ``ppo_overrides``: PPOCfg field -> value;
        both applied after the ``env`` entries) gets them as ``sim.*`` / ``ppo.*`` entries at the end of
        ``env``: the same settings in the same order."""
        d = {**d, **changes}
        legacy = [f"sim.{s}" for s in d.pop("sim", None) or []]
        for name, value in (d.pop("ppo_overrides", None) or {}).items():
            text = ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)
            legacy.append(f"ppo.{name}={text.lower() if isinstance(value, bool) else text}")
        if legacy:
            d["env"] = [*(d.get("env") or []), *legacy]
        names = {f.name for f in dataclasses.fields(BuildCfg)}
        return BuildCfg(**{k: v for k, v in d.items() if k in names})


def checkpoint_build_cfg(path, infos: dict | None, **changes) -> BuildCfg:
    """The BuildCfg a ``train/run.py`` checkpoint was trained with (``changes`` applied, e.g. device)."""
    infos = infos or {}
    if "build" in infos:
        return BuildCfg.from_dict(infos["build"], **changes)
    args = infos.get("args")
    if not args:
        raise ValueError(f"{path}: no training configuration in the checkpoint (not written by train/run.py)")
    preset = args.get("preset") or ("cpu" if args.get("device") == "cpu" else None)
    if preset is None:  # an older checkpoint trained with the device's default preset
        raise ValueError(f"{path}: the checkpoint does not record its PPO preset (trained with no --preset)")
    d = {k: args.get(k) for k in ("task", "hand", "objects_root", "sim", "episode_length", "seed")}
    d.update(method=infos.get("method", "ppo"), guidance=infos.get("guidance", "energy"), preset=preset)
    d.update(num_envs=args.get("num_envs"), encode_every=args.get("encode_every") or 1)
    d["prior"] = (infos.get("prior") or args.get("prior")) if d["method"] != "ppo" else None
    return BuildCfg.from_dict({k: v for k, v in d.items() if v is not None}, **changes)


def make_task_env(
    cfg: BuildCfg, num_envs: int | None = None, *, split: str = "seen", seed: int | None = None
):
    """The task env of ``cfg`` (``split`` seen | unseen | all; ``seed`` default ``cfg.seed``)."""
    from dexmani_warp.tasks import make_env

    n = num_envs or cfg.envs
    s = cfg.seed if seed is None else seed
    return make_env(cfg.task, cfg.hand, n, cfg.device, split=split, seed=s, **cfg.env_overrides())


def wrap_for_method(cfg: BuildCfg, env, prior=None):
    """-> (env the runner steps, rsl_rl runner config) of ``cfg.method`` around the task ``env``.

    ppo steps the task env itself; every other method steps a ``MethodEnv`` (``methods.build_method``)
    around it with the frozen prior of the method's variant (``prior``, else loaded from ``cfg.prior``).
    """
    preset = cfg.ppo()
    variant = method_spec(cfg.method).prior
    if variant is None:  # no prior, no wrapper: PPO on the task observation
        return env, preset.to_runner_cfg(run_name=cfg.run_name)
    from dexmani_warp.prior.frozen import load_frozen_prior

    from .methods import MethodConfig, build_method

    if prior is None:
        prior = load_frozen_prior(cfg.prior, expect_variant=variant, device=env.device)
    if cfg.compile_encoder:
        prior.compile_encoder()
    mcfg = MethodConfig(
        ppo=preset,
        guidance=cfg.guidance_cfg(),
        run_name=cfg.run_name,
        encode_every=cfg.encode_every,
    )
    return build_method(cfg.method, env, prior, mcfg)


def wrap_eval_env(train_env, env):
    """``env`` (another split) wrapped like ``train_env`` (same method wrapper: encoder, manip, guidance)."""
    return train_env.rewrap(env) if hasattr(type(train_env), "rewrap") else env


@dataclass
class Built:
    """The assembled pieces: ``env`` (task env), ``train_env`` (what the runner steps), ``runner``."""

    cfg: BuildCfg
    env: object
    train_env: object
    runner: object
    runner_cfg: dict


def build(cfg: BuildCfg, *, log_dir: str | None = None, runner_cls=DexOnPolicyRunner, prior=None, env=None):
    """Task env (unless given), method wrapper and runner of ``cfg``."""
    env = env if env is not None else make_task_env(cfg)
    train_env, runner_cfg = wrap_for_method(cfg, env, prior)
    runner = runner_cls(train_env, runner_cfg, log_dir=log_dir, device=cfg.device)
    return Built(cfg, env, train_env, runner, runner_cfg)


def build_from_checkpoint(path, *, num_envs: int = 1, device: str = "cpu", **changes) -> tuple[Built, dict]:
    """-> (Built with the checkpoint's networks loaded, the checkpoint's ``infos``).

    The configuration comes from the checkpoint (``checkpoint_build_cfg``); ``changes`` override fields
    (e.g. ``prior=`` when the prior file moved). A mismatch of networks and file raises naming the file.
    """
    ckpt = read_checkpoint(path)
    infos = ckpt.get("infos") or {}
    cfg = checkpoint_build_cfg(
        path, infos, num_envs=num_envs, device=device, compile_encoder=False, **changes
    )
    if method_spec(cfg.method).prior is not None and not os.path.isfile(cfg.prior):
        raise FileNotFoundError(
            f"{path}: its frozen prior {cfg.prior} does not exist (moved? pass its new path as the prior)"
        )
    built = build(cfg)
    try:
        built.runner.alg.load(ckpt, {"actor": True}, True)
    except (RuntimeError, KeyError) as e:
        first = str(e).strip().splitlines()[0]
        raise ValueError(f"{path}: the networks do not match its recorded configuration ({first})") from e
    return built, infos
