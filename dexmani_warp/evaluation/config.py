"""What one evaluation measures: ``EvalConfig`` (its settings, every one recorded in the JSON) and the names
of the policies, splits and metrics a report holds."""

from __future__ import annotations

from dataclasses import dataclass

FORMAT = "dexmani_warp.eval/1"
POLICIES = ("mean", "sample", "both")
SPLITS = ("seen", "unseen")
METRICS = ("success_rate", "mean_angle", "episode_length", "tci", "ldlj", "sparc")
QUALITY = ("tci", "ldlj", "sparc")


@dataclass
class EvalConfig:
    """Settings of one evaluation (the CLI flags); every field is recorded in the JSON."""

    episodes_per_object: int = 1000  # paper: 1,000 finished episodes per object and seed
    seeds: int = 3  # paper: three evaluation seeds; seed i runs TaskCfg.seed = seed_base + i
    # far from the training seeds (0, 1, 2, ...), so no evaluation episode replays a training reset sequence
    seed_base: int = 1000
    policy: str = "mean"  # mean action (the paper's evaluation, as VTDexManip's) | sample | both
    splits: tuple[str, ...] = SPLITS
    num_envs: int | None = None  # worlds per env; None: 4096 on CUDA, 4 on CPU (never more than needed)
    device: str | None = None  # None: cuda when available
    episode_length: int | None = None  # control steps; None: the training run's (its task's default)
    objects: tuple[str, ...] = ()  # only these object names (each split keeps those it has); () = all
    prior: str | None = None  # frozen prior path if the one recorded in the checkpoint moved
    tag: str | None = None  # JSON name eval_<tag>.json; None: "<episodes_per_object>x<seeds>"
    out: str | None = None  # JSON path; None: <run folder>/eval_<tag>.json
    quality: bool = True  # TCI / LDLJ / SPARC (a manipulability solve per step and a buffer per world)
    landscape: bool = True  # residual methods with manipulability guidance: energy landscape of one state
    landscape_candidates: int = 64  # candidates of the landscape's guidance draw (training: 8)
    landscape_grid: int = 33  # grid points per axis of the projected energy landscape
    progress: bool = True  # tqdm bar
    # replace an existing eval_<tag>.json (and partial results of other settings); False = refuse it
    overwrite: bool = False

    def __post_init__(self) -> None:
        if self.episodes_per_object < 1:
            raise ValueError(f"--episodes-per-object: must be >= 1, got {self.episodes_per_object}")
        if self.seeds < 1:
            raise ValueError(f"--seeds: must be >= 1, got {self.seeds}")
        if self.policy not in POLICIES:
            raise ValueError(f"--policy: expected one of {POLICIES}, got {self.policy!r}")
        self.splits = tuple(self.splits)
        bad = [s for s in self.splits if s not in SPLITS]
        if bad or not self.splits or len(set(self.splits)) != len(self.splits):
            raise ValueError(
                f"--splits: expected a comma list of {SPLITS} without repeats, got {self.splits}"
            )
        if self.num_envs is not None and self.num_envs < 1:
            raise ValueError(f"--num-envs: must be >= 1, got {self.num_envs}")
        if self.episode_length is not None and self.episode_length < 1:
            raise ValueError(f"--episode-length: must be >= 1, got {self.episode_length}")
        self.objects = tuple(self.objects)

    @property
    def resolved_tag(self) -> str:
        return self.tag or f"{self.episodes_per_object}x{self.seeds}"

    @classmethod
    def quick(cls, **changes) -> EvalConfig:
        """The quick evaluation (``QUICK``): a few episodes per object, one seed, success rate and angle only,
        written as ``eval_quick.json``; what the training command runs after training on the CPU.
        ``changes`` override fields (device, policy, num_envs, ...)."""
        return cls(**{**QUICK, **changes})


#: the quick evaluation (``EvalConfig.quick``): 2 episodes per object and one seed (one episode moves an
#: object's success rate by 1/2: it shows whether a policy works, not which of two is better), without the
#: quality metrics (a manipulability solve per world and step) and the landscape
QUICK = {"episodes_per_object": 2, "seeds": 1, "quality": False, "landscape": False, "tag": "quick"}
