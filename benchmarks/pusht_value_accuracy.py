"""How well do LTLDoG-R's PushT value model and the position model of `ltldog_r_positions` tell a
satisfying window from a violating one, on formulas they trained on and on held-out ones?

    python benchmarks/pusht_value_accuracy.py [--windows 256] [--steps 0 64 128 255] [--profile laptop]
        [--without-ltldog-r]

On held-out demonstration windows of H192, their planned actions noised to diffusion step t (one
fixed noise draw), for each of Table IV's 30 training and 6 held-out Until formulas: the balanced
sign accuracy of each model's value against the window's target (the exact LTLf verdict of its
executed agent positions): the mean of the accuracy on the satisfying and on the violating
window-formula pairs, so 50% for any constant guess. LTLDoG-R's value is its regressor's output;
the position model's is the formula's soft value over its predicted positions (also reported:
their RMSE in pixels). Both models are the tables' (trained through the cache);
`--without-ltldog-r` leaves LTLDoG-R's out (it trains for 26 min of one core when not cached).
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from ltldog.data.pusht import load_demos
from ltldog.data.pusht_windows import PolicyWindows
from ltldog.envs import pusht
from ltldog.experiments.profiles import get_profile
from ltldog.experiments.pusht_ltl import PROPS, pusht_guidance, temporal_formulas
from ltldog.experiments.pusht_policy import TASKS
from ltldog.experiments.pusht_positions import ensure_pusht_positions
from ltldog.experiments.pusht_value import ensure_pusht_value
from ltldog.experiments.value_model import window_subset
from ltldog.ltl import check, evaluate
from ltldog.models.diffusion import q_sample


def balanced(predicted: np.ndarray, truth: np.ndarray) -> float:
    """Mean of the sign accuracy on the true and on the false pairs (%)."""
    return 50 * (((predicted > 0) & truth).sum() / max(truth.sum(), 1) + ((predicted <= 0) & ~truth).sum()
                 / max((~truth).sum(), 1))


def learned_values(value_model, x_t, steps, condition, formulas) -> np.ndarray:
    """LTLDoG-R's value of each window (rows) under each formula (columns)."""
    embedding = value_model.net.formula(value_model.graphs(list(formulas)))
    return np.stack([value_model.net(x_t, steps, condition, embedding[k].expand(len(x_t), -1)).numpy()
                     for k in range(len(formulas))], 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=256)
    ap.add_argument("--steps", type=int, nargs="+", default=[0, 64, 128, 255])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--without-ltldog-r", action="store_true", help="only the position model")
    args = ap.parse_args()
    profile, (train, held_out) = get_profile(args.profile), temporal_formulas()
    task = TASKS["h192"]
    value_spec = pusht_guidance("ltldog_r", profile, "h192", train).value
    position_spec = pusht_guidance("ltldog_r_positions", profile, "h192", train).positions
    value_model = None if args.without_ltldog_r else ensure_pusht_value(value_spec, progress=False)
    position_model = ensure_pusht_positions(position_spec, progress=False)
    windows = PolicyWindows(load_demos(value_spec.demos or None), task.horizon, task.n_obs_steps, task.n_action_steps)
    index = window_subset(windows.split()[1], args.windows)
    actions, condition = windows.batch(index)
    true_xy = windows.agent_xy(index)
    action = windows.normalizer["action"]
    noise = torch.randn(actions.shape, generator=torch.Generator().manual_seed(0))
    true_labels = pusht.label(torch.as_tensor(true_xy)).numpy() > 0
    sets = {name: (formulas, np.stack([check(f, true_labels, list(PROPS)) for f in formulas], 1))
            for name, formulas in (("training", train), ("held out", held_out))}  # the verdicts, whatever t
    print(f"{len(index)} held-out windows of {task.horizon} steps\n")
    print("| t | position RMSE px | formulas | pairs satisfied % | LTLDoG-R value model: balanced accuracy % | "
          "position model + exact formula % |\n|---|---|---|---|---|---|")
    for t in args.steps:
        steps = torch.full((len(index),), t)
        x_t = q_sample(actions, steps, noise, position_model.sqrt_alphas_cumprod,
                       position_model.sqrt_one_minus_alphas_cumprod)
        with torch.no_grad():
            xy = action.unnormalize(position_model(x_t, steps, condition), clip=False)
            labels = pusht.label(xy)
            rmse = float(torch.sqrt(((xy - torch.as_tensor(true_xy, dtype=xy.dtype)) ** 2).sum(-1).mean()))
            for name, (formulas, truth) in sets.items():
                exact = np.stack([evaluate(f, labels, PROPS, temperature=1e-3).numpy() for f in formulas], 1)
                learned = "-" if value_model is None else \
                    f"{balanced(learned_values(value_model, x_t, steps, condition, formulas), truth):.1f}"
                print(f"| {t} | {rmse:.1f} | {name} | {100 * truth.mean():.1f} | {learned} | "
                      f"{balanced(exact, truth):.1f} |", flush=True)


if __name__ == "__main__":
    main()
