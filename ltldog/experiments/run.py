"""One experiment run: a profile, the root seed of its seed streams, where plans are sampled."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from .planner import Planner, ensure_planner, planner_folder, replanning_profile
from .profiles import Profile


PLANNER_SECTIONS = ("data", "planner", "planner_train", "sampling")


@dataclass
class Run:
    """What every table function of a run shares; `planner(maze_name)` is loaded (or trained)
    once per run. `progress`: progress bars (off by default, so executed notebooks hold
    results, not bar fragments; the artifact builds of `make` show their own)."""
    profile: Profile
    seed: int = 0
    device: str = "cpu"
    progress: bool = False
    _planners: dict = field(default_factory=dict, repr=False)

    def with_profile(self, profile: Profile) -> "Run":
        """This run under `profile`, sharing the planners already loaded when the sections
        they are built from (data, planner, planner_train, sampling) are the same."""
        same = all(getattr(profile, s) == getattr(self.profile, s) for s in PLANNER_SECTIONS)
        return dataclasses.replace(self, profile=profile, _planners=self._planners if same else {})

    def planner(self, maze_name: str, replanning: bool = False) -> Planner:
        """The profile's planner of the maze or, with `replanning`, the closed loop's
        (`planner.replanning_profile`), each loaded once; the replanner's slot is keyed by its
        config identity, so a profile sharing the planner sections never gets another's."""
        profile = replanning_profile(self.profile) if replanning else self.profile
        key = (maze_name, None if profile is self.profile else planner_folder(profile, maze_name, self.seed)[0].name)
        if key not in self._planners:
            self._planners[key] = ensure_planner(profile, maze_name, self.seed, device=self.device,
                                                 progress=self.progress)
        return self._planners[key]
