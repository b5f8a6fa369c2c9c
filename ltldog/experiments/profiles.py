"""Experiment profiles: one frozen dataclass, three named instances.

- `smoke`: tiny everything, for CI; its numbers mean nothing.
- `laptop` (default): a whole table from a cold cache in <= 2 hours on 2 CPU cores.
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

    def steps_for(self, maze: str) -> int:
        if maze not in self.dataset_steps:
            raise ValueError(f"profile {self.name!r} has no dataset size for maze {maze!r}")
        return self.dataset_steps[maze]

    def as_dict(self) -> dict:
        return asdict(self)


PROFILES = {
    "smoke": Profile("smoke", dataset_steps={"umaze": 20_000, "medium": 20_000, "large": 20_000}),
    # generating all three paper-size streams takes about 6.5 minutes on one core
    # (benchmarks/README.md), a small part of the 2-hour budget, so laptop keeps them.
    "laptop": Profile("laptop"),
    "paper": Profile("paper"),
}


def get_profile(name: str) -> Profile:
    """The profile called `name`; an unknown name lists the known ones."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; known profiles: {sorted(PROFILES)}")
    return PROFILES[name]
