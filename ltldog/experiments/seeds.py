"""Seed streams: one root seed per run, one named, disjoint stream per purpose.

`stream(root, purpose, *names)` is a 32-bit seed drawn from numpy's `SeedSequence` with the
root as entropy and the purpose and names (hashed to integers) as its spawn key, so streams of
different purposes or names never coincide and adding a purpose moves no other stream.

| purpose     | names                              | draws                                        |
|-------------|------------------------------------|----------------------------------------------|
| `data`      | maze                               | the expert stream (goals, noise)             |
| `init`      | artifact kind, maze                | a network's initial weights                  |
| `train`     | artifact kind, maze                | training batches and diffusion noise         |
| `formulas`  | sampler, maze                      | the evaluation formula set (train/test split)|
| `starts`    | task, maze, formula set, shard     | the random start states of a trials file     |
| `noise`     | task, maze, formula set, shard     | the reverse process's noise (shared by every |
|             |                                    | method: common random numbers)               |
| `figure`    | notebook                           | a figure's own starts and noise              |

Every method of a table plans the same starts with the same noise; the training and
held-out formula sets, and each shard, draw their own starts. Trials files and results CSVs
carry the root seed (`seed`) and the trial files also the derived `starts_seed` and
`noise_seed` of their rows.
"""
from __future__ import annotations

import hashlib

import numpy as np

PURPOSES = ("data", "init", "train", "formulas", "starts", "noise", "figure")


def _word(name: object) -> int:
    return int.from_bytes(hashlib.sha256(str(name).encode()).digest()[:4], "little")


def stream(root: int, purpose: str, *names: object) -> int:
    """The seed of `purpose` (one of PURPOSES) for `names` under root seed `root`."""
    if purpose not in PURPOSES:
        raise ValueError(f"unknown seed purpose {purpose!r}; known: {PURPOSES}")
    if not isinstance(root, (int, np.integer)) or root < 0:
        raise ValueError(f"the root seed must be a non-negative integer, got {root!r}")
    key = (_word(purpose), *(_word(n) for n in names))
    return int(np.random.SeedSequence(int(root), spawn_key=key).generate_state(1)[0])
