"""Differences between two sets of results CSVs (e.g. the smoke CSVs of two commits).

    python benchmarks/compare_results.py OLD_DIR NEW_DIR [--pattern '*_smoke.csv']

Per CSV present in either folder: rows matched on their label columns (every column but
mean, std, n_groups and seed), then a markdown row with the columns added or dropped, the
rows only in one side, and how many matched cells moved (|mean difference| > 1e-9) and by
how much at most.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

VALUES = ("mean", "std", "n_groups", "seed")


def compare(old: pd.DataFrame, new: pd.DataFrame) -> dict:
    labels = [c for c in old.columns if c in new.columns and c not in VALUES]
    both = old.merge(new, on=labels, how="outer", suffixes=("_old", "_new"), indicator=True)
    matched = both[both["_merge"] == "both"]
    moved = (matched["mean_old"] - matched["mean_new"]).abs()
    return {"added columns": sorted(set(new.columns) - set(old.columns)) or "-",
            "dropped columns": sorted(set(old.columns) - set(new.columns)) or "-",
            "rows old / new": f"{len(old)} / {len(new)}",
            "only old / only new": f"{int((both['_merge'] == 'left_only').sum())} / "
                                   f"{int((both['_merge'] == 'right_only').sum())}",
            "cells moved": f"{int((moved > 1e-9).sum())} of {len(matched)}",
            "largest move": f"{moved.max():.1f}" if len(matched) else "-"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--pattern", default="*_smoke.csv")
    args = ap.parse_args()
    names = sorted({p.name for d in (args.old, args.new) for p in d.glob(args.pattern)})
    header = None
    for name in names:
        paths = args.old / name, args.new / name
        if not all(p.exists() for p in paths):
            print(f"| {name} | only in {'old' if paths[0].exists() else 'new'} |")
            continue
        row = compare(*(pd.read_csv(p) for p in paths))
        if header is None:
            header = ["CSV", *row]
            print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
        print(f"| {name} | " + " | ".join(str(v) for v in row.values()) + " |")


if __name__ == "__main__":
    main()
