"""Time `ltldog.ltl.evaluate` and `ltldog.ltl.check` on the sizes guided sampling uses.

evaluate: 2,000 traces, each with its own formula (10 per formula of a 200-formula
Until_1_2_1_1 set over p0..p5), T = 256 and 512, semantics "ltlf" and "dtl", temperature
1e-3 and 0; forward alone and forward + backward. check: 100,000 boolean traces of length
256 (500 per formula of the same set). Prints a markdown table; median of `--repeats` runs.

    python benchmarks/bench_ltl.py [--repeats 5] [--threads N]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
import torch

from ltldog.ltl import check, evaluate, formula_set

PROPS = [f"p{i}" for i in range(6)]


def median_seconds(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    formulas = formula_set("Until_1_2_1_1", PROPS, 200, seed=0)
    gen = torch.Generator().manual_seed(0)

    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch threads, "
          f"torch {torch.__version__}, python {platform.python_version()}")
    print()
    print("| call | T | semantics | temperature | forward (s) | forward+backward (s) |")
    print("|---|---|---|---|---|---|")
    per_trace = [f for f in formulas for _ in range(10)]  # 2,000 traces
    for T in (256, 512):
        values = torch.randn(len(per_trace), T, len(PROPS), generator=gen)
        for semantics in ("ltlf", "dtl"):
            for tau in (1e-3, 0.0):
                def forward():
                    with torch.no_grad():
                        evaluate(per_trace, values, PROPS, temperature=tau, semantics=semantics)

                def backward():
                    x = values.clone().requires_grad_(True)
                    evaluate(per_trace, x, PROPS, temperature=tau, semantics=semantics).sum().backward()

                fwd = median_seconds(forward, args.repeats)
                both = median_seconds(backward, args.repeats)
                print(f"| evaluate, 2,000 traces | {T} | {semantics} | {tau:g} | {fwd:.3f} | {both:.3f} |")

    rng = np.random.default_rng(0)
    traces = rng.random((100_000, 256, len(PROPS))) < 0.3
    per_bool = [f for f in formulas for _ in range(500)]
    t_check = median_seconds(lambda: check(per_bool, traces, PROPS), max(1, args.repeats // 2))
    print(f"| check, 100,000 traces | 256 | exact | - | {t_check:.3f} | - |")


if __name__ == "__main__":
    main()
