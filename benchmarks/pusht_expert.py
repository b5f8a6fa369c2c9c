"""The PushT MPC expert on fresh seeded starts: success rate (coverage > 0.95 within 300
steps), episode length, seconds per episode, and how teleoperation-like the motion is.

    python benchmarks/pusht_expert.py [N_SEEDS] [FIRST_SEED] [WORKERS]   (default 100 100000 1)

Seeds 100000+ are the authors' PushT test starts (variant "ltl"); the committed demos use 0+.
"""
import json, sys, time
from multiprocessing import get_context

import numpy as np

from ltldog.data.pusht_expert import solve


def run(seed):
    t = time.perf_counter()
    e = solve(seed)
    agent = np.concatenate([e["states"][:, :2], e["final_state"][None, :2]])
    return {"seed": seed, "success": e["success"], "steps": len(e["actions"]), "seconds": time.perf_counter() - t,
            "speed": np.linalg.norm(np.diff(agent, axis=0), axis=1) * 10,  # px/s at 10 Hz
            "lead": np.linalg.norm(e["actions"] - e["states"][:, :2], axis=1)}


if __name__ == "__main__":
    n, first, workers = (int(a) for a in (sys.argv[1:] + ["100", "100000", "1"][len(sys.argv) - 1:]))
    t0 = time.perf_counter()
    with get_context("spawn").Pool(workers) as pool:
        rows = pool.map(run, range(first, first + n))
    wall = time.perf_counter() - t0
    ok = [r for r in rows if r["success"]]
    speed = np.concatenate([r["speed"] for r in rows])
    lead = np.concatenate([r["lead"] for r in rows])
    print(json.dumps({
        "seeds": f"{first}-{first + n - 1}", "workers": workers, "success_pct": 100 * len(ok) / n,
        "failed_seeds": [r["seed"] for r in rows if not r["success"]],
        "steps_median_success": float(np.median([r["steps"] for r in ok])),
        "steps_p90_success": float(np.percentile([r["steps"] for r in ok], 90)),
        "seconds_per_episode_mean": round(float(np.mean([r["seconds"] for r in rows])), 2),
        "seconds_per_episode_max": round(float(np.max([r["seconds"] for r in rows])), 2),
        "wall_seconds": round(wall, 1), "agent_speed_px_s_median": round(float(np.median(speed)), 1),
        "agent_speed_px_s_max": round(float(speed.max()), 1),
        "target_lead_px_max": round(float(lead.max()), 1)}))
