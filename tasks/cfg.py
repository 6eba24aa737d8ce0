"""Typed configuration of the rotation task environments (simulation, observations, rewards, task)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dexmani_warp.registry import load, task_names, task_spec


@dataclass
class SimCfg:
    """Physics settings (SolverMuJoCo / mujoco_warp, Newton collision); docs/tasks.md has the dt check."""

    # physics step [s]: 12 substeps per 20 Hz control step; 1/120 nearly doubles the dt check's force error
    # and 1/480 halves the control rate (docs/tasks.md "Why these settings")
    dt: float = 1.0 / 240.0
    # policy rate [Hz]: 20 (ours, 12 substeps); the `paper` protocol takes VTDexManip's 60 Hz
    # (config/task_env/bottle_cap.yaml: sim.dt 1/60, controlFrequencyInv 1, one physics step per action),
    # here 4 substeps of ``dt`` (our physics step stays 1/240 for the dt check's force accuracy)
    control_hz: float = 20.0
    # MuJoCo solver iterations, a cap: at 8192 worlds the loop runs until the slowest world converges, so the
    # cap is the solver's cost; 5 is as accurate as 10 on the dt check at scale and 1.16x as fast
    iterations: int = 5
    ls_iterations: int = 10  # MuJoCo line-search iterations; fewer cost force accuracy and gain no speed
    # a world's solve stops once its (inertia-scaled) improvement or gradient falls below this; 1e-4 instead
    # of MuJoCo-Warp's float32 1e-6 is +0.75 % at 8192 worlds, the dt check's force error within its noise
    tolerance: float = 1e-4
    ls_tolerance: float = 0.01  # MuJoCo line-search tolerance (its default)
    # "conditional": the solver loop is a CUDA-graph while node that stops when every world has converged;
    # "unrolled": always ``iterations`` passes (converged worlds return early), every kernel a graph node
    solver_loop: str = "conditional"
    # friction cone: elliptic (the exact Coulomb cone). "pyramidal" (MuJoCo's default, incremental Newton
    # solver) is 1.3-1.5x faster at 8192 worlds but grips the caps about half as well per newton of squeeze
    # and needs impratio 1: --env sim.cone=pyramidal sim.impratio=1 sim.njmax=300 sim.collide_every=2
    cone: str = "elliptic"
    impratio: float = 10.0  # friction stiffer than the normal force; MuJoCo advises it for elliptic cones
    integrator: str = "implicitfast"  # MuJoCo's recommended one: implicit in the velocity-dependent forces
    # constraint rows per world, a capacity (the physics is the same while no world needs more, but some
    # MuJoCo-Warp kernels launch over every slot): PPO on LEAP + cap asks for up to 164 rows per world at a
    # control step's end, and 128 overflowed in training. A world past it loses the extra rows for that
    # substep and is counted (env stats "row_overflow", "rows_peak"); a pyramidal cone needs ~300
    njmax: int = 180
    # contact points per world, pooled over the worlds (MuJoCo-Warp's naconmax = nconmax x worlds): PPO on
    # LEAP + cap finds at most 3.3 per world in one collision pass (stats "contacts_peak"; 11-13 with
    # collide_every=2)
    nconmax: int = 32
    # speculative detection distance [m]; Newton's narrow phase handles every shape pair whose grown AABBs
    # overlap. None = 0.01 mm with a collision pass every substep, where a positive gap changes the work, not
    # the physics (MuJoCo's margin is 0: a contact found at a positive distance never becomes a constraint
    # row; exactly 0 loses touching contacts whose computed distance rounds above 0), and 5 mm with
    # collide_every > 1, where it decides which contacts the substeps between passes see (docs/tasks.md)
    contact_gap: float | None = None
    # substeps between collision passes: 1 = every substep; k > 1 reuses the contact set for k substeps
    # (the solver recomputes each contact's distance from the current poses; new ones come at the next pass).
    # k = 2 is 1.16x as fast at +12 % dt-check force error with the elliptic cone
    collide_every: int = 1
    friction: float = 1.0  # shape friction coefficient of hand and object (object materials carry their own)
    # the hand's capsule colliders as 74-vertex convex hulls (±0.4 mm of the capsule): every collider is then
    # a box, convex mesh or plane and Newton's narrow phase compiles its lean GJK/MPR kernels. Measured
    # slower (exhaustive hull support below 256 vertices) and less accurate (faceted pads on faceted caps)
    lean_colliders: bool = False
    # the hand's box colliders as 8-vertex convex meshes (the same boxes): Newton then resolves a hand box
    # overlapping an object hull as any hull pair (MPR portal) instead of its exact box-hull depth
    # certificate, which led the narrow phase's GPU time: 1.06x at 8192 worlds, the dt check's force error
    # within its noise (+1.3-1.8 %)
    box_hulls: bool = True
    # no table pairs for fixed object bases: both are immobile and the solver drops such contacts anyway, so
    # Newton's narrow phase skips work (same physics, a third fewer contacts)
    filter_fixed_bases: bool = True
    use_graph: bool = True  # capture the substep loop in a Warp graph (CUDA graph on GPU): one launch a step
    # contact buffer [slots]: -1 = what the solver takes (nconmax per world), 0 = Newton's own estimate
    # (21.7 M slots, ~2 GB and 2 ms per control step more at 8192 LEAP worlds)
    rigid_contact_max: int = -1
    broad_phase: str = ""  # "" = Newton's choice (explicit pair list) | nxn | sap | explicit
    explode_speed: float = 100.0  # |qd| above this [rad/s or m/s] marks a world as exploded

    def __post_init__(self) -> None:
        if self.broad_phase not in ("", "nxn", "sap", "explicit"):
            raise ValueError(
                f"SimCfg.broad_phase: expected '' | nxn | sap | explicit, got {self.broad_phase!r}"
            )
        if self.solver_loop not in ("conditional", "unrolled"):
            raise ValueError(f"SimCfg.solver_loop: expected conditional | unrolled, got {self.solver_loop!r}")
        if int(self.collide_every) != self.collide_every or self.collide_every < 1:
            raise ValueError(f"SimCfg.collide_every: expected an integer >= 1, got {self.collide_every}")
        if self.contact_gap is None:
            self.contact_gap = 1e-5 if self.collide_every == 1 else 0.005
        if not self.contact_gap >= 0.0:
            raise ValueError(f"SimCfg.contact_gap: expected a distance >= 0 [m], got {self.contact_gap}")
        if not (self.tolerance > 0 and self.ls_tolerance > 0):
            raise ValueError(
                f"SimCfg.tolerance / ls_tolerance: expected > 0, got {self.tolerance} / {self.ls_tolerance}"
            )
        if self.rigid_contact_max < -1:
            raise ValueError(
                f"SimCfg.rigid_contact_max: expected -1, 0 or a capacity, got {self.rigid_contact_max}"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control step (must be a positive even integer)."""
        n = round(1.0 / (self.control_hz * self.dt))
        if n < 1 or n % 2 or abs(n * self.dt * self.control_hz - 1.0) > 1e-6:
            raise ValueError(
                f"SimCfg.dt={self.dt} and control_hz={self.control_hz} must give an even integer number of "
                f"substeps, got {1.0 / (self.control_hz * self.dt):.3f}"
            )
        return n


TACTILE_MODELS = ("proportional", "literal")


@dataclass
class ObsCfg:
    """Observation noise (supplement, domain randomization table), tactile sensor model and binarization.

    The fingertip sensor reads the true summed normal force f [N] plus N(0, sigma(f)^2) and reports contact
    when the reading exceeds ``tactile_threshold``:

    - ``proportional`` (default): sigma(f) = ``tactile_noise_floor`` + ``tactile_noise_rel`` * f. A floor five
      times below the threshold gives no phantom contact at f = 0 (P(N > 5 sigma) = 3e-7) and no missed one at
      f >= 0.05 N, as a thresholded real sensor (TwinTac, piezoresistive pads) behaves; the relative part
      models gain error.
    - ``literal``: sigma = ``tactile_noise_literal`` (0.1 N) whatever the force, the supplement's table read
      as additive noise before a 0.01 N threshold: a finger touching nothing reads "contact" 46 % of the time.
    """

    joint_pos_noise: float = 0.05  # std [rad], per observation
    joint_vel_noise: float = 0.05  # std [rad/s], per observation
    tactile_model: str = "proportional"  # one of TACTILE_MODELS
    tactile_noise_floor: float = 0.002  # [N] force-independent noise std (proportional model)
    tactile_noise_rel: float = 0.1  # noise std per newton of force (proportional model)
    tactile_noise_literal: float = 0.1  # [N] noise std of the literal model
    tactile_threshold: float = 0.01  # [N]
    enable_noise: bool = True

    def __post_init__(self) -> None:
        if self.tactile_model not in TACTILE_MODELS:
            raise ValueError(
                f"ObsCfg.tactile_model: expected one of {TACTILE_MODELS}, got {self.tactile_model!r}"
            )
        names = ("tactile_noise_floor", "tactile_noise_rel", "tactile_noise_literal", "tactile_threshold")
        for name in names:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"ObsCfg.{name}: expected >= 0, got {getattr(self, name)}")

    def tactile_noise(self) -> tuple[float, float]:
        """(sigma_0 [N], sigma_rel) of the sensor noise the task env applies (0, 0 with noise off)."""
        if not self.enable_noise:
            return 0.0, 0.0
        if self.tactile_model == "literal":
            return self.tactile_noise_literal, 0.0
        return self.tactile_noise_floor, self.tactile_noise_rel


@dataclass
class ResetCfg:
    """Per-episode randomization of the initial state."""

    joint_noise: float = 0.15  # U(-a, a) [rad] added to the hand's default pose (clipped to limits)
    # a share f of each joint's range: q = q0 + f * U(lo - q0, hi - q0), VTDexManip's reset
    # (bottle_cap.py _reset_hand, bottle_cap.yaml resetDofPosRandomInterval 0.05); added to joint_noise
    joint_range_noise: float = 0.0
    # U(-a, a) [rad/s] joint velocity at reset (bottle_cap.yaml resetDofVelRandomInterval 0.1); 0 = at rest
    joint_vel_noise: float = 0.0
    # the wrist's pose per episode: U(-a, a) [m] on each world axis, and a turn about a random axis by
    # U(-b, b) [rad] about the wrist origin (VTDexManip: +-1 cm root); 0 = the nominal pre-grasp, where the
    # mean fingertip sits on the object's axis at action 0
    wrist_pos_noise: float = 0.0
    wrist_rot_noise: float = 0.0
    # hinged objects (cap, faucet): the joint's damping and dry friction per episode, each times a factor
    # log-uniform in [1/s, s] (1 = the manifest's values); the manifest spreads them over objects only
    object_dynamics_scale: float = 1.0
    object_angle_range: float = math.pi  # U(-a, a) [rad] initial cap / handle / object yaw
    object_xy_noise: float = 0.005  # U(-a, a) [m] initial object position (Rotate Object only)


@dataclass
class CapRewardCfg:
    """Unscrew Cap / Turn Faucet reward weights (supplement Table: λ1..λ4).

    The distance targets come from the object manifest (cap: 2 cm below the cap top; faucet: per finger).
    """

    w_pos: float = 0.5  # λ1 · min(θ, pos_clip)
    pos_clip: float = 7.0  # [rad]
    w_vel: float = 1.0  # λ2 · clamp(θ̇, ±vel_clip)
    vel_clip: float = 10.0  # [rad/s]
    w_dist: float = 0.5  # λ3 · exp(-dist_scale · d)
    dist_scale: float = 10.0  # [1/m]
    w_success: float = 1.0  # λ4 · success_bonus
    success_bonus: float = 5.0
    touch_gate: bool = True  # no forward-velocity reward without fingertip contact (cap on, faucet off)


@dataclass
class RotateRewardCfg:
    """Rotate Object reward weights (supplement: λ1 = [0.25, -10], λ2 = 1, λ3 = -2e-4, λ4 = 1, r_b = 250)."""

    w_tip_height: float = 0.25  # · exp(-dist_scale · d1), d1 = Σ |z_tip - z_obj|
    dist_scale: float = 10.0
    w_drift: float = -10.0  # · d2, planar distance to the initial position [m]
    w_pose: float = 1.0  # · 1 / (|θ_goal - θ| + tilt + 0.1)
    w_action: float = -2e-4  # · ||a||_2
    w_vel: float = 1.0  # · clamp(ω_axis, ±vel_clip)
    vel_clip: float = 10.0
    success_bonus: float = 250.0
    max_tilt: float = math.radians(45.0)  # toppling ends the episode
    max_drift: float = 0.05  # [m] drift ends the episode


@dataclass
class TaskCfg:
    """One task on one hand. ``make_env`` fills the task-specific defaults (episode length, rewards)."""

    task: str = "cap"  # cap | rotate | faucet
    hand: str = "leap"  # leap | allegro | shadow | xhand | path to a hand USD
    num_envs: int = 2
    device: str = "cpu"
    split: str = "seen"  # seen | unseen | all
    objects: tuple[str, ...] = ()  # restrict to these object names (empty = whole split)
    objects_root: str = ""  # objects folder holding <task>/<split>/manifest.json ("" = assets_usd/objects)
    episode_length: int = 500  # control steps
    success_angle: float = 2.0 * math.pi  # [rad] about the task axis, unwrapped
    palm_clearance: float = 0.03  # [m] between the palm plane and the top of the object ("pregrasp")
    # where the wrist sits (tasks/scene.py), both palm down:
    # "pregrasp" (ours): action 0 (mid-range joints) puts the mean fingertip on the object's axis at
    #   mid-height of the moving part, the palm palm_clearance above its top: the fingers touch at action 0;
    # "vtdexmanip" (bottle_cap.py / bottle_cap.yaml: hand root 0.216-0.230 m above the table, every joint 0
    #   at reset): on cap and faucet the flat hand (every joint at 0, clipped to its limits) with its mean
    #   fingertip pad placement_height above the object's top and placement_overhang past its rim along the
    #   fingers (wrist +x), centred on the axis across them: the flat fingers lie above the cap, touching
    #   nothing. Rotate Object keeps "pregrasp" (VTDexManip has no such task to take a pose from)
    hand_placement: str = "pregrasp"
    placement_height: float = 0.06  # [m] mean fingertip pad over the object's top (VTDexManip: ~6 cm)
    placement_overhang: float = 0.055  # [m] mean fingertip past the object's rim (VTDexManip: 5-6 cm)
    # the hand's joint drives: "asset" = the gains, damping and effort limits the hand's USD sets (LEAP: kp 3
    # N·m/rad, effort 0.95 N·m); "vtdexmanip" = VTDexManip's Shadow drive (open_ai_assets/hand/shared.xml:
    # finger kp 1 N·m/rad, damping 0.1, armature 0.001, effort 0.9 N·m) times s = this hand's finger length /
    # the Shadow's, the same fingertip force per radian of joint error and at the effort limit
    # (dexmani_warp/hands/drive.py)
    hand_drive: str = "asset"
    # gravity on the hand's bodies (MuJoCo gravcomp 0); False = compensated, as VTDexManip's
    # (base/shadow_hand.py: hand_asset_options.disable_gravity = True)
    hand_gravity: bool = True
    # the hinge's damping and dry friction (cap, faucet): "manifest" = the object manifest's per object
    # (caps: damping 0.05-0.1 N·m·s/rad, friction 0.001-0.005 N·m); "vtdexmanip" = VTDexManip's: cap damping
    # 0.1 N·m·s/rad (bottle_cap.py overrides the URDF's), no friction; faucet damping 0.1, friction the
    # manifest's (screw_faucet.py's friction 0.5 is a PhysX coefficient on the joint's constraint force, no
    # torque; docs/tasks.md). The inertia stays the manifest's (I/c 0.1-0.3 ms, inside VTDexManip's 0.03-2)
    object_joint: str = "manifest"
    action_ema: float = 1.0  # target smoothing: q_tar = ema·new + (1-ema)·old (1 = none)
    # critic input: True = asymmetric actor-critic (true joint state, noise-free contacts and forces,
    # fingertip points, m_t and the object's state); False = the critic sees what the actor sees. The same
    # for every method, so a comparison of methods never differs in what the critic knows
    privileged_critic: bool = True
    # std of Gaussian noise added to every action before it is clipped and executed (VTDexManip: 0.05);
    # 0 = the policy's action exactly
    action_noise: float = 0.0
    seed: int = 0
    sim: SimCfg = field(default_factory=SimCfg)
    obs: ObsCfg = field(default_factory=ObsCfg)
    reset: ResetCfg = field(default_factory=ResetCfg)
    reward: CapRewardCfg | RotateRewardCfg = field(default_factory=CapRewardCfg)

    def __post_init__(self) -> None:
        choices = {
            "hand_placement": ("pregrasp", "vtdexmanip"),
            "hand_drive": ("asset", "vtdexmanip"),
            "object_joint": ("manifest", "vtdexmanip"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"TaskCfg.{name}: expected one of {allowed}, got {getattr(self, name)!r}")
        for name in ("placement_height", "placement_overhang"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"TaskCfg.{name}: must be >= 0 [m], got {getattr(self, name)}")
        for name in ("joint_range_noise", "joint_vel_noise"):
            if not getattr(self.reset, name) >= 0.0:
                raise ValueError(f"ResetCfg.{name}: must be >= 0, got {getattr(self.reset, name)}")
        if self.task not in task_names():
            raise ValueError(f"TaskCfg.task: expected {' | '.join(task_names())}, got {self.task!r}")
        if self.split not in ("seen", "unseen", "all"):
            raise ValueError(f"TaskCfg.split: expected seen | unseen | all, got {self.split!r}")
        for name in ("num_envs", "episode_length"):
            if getattr(self, name) < 1:
                raise ValueError(f"TaskCfg.{name}: must be >= 1, got {getattr(self, name)}")
        if not self.action_noise >= 0.0:
            raise ValueError(f"TaskCfg.action_noise: must be >= 0, got {self.action_noise}")
        if not self.reset.object_dynamics_scale >= 1.0:
            raise ValueError(
                f"ResetCfg.object_dynamics_scale: must be >= 1, got {self.reset.object_dynamics_scale}"
            )
        if not 0.0 < self.action_ema <= 1.0:
            raise ValueError(f"TaskCfg.action_ema: must be in (0, 1], got {self.action_ema}")
        want = load(task_spec(self.task).reward)  # the reward config the task's env reads
        if not isinstance(self.reward, want):
            raise ValueError(
                f"TaskCfg.reward: task {self.task!r} needs {want.__name__}, got {type(self.reward).__name__}"
            )
        self.sim.substeps  # noqa: B018 - validates dt against the control rate


# Experiment protocols: settings that an experiment fixes for every method (train/run.py --protocol), as
# FIELD: value entries: TaskCfg fields, ``reset.*`` / ``obs.*`` / ``sim.*`` for ResetCfg / ObsCfg / SimCfg,
# ``ppo.*`` for the PPO baseline (``ppo.preset`` the rl/ppo.py preset, other names PPOCfg fields; the guided
# methods keep their own inputs). A run records a copy (rl/build.py BuildCfg.protocol_settings) and rebuilds
# its env from it, so changing an entry here never changes what an existing checkpoint trained on.
# "paper": VTDexManip's value wherever the paper is silent (LQTS/VTDexManip tv_tasks/tasks/bottle_cap.py,
# screw_faucet.py, config/task_env/bottle_cap.yaml, config/algos/ppo/bottle_cap.yaml); docs/experiments.md
# has the table and the calibration runs.
PROTOCOLS: dict[str, dict] = {
    "default": {},
    "paper": {
        "privileged_critic": False,  # ppo/bottle_cap.yaml learn.asymmetric: False
        "action_noise": 0.05,  # bottle_cap.yaml task.randomization_params.actions.range [0, 0.05]
        "reset.joint_noise": 0.0,  # the reset draws a share of each joint's range instead:
        "reset.joint_range_noise": 0.05,  # bottle_cap.yaml resetDofPosRandomInterval 0.05
        "reset.joint_vel_noise": 0.1,  # resetDofVelRandomInterval 0.1 [rad/s]
        "reset.wrist_pos_noise": 0.01,  # startPositionNoise 0.01 [m] on the hand root
        "reset.wrist_rot_noise": 0.0,  # startRotationNoise 0.0
        "reset.object_dynamics_scale": 1.0,  # one damping for every cap, not randomised (bottle_cap.py)
        "hand_placement": "vtdexmanip",  # flat hand above the cap (bottle_cap.py hand_start_pose)
        "hand_drive": "vtdexmanip",  # Shadow finger kp 1, damping 0.1, effort 0.9, scaled to the hand
        "hand_gravity": False,  # base/shadow_hand.py hand_asset_options.disable_gravity = True
        "object_joint": "vtdexmanip",  # cap damping 0.1, no friction (bottle_cap.py)
        "sim.control_hz": 60.0,  # sim.dt 1/60, controlFrequencyInv 1
        "ppo.preset": "paper",  # ppo/bottle_cap.yaml: 32 steps, 10 epochs, 4 minibatches, gamma 0.96
        # base/shadow_hand.py compute_robot_state: unscale(q) and 0.2 qdot only (obs_type Base, 48 values
        # for the Shadow's 24 joints); the critic the same (asymmetric False)
        "ppo.actor_obs": "joints",
        "ppo.critic_obs": "joints",
    },
}


#: TaskCfg fields the command sets itself, which ``--env`` refuses: each has its own option (--task, --hand,
#: --num-envs, --device, --seed, --objects-root, --episode-length) or, the split, is chosen per env by the
#: command (training: seen; the evaluation: seen and unseen)
COMMAND_FIELDS = ("task", "hand", "num_envs", "device", "seed", "split", "objects_root", "episode_length")
#: the field types ``--env`` sets in TaskCfg, SimCfg, ObsCfg, ResetCfg and the reward configs
ENV_TYPES = ("bool", "int", "float", "str", "float | None")


def protocol_settings(protocol: str) -> dict:
    """A copy of ``PROTOCOLS[protocol]`` (FIELD: value), the settings a run records when it starts."""
    if protocol not in PROTOCOLS:
        raise ValueError(f"--protocol {protocol!r}: expected one of {sorted(PROTOCOLS)}")
    return dict(PROTOCOLS[protocol])


def merged_settings(items, protocol: str, settings: dict | None) -> dict[str, str]:
    """The protocol's settings (``settings`` if given, else ``PROTOCOLS[protocol]``) with ``field=value``
    strings applied, later items winning: FIELD -> text."""
    base = protocol_settings(protocol) if settings is None else settings
    flat = {k: str(v) for k, v in base.items()}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--env {item!r}: expected field=value")
        flat[key] = text
    return flat


def parse_field(key: str, text: str, kind: str, field: str = ""):
    """``text`` as a value of dataclass field type ``kind`` (bool | int | float | str | float | None |
    list[int]); ``1/60``-style fractions for floats, ``256,128`` (or ``[256, 128]``) for a list of ints.
    ``key`` and ``field`` (``SimCfg.dt``) name it in the error."""
    try:
        if kind == "list[int]":
            items = [t.strip() for t in text.strip().strip("[]").split(",")]
            return [int(t) for t in items if t]
        if kind == "bool":
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return text.lower() in ("true", "1")
        if kind == "int":
            return int(text)
        if kind in ("float", "float | None"):
            num, _, den = text.partition("/")
            return float(num) / float(den) if den else float(num)
        return text
    except (ValueError, ZeroDivisionError):
        where = f" for {field}" if field else ""
        raise ValueError(f"{key}={text}: {text!r} is not a valid {kind}{where}") from None


def task_overrides(
    items: list[str] | tuple[str, ...] = (),
    protocol: str = "default",
    settings: dict | None = None,
) -> dict:
    """``make_env`` keyword overrides from a protocol and ``field=value`` strings
    (``privileged_critic=false``, ``reset.joint_noise=0.3``, ``obs.tactile_model=literal``,
    ``sim.control_hz=20``: the ``--env`` entries), applied over the protocol's; later items win.
    ``settings``: the protocol's recorded settings (a checkpoint's), instead of ``PROTOCOLS[protocol]``.
    ``ppo.*`` entries are the PPO baseline's (``rl.ppo.ppo_overrides``) and
    ``guidance.*`` the guidance's (``rl.guidance.guidance_overrides``), skipped here."""
    from dataclasses import fields, replace

    groups = {"": TaskCfg, "reset": ResetCfg, "obs": ObsCfg, "sim": SimCfg}
    out, sub = {}, {"reset": {}, "obs": {}, "sim": {}, "reward": {}}
    for key, text in merged_settings(items, protocol, settings).items():
        grp, _, name = key.rpartition(".")
        if grp in ("ppo", "guidance"):  # rl.ppo.ppo_overrides / rl.guidance.guidance_overrides
            continue
        cls = groups.get(grp)
        if cls:
            types = {f.name: f.type for f in fields(cls)}
        else:
            types = reward_field_types() if grp == "reward" else {}
        if name not in types or types[name] not in ENV_TYPES:
            allowed = [f.name for f in fields(TaskCfg) if f.type in ("bool", "int", "float", "str")]
            raise ValueError(
                f"--env {key}={text}: unknown field (TaskCfg: {allowed}; reset.*, obs.*, sim.*, reward.*, "
                "ppo.*, guidance.* for ResetCfg, ObsCfg, SimCfg, the task's reward, the PPO baseline and the "
                "guidance)"
            )
        value = parse_field(f"--env {key}", text, types[name], f"{cls.__name__ if cls else 'reward'}.{name}")
        if not grp and name in COMMAND_FIELDS:
            raise ValueError(f"--env {key}: set by the command itself, not --env (tasks.cfg.COMMAND_FIELDS)")
        (sub[grp] if grp else out)[name] = value
    if sub["reset"]:
        out["reset"] = replace(ResetCfg(), **sub["reset"])
    if sub["obs"]:
        out["obs"] = replace(ObsCfg(), **sub["obs"])
    if sub["sim"]:
        out["sim"] = SimCfg(**sub["sim"])
    if sub["reward"]:
        out["reward"] = sub["reward"]  # fields over the task's own reward config (``apply_reward_fields``)
    return out


def reward_field_types() -> dict[str, str]:
    """The fields ``reward.*`` may name, with their types: those of every registered task's reward config.
    A run has its task's config, so ``apply_reward_fields`` checks a field against that one."""
    from dataclasses import fields

    from dexmani_warp.registry import tasks

    return {f.name: f.type for spec in tasks() for f in fields(load(spec.reward))}


def apply_reward_fields(cfg: TaskCfg, values: dict) -> TaskCfg:
    """``cfg`` with ``values`` (``reward.*`` of ``--env``: field -> value) set on its task's reward config;
    a field that config lacks is a ValueError naming it and the config."""
    from dataclasses import fields, replace

    names = {f.name for f in fields(cfg.reward)}
    bad = sorted(set(values) - names)
    if bad:
        raise ValueError(
            f"--env reward.{bad[0]}: task {cfg.task!r} has {type(cfg.reward).__name__} "
            f"(fields {sorted(names)})"
        )
    return replace(cfg, reward=replace(cfg.reward, **values))


def sim_cfg_from_strings(items: list[str] | tuple[str, ...] = ()) -> SimCfg:
    """``SimCfg`` with ``field=value`` overrides (``dt=1/120``, ``iterations=20``: the ``sim.*`` entries of
    ``--env`` without their prefix, ``cli.sim_fields``, or a benchmark's override sets); the error that names
    a bad one spells it as ``--env sim.FIELD=VALUE``."""
    from dataclasses import fields

    types = {f.name: f.type for f in fields(SimCfg)}
    kw = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or key not in types:
            raise ValueError(f"--env sim.{item}: expected FIELD=VALUE with FIELD one of {sorted(types)}")
        kw[key] = parse_field(f"--env sim.{key}", text, types[key], f"SimCfg.{key}")
    return SimCfg(**kw)
