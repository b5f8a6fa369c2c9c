"""Training: one plain loop (nanoGPT-style) for every network, with EMA and resumable checkpoints.

`train(model, draw, loss, config, checkpoint)`: `draw(rng, size)` returns a batch, `loss(model,
batch, generator)` its scalar loss. Adam at `lr(step)`, gradient accumulation,
an EMA copy (updated every `ema_every` steps from `ema_start`, a plain copy before, as
Diffuser does), optional bf16 autocast on the CPU, and an atomic checkpoint every
`checkpoint_every` steps; a run that finds its checkpoint resumes from it. One forward and
backward pass on one batch runs before the loop, so a broken setup fails at once.

`compile=True` (or the environment variable LTLDOG_COMPILE=1) runs the loss through
`torch.compile`: the same computation, about a minute of compiling first, then faster
steps on a CPU (benchmarks/README.md). Like the thread count it changes the last bits of
the weights, not what the run is, so it is not part of a checkpoint's config.
"""
from __future__ import annotations

import copy
import json
import os
import time
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TypeVar

import numpy as np
import torch
from tqdm import tqdm

from .. import __version__
from ..data.windows import ACTION_DIM, MAZE2D_FIELDS, TRANSITION_DIM, endpoint_conditions, padded_length
from ..integrity import usable, verified_file
from ..models.diffusion import GaussianDiffusion
from ..models.loading import load_weights
from .artifacts import ArtifactMismatch, config_diff, try_lock
from .configs import TrainConfig, as_data

T = TypeVar("T")


def seeded(seed: int, build: Callable[[], T]) -> T:
    """`build()` with torch's global generator seeded to `seed` (and restored afterwards), so a
    network's initial weights are a function of its config's seed and of nothing run before."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return build()


def lr_at(step: int, config: TrainConfig) -> float:
    """Constant learning rate after a linear warm-up (the authors use no warm-up), falling
    linearly to zero over the last `config.cooldown` steps when that is set."""
    if config.warmup and step < config.warmup:
        return config.lr * (step + 1) / config.warmup
    if config.cooldown and step >= config.steps - config.cooldown:
        return config.lr * (config.steps - step) / config.cooldown
    return config.lr


def window_batches(dataset, index: np.ndarray, goal_knots: str = "last", multiple: int = 1):
    """`draw` for a trajectory model: random windows among `index` and their start/goal
    conditioning; `goal_knots="any"` pins a random knot per batch (1 .. knots - 1) as the goal
    instead of the last; `goal_knots="lengths"` cuts each batch's windows to a random length (a
    multiple of `multiple`, the U-Net's downsampling, from two multiples to the whole window)
    with the goal at its last knot, so plans shorter than the window are in distribution;
    `goal_knots="padded"` cuts them to any length L >= 2 and pads them to `padded_length` by
    holding the goal (the last knot's position, at rest, action zero), every knot from L - 1 on
    pinned, so a plan of any length is in distribution (the "arrival_padded" replan horizon)."""
    index = np.asarray(index)
    lengths = {"lengths": np.arange(2 * multiple, dataset.knots + 1, multiple),
               "padded": np.arange(2, dataset.knots + 1)}.get(goal_knots)
    if goal_knots == "lengths" and not len(lengths):
        raise ValueError(f"goal_knots='lengths': windows of {dataset.knots} knots are shorter than two multiples of {multiple}")
    rest = (torch.as_tensor(dataset.normalizer.normalize(np.zeros(TRANSITION_DIM)), dtype=torch.float32)
            if goal_knots == "padded" else None)

    def draw(rng: np.random.Generator, size: int):
        x0 = torch.from_numpy(dataset.batch(index[rng.integers(len(index), size=size)]))
        if lengths is not None:
            x0 = x0[:, : int(rng.choice(lengths))]
        if goal_knots == "padded":
            return held_goal(x0, padded_length(x0.shape[1], multiple, dataset.knots), rest)
        cond = endpoint_conditions(x0)
        if goal_knots == "any":
            last = x0.shape[1] - 1
            goal = int(rng.integers(1, last + 1))
            cond = {0: cond[0], goal: x0[:, goal, ACTION_DIM:]}
        return x0, cond
    return draw


def held_goal(x0: torch.Tensor, length: int, rest: torch.Tensor) -> tuple[torch.Tensor, dict]:
    """Windows x0 (B, L, transition) padded to `length` knots with their last position held at
    rest (`rest`: a normalised transition of zero action and velocity), and their conditioning:
    the first knot, and every knot from the last real one on."""
    hold = x0[:, -1:].clone()
    hold[..., :ACTION_DIM] = rest[:ACTION_DIM]
    hold[..., MAZE2D_FIELDS["velocity"]] = rest[MAZE2D_FIELDS["velocity"]]
    last = x0.shape[1] - 1
    x0 = torch.cat([x0, hold.expand(-1, length - x0.shape[1], -1)], dim=1)
    return x0, {0: x0[:, 0, ACTION_DIM:], **{k: x0[:, k, ACTION_DIM:] for k in range(last, length)}}


def diffusion_loss(diffusion: GaussianDiffusion, batch, generator) -> torch.Tensor:
    x0, cond = batch
    return diffusion.loss(x0, cond, generator=generator)


def without_steps(meta: dict, *, constant: bool = False) -> dict:
    """`meta` as JSON with the `steps` of every training config (a dict with steps, batch_size
    and lr) removed: two runs equal under it differ only in length. `constant=True` also
    removes the cool-down: the run's constant-rate part."""
    def strip(d):
        if isinstance(d, dict):
            if {"steps", "batch_size", "lr"} <= set(d):
                d.pop("steps")
                if constant:
                    d.pop("cooldown", None)
            for v in d.values():
                strip(v)
        return d
    return strip(json.loads(json.dumps(as_data(meta))))


def starts(stored: dict, stored_step: int, meta: dict, steps: int) -> bool:
    """Whether a run stored with `stored` (run meta or identity) at `stored_step` is the start
    of the run `meta` of `steps` steps: the same config but for length, and no longer. A run
    that ends in a cool-down starts with the constant-rate run, up to where its rate falls."""
    cooldown = as_data(meta)["train"].get("cooldown", 0)
    if not cooldown:
        return without_steps(stored) == without_steps(meta) and stored_step <= steps
    return ("cooldown" not in as_data(stored)["train"] and stored_step <= steps - cooldown
            and without_steps(stored) == without_steps(meta, constant=True))


def run_meta(config: TrainConfig, seed: int, meta: dict | None = None) -> dict:
    """What a training run is, as stored in its checkpoint: its config, seed and `meta`."""
    return as_data({"train": config, "seed": seed, **(meta or {})})


def sibling_runs(folder: Path) -> Iterable[Path]:
    """The cache folders named as `folder` (`<kind>-<name>-<key>`) but for their key: the runs a
    longer training of the same kind and name may go on from (`shorter_run`)."""
    folder = Path(folder)
    return folder.parent.glob(f"{folder.name.rsplit('-', 1)[0]}-*")


def shorter_run(folders: Iterable[Path], config: TrainConfig, seed: int, meta: dict | None = None) -> Path | None:
    """The `train.pt` among `folders` of the longest run of at most `config.steps` steps that
    is otherwise the run (`config`, `seed`, `meta`) describes, or None.

    The learning rate is constant after warm-up (until a cool-down, see `starts`) and the
    random states are stored, so going on from it gives exactly the longer run: a longer
    profile reuses a shorter one's work.
    """
    meta, steps = run_meta(config, seed, meta), config.steps
    best, best_step = None, -1
    for folder in folders:
        path = Path(folder) / "train.pt"
        with try_lock(Path(folder)) as free:  # a run in progress (this one too) is skipped
            if not free or not usable(path, then="its run will start again"):
                continue
            state = torch.load(path, weights_only=True, map_location="cpu")
        if starts(state["meta"], state["step"], meta, steps) and best_step < state["step"]:
            best, best_step = path, state["step"]
    return best


BF16_FLAGS = ("avx512_bf16", "amx_bf16")  # x86 instructions that make CPU bf16 matmuls native


def cpu_has_bf16(cpuinfo: str | None = None) -> bool | None:
    """Whether this CPU has native bf16 instructions (`BF16_FLAGS`, read from /proc/cpuinfo's
    flags or `cpuinfo`'s text); None where that cannot be told (no /proc/cpuinfo, another arch)."""
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as fh:
                cpuinfo = fh.read()
        except OSError:
            return None
    flags = [line.split(":", 1)[1].split() for line in cpuinfo.splitlines()
             if line.startswith("flags") and ":" in line]
    if not flags:
        return None
    return any(flag in flags[0] for flag in BF16_FLAGS)


def warn_slow_bf16(config: TrainConfig, cpuinfo: str | None = None) -> bool:
    """Warn (and return True) when `config` asks for bf16 autocast on a CPU without bf16
    instructions, where it runs 2x (the planner) to 13-19x (the value model) slower than fp32
    (benchmarks/README.md)."""
    if not config.bf16 or cpu_has_bf16(cpuinfo) is not False:
        return False
    warnings.warn("bf16 autocast on a CPU without avx512_bf16 / amx_bf16 runs 2-19x slower than fp32; "
                  "the profile's bf16 is part of the cache key, so keep it to reuse its artifacts, or train "
                  "faster (another key) with profile.override(planner_train={'bf16': False}, "
                  "value_train={'bf16': False})", RuntimeWarning, stacklevel=3)
    return True


def compile_requested(compile: bool | None = None) -> bool:
    """`compile`, or when None the environment variable LTLDOG_COMPILE ("1": on)."""
    if compile is None:
        return os.environ.get("LTLDOG_COMPILE", "0").strip().lower() in ("1", "true", "yes")
    return compile


def held_out_loss(model: torch.nn.Module, draw, loss_fn, config: TrainConfig) -> float:
    """Mean loss of `model` on `config.eval_batches` held-out batches, the same batches and
    noise at every call (their own generators, so training's random streams are untouched)."""
    rng, gen = np.random.default_rng(0), torch.Generator().manual_seed(0)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
        return float(np.mean([loss_fn(model, draw(rng, config.batch_size), gen).item()
                              for _ in range(config.eval_batches)]))


def train(model: torch.nn.Module, draw, loss_fn, config: TrainConfig, checkpoint: Path, *, seed: int,
          meta: dict | None = None, held_out=None, progress: bool = True, extend: Path | None = None,
          warm_from: tuple[dict, int] | None = None, compile: bool | None = None) -> dict:
    """Train `model` in place; returns the final checkpoint dict (weights of model and EMA).

    `seed` seeds the batches and the loss's noise. Every `config.eval_every` steps (and at the
    end) the EMA model's loss on batches of `held_out` (a `draw` over data it does not train
    on) is logged in `held_out_losses` [(step, loss)], so an under-trained model shows in the
    run itself. Resumes from `checkpoint` if it exists; otherwise, if `extend` names the
    checkpoint of a shorter run of the same config (see `shorter_run`), goes on from there;
    failing both, `warm_from` = (EMA weights, step) of a shorter run kept without its optimiser
    (`shipped.warm_start`) starts model and EMA from those weights at that step, with a fresh
    Adam: the same config, continued, but not the bits of one unbroken run.
    `compile`: see the module's docstring.
    """
    meta = run_meta(config, seed, meta)
    warn_slow_bf16(config)
    ema = copy.deepcopy(model).requires_grad_(False)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr)
    step_loss = torch.compile(loss_fn) if compile_requested(compile) else loss_fn

    def loss_of(batch, gen, fn=step_loss) -> torch.Tensor:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
            return fn(model, batch, gen)

    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    step, losses, held = 0, [], []
    source = checkpoint if usable(checkpoint) else extend  # a damaged one is moved aside
    if source is not None:
        state = torch.load(source, weights_only=True)
        if source == checkpoint:
            diff = config_diff(state["meta"], meta)
            if diff:
                raise ArtifactMismatch(f"checkpoint {checkpoint} has another config: {'; '.join(diff)}")
        elif not starts(state["meta"], state["step"], meta, config.steps):
            raise ArtifactMismatch(f"{source} is not a shorter run of this config")
        model.load_state_dict(state["model"])
        ema.load_state_dict(state["ema"])
        opt.load_state_dict(state["optimizer"])
        step, losses = state["step"], list(state["losses"])
        held = [tuple(h) for h in state.get("held_out_losses", [])]
        rng.bit_generator.state = state["numpy_rng"]
        gen.set_state(state["torch_rng"])
    elif warm_from is not None:
        weights, step = warm_from
        load_weights(model, weights)  # the schedule stays the model's own, not a 16-bit copy
        load_weights(ema, weights)
    else:  # fail fast: one forward and backward pass before the long loop
        loss_of(draw(np.random.default_rng(0), 2), None, loss_fn).backward()  # not compiled: B = 2 once
        model.zero_grad(set_to_none=True)

    def state_dict() -> dict:
        return {"model": model.state_dict(), "ema": ema.state_dict(),
                "optimizer": opt.state_dict(), "step": step, "losses": losses, "held_out_losses": held, "meta": meta,
                "numpy_rng": rng.bit_generator.state, "torch_rng": gen.get_state(),
                "version": __version__}

    bar = tqdm(total=config.steps, initial=step, desc="training", disable=not progress)
    start, first_step, warm = time.perf_counter(), step, None  # warm: (time, step) after the first step
    while step < config.steps:
        for group in opt.param_groups:
            group["lr"] = lr_at(step, config)
        total = 0.0
        for _ in range(config.grad_accum):
            loss = loss_of(draw(rng, config.batch_size), gen) / config.grad_accum
            loss.backward()
            total += loss.item()
        opt.step()
        opt.zero_grad(set_to_none=True)
        step += 1
        losses.append(total)
        if step % config.ema_every == 0:
            _update_ema(ema, model, 0.0 if step < config.ema_start else config.ema_decay)
        bar.update(1)
        if warm is None:
            warm = (time.perf_counter(), step)
        if held_out is not None and (step % config.eval_every == 0 or step == config.steps):
            held.append((step, held_out_loss(ema, held_out, loss_fn, config)))
        bar.set_postfix(loss=f"{np.mean(losses[-50:]):.4f}", **({"held_out": f"{held[-1][1]:.4f}"} if held else {}))
        if step % config.checkpoint_every == 0 or step == config.steps:
            with verified_file(checkpoint) as tmp:
                torch.save(state_dict(), tmp)
    bar.close()
    state = state_dict()
    end = time.perf_counter()
    state["steps_per_second"] = (step - first_step) / max(end - start, 1e-9)
    if warm is not None:  # the first step pays for compiling; the rest is the training rate
        state["first_step_seconds"] = warm[0] - start
        state["warm_steps_per_second"] = (step - warm[1]) / max(end - warm[0], 1e-9)
    return state


@torch.no_grad()
def _update_ema(ema: torch.nn.Module, model: torch.nn.Module, decay: float) -> None:
    for e, p in zip(ema.parameters(), model.parameters()):
        e.mul_(decay).add_(p.detach(), alpha=1 - decay)
    for e, b in zip(ema.buffers(), model.buffers()):
        e.copy_(b)
