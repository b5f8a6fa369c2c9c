"""Reliability probes: what the code does with damaged artifacts, bad parameters and edge inputs.

    python benchmarks/robustness_probes.py [--code DIR] [--only TEXT]

Each probe runs in a fresh artifact folder on the smoke profile and prints one table row
(probe, outcome). `--code DIR` puts another checkout's `ltldog` first on the path (e.g. a
`git worktree` of an older commit), so the same probes show the before and after of a change;
written against the public API of the experiment layer since its typed-config refactor. Results: docs/reliability.md.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

PROBES: dict[str, str] = {
    "two cold smoke planner trainings, same config and seed (max weight difference)": """
        import subprocess, sys, torch, os
        code = ("import torch; torch.set_num_threads(1);"
                "from ltldog.experiments.planner import ensure_planner, planner_folder;"
                "from ltldog.experiments.profiles import get_profile;"
                "p = get_profile('smoke'); ensure_planner(p, 'umaze', progress=False);"
                "print(planner_folder(p, 'umaze')[0] / 'model.pt')")
        paths = []
        for k in range(2):
            env = {**os.environ, "LTLDOG_ARTIFACTS": os.path.join(os.environ["LTLDOG_ARTIFACTS"], str(k))}
            paths.append(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                        check=True).stdout.split()[-1])
        a, b = (torch.load(p, weights_only=True)["ema"] for p in paths)
        print(f"max |a - b| = {max(float((a[k] - b[k]).abs().max()) for k in a):.3g}")
    """,
    "model.pt cut to half, then `build planner:umaze` and `ensure_planner`": """
        import subprocess, sys
        from ltldog.experiments.planner import ensure_planner, planner_folder
        from ltldog.experiments.profiles import get_profile
        p = get_profile("smoke")
        ensure_planner(p, "umaze", progress=False)
        path = planner_folder(p, "umaze")[0] / "model.pt"
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        out = subprocess.run([sys.executable, "-m", "ltldog.experiments.build", "planner:umaze", "--profile", "smoke",
                              "--workers", "1"], capture_output=True, text=True)
        print("build:", (out.stdout.strip().splitlines() or ["?"])[-1], end="; ")
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        ensure_planner(p, "umaze", progress=False)
        print("ensure_planner: loaded a sound model")
    """,
    "train.pt of one config truncated, then training a longer config of the same maze": """
        from ltldog.experiments.planner import ensure_planner, planner_folder
        from ltldog.experiments.profiles import get_profile
        p = get_profile("smoke")
        ensure_planner(p, "umaze", progress=False)
        folder = planner_folder(p, "umaze")[0]
        (folder / "train.pt").write_bytes((folder / "train.pt").read_bytes()[:1000])
        longer = p.override(planner_train={"steps": {**p.planner_train.steps, "umaze": 40}})
        ensure_planner(longer, "umaze", progress=False)
        print("the longer config trained")
    """,
    "Minari dataset file cut to half, then `ensure_dataset`": """
        import os, pathlib
        from ltldog.experiments.artifacts import ensure_dataset
        from ltldog.experiments.profiles import get_profile
        p = get_profile("smoke")
        n = len(ensure_dataset(p, "umaze", progress=False))
        (data,) = (pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]) / "minari").rglob("*.hdf5")
        data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
        print(f"steps {n} ->", len(ensure_dataset(p, "umaze", progress=False)))
    """,
    "value targets cut to half, then training the classifier that shares them": """
        import os, pathlib
        from ltldog.experiments.ltl_table import ltl_task
        from ltldog.experiments.profiles import get_profile
        from ltldog.experiments.value_model import ensure_value_model, value_model_spec
        from ltldog.envs import maze2d
        p = get_profile("smoke")
        task = ltl_task(p, maze2d.make("umaze"))
        ensure_value_model(value_model_spec(p, task), progress=False)
        (t,) = (pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]) / "value_targets").glob("*.npy")
        t.write_bytes(t.read_bytes()[: t.stat().st_size // 2])
        ensure_value_model(value_model_spec(p, task, "classifier"), progress=False)
        print("classifier trained")
    """,
    "trials CSV cut short, then the table read again": """
        from ltldog.experiments.ltl_table import maze_trials, table
        from ltldog.experiments.profiles import get_profile
        from ltldog.experiments.run import Run
        import os, pathlib
        p = get_profile("smoke")
        run = lambda: maze_trials(Run(p, progress=False), "umaze", ["diffuser"], formula_sets=("train",))
        shape = lambda t: (len(t), int(table(t)["n_groups"].iloc[0]))  # (trial rows, groups)
        before = shape(run())
        (path,) = (pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]) / "trials").glob("*.csv")
        path.write_text("".join(path.read_text().splitlines(keepends=True)[:10]))
        print(f"(trial rows, n_groups) {before} -> {shape(run())}")
    """,
    "papermill `-p profil smoke` (a mistyped parameter) on table6": """
        import subprocess, sys, time, pathlib
        repo = pathlib.Path(sys.argv[1])
        nb = pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]) / "t6.ipynb"
        bin = pathlib.Path(sys.executable).parent
        subprocess.run([bin / "jupytext", "--quiet", "--to", "ipynb", "--set-kernel", "python3", "-o", nb,
                        repo / "notebooks/table6_ablation_classifier.py"], check=True)
        tic = time.time()
        try:
            out = subprocess.run([bin / "papermill", "--cwd", repo / "notebooks", nb, nb.with_suffix(".out.ipynb"),
                                  "-p", "profil", "smoke"], capture_output=True, text=True, timeout=45)
            lines = [l for l in out.stderr.splitlines() if "Unknown" in l or "unknown" in l]
            print(f"exit {out.returncode} after {time.time() - tic:.0f} s: {lines[-1].strip()[:150] if lines else ''}")
        except subprocess.TimeoutExpired:
            print(f"still running the laptop profile after 45 s (stopped by the probe)")
    """,
    "evaluate on an empty batch": """
        import torch
        from ltldog.ltl import evaluate, parse
        print("shape", tuple(evaluate(parse("a U b"), torch.zeros(0, 5, 2), ["a", "b"]).shape))
    """,
    "evaluate on float16 values": """
        import torch
        from ltldog.ltl import evaluate, parse
        v = torch.randn(3, 5, 2, generator=torch.Generator().manual_seed(0))
        f = parse("!a U (b & X a)")
        h = evaluate(f, v.half(), ["a", "b"])
        print(h.dtype, "equal to float32:", bool(torch.allclose(h.float(), evaluate(f, v.half().float(), ["a", "b"]))))
    """,
    "parse / str / evaluate of a formula nested 300 levels": """
        import torch
        from ltldog.ltl import evaluate, parse
        text = "X(" * 300 + "a" + ")" * 300
        try:
            f = parse(text)
        except RecursionError:
            print("parse: RecursionError"); raise SystemExit
        except ValueError as e:
            print("parse:", type(e).__name__, str(e).splitlines()[0]); raise SystemExit
        for name, fn in (("str", lambda: str(f)), ("evaluate", lambda: evaluate(f, torch.zeros(2, 4, 1), ["a"]))):
            try:
                fn(); print(name, "ok", end="; ")
            except RecursionError:
                print(name, "RecursionError", end="; ")
    """,
    "`make -n lab` as root": """
        import subprocess, sys, os
        out = subprocess.run(["make", "-n", "-C", sys.argv[1], "lab", "STAMP=/dev/null", "LAB_OVERRIDES=/dev/null"],
                             capture_output=True, text=True).stdout
        line = [l for l in out.splitlines() if "jupyter lab" in l]
        print(("uid %d: " % os.getuid()) + ("--allow-root passed" if line and "--allow-root" in line[0] else "no --allow-root"))
    """,
    "save_minari without MINARI_DATASETS_PATH (HOME set to a temp folder)": """
        import os, pathlib
        from ltldog.data.maze2d import generate, save_minari
        from ltldog.envs import maze2d
        home = pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]) / "home"
        os.environ["HOME"] = str(home); os.environ.pop("MINARI_DATASETS_PATH", None)
        m = maze2d.make("umaze")
        save_minari(generate(m, 500, 0, progress=False), m, "ltldog/probe-v0")
        where = [str(p.relative_to(os.environ["LTLDOG_ARTIFACTS"])) for p in pathlib.Path(os.environ["LTLDOG_ARTIFACTS"]).rglob("probe-v0")]
        print("written to", where)
    """,
}


def run_probe(code: str, python: str, pythonpath: str, repo: str) -> tuple[str, float]:
    with tempfile.TemporaryDirectory() as store:
        env = {**os.environ, "LTLDOG_ARTIFACTS": store, "PYTHONPATH": pythonpath, "OMP_NUM_THREADS": "1",
               "PYTHONWARNINGS": "ignore"}
        env.pop("MINARI_DATASETS_PATH", None)
        tic = time.perf_counter()
        out = subprocess.run([python, "-c", "import os\n" + textwrap.dedent(code), repo], env=env,
                             capture_output=True, text=True, timeout=600)
        seconds = time.perf_counter() - tic
    if out.returncode != 0:
        last = [l for l in out.stderr.strip().splitlines() if l.strip()][-1:]
        shown = out.stdout.strip().replace("\n", " ")
        return f"{shown + ' ' if shown else ''}exit {out.returncode}: {last[0][:160] if last else ''}", seconds
    return out.stdout.strip().replace("\n", " "), seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--code", default=str(REPO), help="checkout whose ltldog (and notebooks) to probe")
    ap.add_argument("--only", default="", help="run only the probes whose name contains this text")
    args = ap.parse_args()
    print(f"| probe | outcome ({Path(args.code).name}) |\n|---|---|")
    for name, code in PROBES.items():
        if args.only not in name:
            continue
        outcome, seconds = run_probe(code, sys.executable, args.code, args.code)
        print(f"| {name} | {outcome.replace('|', '/')} ({seconds:.0f} s) |", flush=True)


if __name__ == "__main__":
    main()
