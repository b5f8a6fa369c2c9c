"""The training loop's held-out loss: a planner's training loss beside its EMA model's loss on
windows of paths it never trains on, every `eval_every` steps.

    python benchmarks/held_out_loss.py [MAZE] [STEPS] [PROFILE]   (default: umaze 600 smoke)

Trains in a scratch artifact folder (the profile's planner section, STEPS steps, evaluated
every STEPS / 6) and prints a markdown table.
"""
import os
import sys
import tempfile

import numpy as np

maze, steps, profile_name = (sys.argv[1:] + ["umaze", "600", "smoke"][len(sys.argv) - 1:])[:3]
steps = int(steps)
os.environ["LTLDOG_ARTIFACTS"] = tempfile.mkdtemp(prefix="held-out-")

from ltldog.experiments.planner import ensure_planner, planner_folder  # noqa: E402
from ltldog.experiments.profiles import get_profile  # noqa: E402
import torch  # noqa: E402

base = get_profile(profile_name)
profile = base.override(planner_train={"steps": {**base.planner_train.steps, maze: steps}, "eval_every": steps // 6,
                                       "eval_batches": 8, "checkpoint_every": steps, "batch_size": 32})
ensure_planner(profile, maze, progress=False)
state = torch.load(planner_folder(profile, maze)[0] / "model.pt", weights_only=True)
losses = np.array(state["losses"])
print(f"{maze}, {profile_name} planner, batch 32, {steps} steps, {torch.get_num_threads()} threads\n")
print("| step | training loss (mean of the last 50 steps) | held-out loss (EMA model, 8 batches) |\n|---|---|---|")
for step, held in state["held_out_losses"]:
    print(f"| {step} | {losses[max(0, step - 50):step].mean():.4f} | {held:.4f} |")
