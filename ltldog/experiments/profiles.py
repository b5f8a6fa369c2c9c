"""Experiment profiles: one frozen dataclass, three named instances.

- `smoke`: tiny everything, for CI; its numbers mean nothing.
- `laptop` (default): a whole table from a cold cache in at most 2 hours on 2 CPU cores
  (a cold `make table3` on a fresh clone: 1 h 39 min, README).
- `paper`: the paper's and the authors' settings (meant for a GPU).

A notebook reads a profile and changes a field with `dataclasses.replace`, never by
hard-coding sizes. Fields are added here as the pipeline grows (models, guidance).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

MAZES = ("umaze", "medium", "large")


@dataclass(frozen=True)
class Profile:
    name: str
    # Maze2d stream lengths per maze (D4RL's commonly cited 1M / 2M / 4M; reference §5.4
    # marks them unverified) and the expert's action noise (D4RL v1 likely 0, Minari 0.5).
    dataset_steps: dict[str, int] = field(
        default_factory=lambda: {"umaze": 1_000_000, "medium": 2_000_000, "large": 4_000_000})
    data_noise: float = 0.0
    # Planner (Diffuser): raw horizon per maze, temporal stride (knots = horizon / stride),
    # the temporal U-Net, the DDPM and its training (reference/official-code.md §2).
    horizon: dict[str, int] = field(
        default_factory=lambda: {"umaze": 256, "medium": 384, "large": 512})
    stride: int = 1
    dim: int = 32
    dim_mults: tuple[int, ...] = (1, 4, 8)
    n_diffusion_steps: int = 256
    prediction: str = "x0"  # the network's output: x0 (the authors' Maze2d Diffuser), epsilon or v
    sampling_steps: int | None = None  # None: every diffusion step (the authors)
    train_steps: dict[str, int] = field(
        default_factory=lambda: {"umaze": 125_000, "medium": 125_000, "large": 125_000})
    batch_size: int = 512
    grad_accum: int = 2
    lr: float = 2e-4
    warmup: int = 0  # linear learning-rate warm-up steps (the authors: none)
    ema_start: int = 2000
    checkpoint_every: int = 1000
    bf16: bool = False
    # LTLDoG-S (the authors': scale 10, 10 repeats, t_stopgrad 2; reference §5)
    guide_scale: float = 10.0
    guide_steps: int = 10
    guide_t_stopgrad: int = 2
    guide_scale_recompute: float = 1.0  # the project's variant (gradient recomputed per repeat),
    # scale chosen on formulas outside the evaluation set (benchmarks/guidance_sweep.py)
    regressor_guide_scale: float = 50.0  # LTLDoG-R and classifier guidance (the authors: 50)
    # The value net's reduction of its trajectory features over time (`ValueNet`): "meanmax"
    # (the project's), "mean", or "flatten" (the authors' Maze2d net; reference §6)
    value_pool: str = "meanmax"
    # LTLDoG-R value model: windows with targets (the authors: all), training steps
    regressor_windows: int = 10**9
    regressor_lr: float = 2e-4
    regressor_train_steps: dict[str, int] = field(
        default_factory=lambda: {"umaze": 125_000, "medium": 125_000, "large": 125_000})
    # Evaluation sizes: random starts for unguided checks, formulas and trials per formula.
    eval_starts: int = 100
    eval_formulas: int = 200
    eval_trials: int = 10
    # Avoidance tables (I, IX): groups of trials of G !(pl | pm | pr) per method (paper 10 x 100).
    avoid_groups: int = 10
    avoid_group_size: int = 100

    def knots(self, maze: str) -> int:
        """Planned steps H / stride."""
        return self.horizon[maze] // self.stride

    def steps_for(self, maze: str) -> int:
        if maze not in self.dataset_steps:
            raise ValueError(f"profile {self.name!r} has no dataset size for maze {maze!r}")
        return self.dataset_steps[maze]

    def as_dict(self) -> dict:
        return asdict(self)


PROFILES = {
    "smoke": Profile(
        "smoke", dataset_steps={"umaze": 20_000, "medium": 20_000, "large": 20_000},
        horizon={"umaze": 64, "medium": 64, "large": 64}, stride=4, dim=8, dim_mults=(1, 2),
        n_diffusion_steps=8, train_steps={"umaze": 20, "medium": 20, "large": 20},
        batch_size=8, grad_accum=1, ema_start=0, checkpoint_every=10,
        eval_starts=8, eval_formulas=20, eval_trials=2, avoid_groups=2, avoid_group_size=4, regressor_windows=256,
        regressor_train_steps={"umaze": 10, "medium": 10, "large": 10}),
    # Data: all three paper-size streams take about 6.5 minutes on one core
    # (benchmarks/README.md), a small part of the 2-hour budget, so laptop keeps them.
    # Planner: the paper's horizons at stride 4, a smaller U-Net, 64 diffusion steps,
    # bf16 autocast; training steps sized to the budget (see README).
    "laptop": Profile(
        "laptop", stride=4, dim=32, dim_mults=(1, 2, 4), n_diffusion_steps=256,
        prediction="v", sampling_steps=64,
        train_steps={"umaze": 8000, "medium": 20000, "large": 12000}, batch_size=64,
        grad_accum=1, lr=1e-3, warmup=200, ema_start=500, checkpoint_every=500, bf16=True,
        regressor_windows=50_000, regressor_lr=1e-3,
        regressor_train_steps={"umaze": 6000, "medium": 6000, "large": 6000},
        eval_trials=2,  # 2 groups of all 200 formulas per method and maze (README: budget)
        avoid_groups=2),  # 2 groups of 100 avoidance trials per method
    "paper": Profile("paper"),
}


def get_profile(name: str) -> Profile:
    """The profile called `name`; an unknown name lists the known ones."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; known profiles: {sorted(PROFILES)}")
    return PROFILES[name]
