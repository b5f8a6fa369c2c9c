"""Reporting a table: mean ± std cells, the comparison with the paper, quoted numbers, figures.

The paper's numbers live in one file, `paper_tables.csv` beside this module: every number
of the paper's tables (I-VI, VIII, IX; VII holds text), one row per cell with its table,
LaTeX label, env, method, formula set, controller, metric (the paper's quantity: its
satisfaction is the authors' DTL reading in Maze2d), mean, std and the column it stands in.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import pandas as pd

from ..paths import FIGURES

PAPER_TABLES = Path(__file__).with_name("paper_tables.csv")
KEYS = ("env", "method", "formulas", "controller")


def paper_table(table: str) -> pd.DataFrame:
    """The rows of the paper's table `table` ("I", "III", ...)."""
    rows = pd.read_csv(PAPER_TABLES, dtype={"controller": str}, keep_default_na=False)
    rows = rows[rows["table"] == table]
    if rows.empty:
        known = sorted(pd.read_csv(PAPER_TABLES)["table"].unique())
        raise ValueError(f"the paper has no table {table!r} with numbers; known: {known}")
    return rows.assign(mean=rows["mean"].astype(float),
                       std=pd.to_numeric(rows["std"], errors="coerce")).reset_index(drop=True)


def cell_text(mean: float, std: float, digits: int = 1) -> str:
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def cells(result: pd.DataFrame, index: Sequence[str], columns: Sequence[str], *, order: Sequence[str] | None = None,
          rows: Sequence | None = None, digits: int = 1) -> pd.DataFrame:
    """A tidy result as the paper prints it: "mean ± std" cells, `index` x `columns` (metrics
    in `order` where given, index rows in `rows` order where given)."""
    text = result.assign(value=[cell_text(m, s, digits) for m, s in zip(result["mean"], result["std"])])
    table = text.pivot_table(index=list(index), columns=list(columns), values="value", aggfunc="first")
    if order is not None:
        level = list(columns).index("metric")
        table = table.reindex(columns=[c for c in order if c in table.columns.get_level_values(level)],
                              level=level if len(columns) > 1 else None)
    if rows is not None:
        table = table.reindex(index=[r for r in rows if r in table.index])
    return table


def compare(result: pd.DataFrame, table: str, *, metrics: Mapping[str, str] | None = None,
            index: Sequence[str] = ("env", "method", "formulas")) -> pd.DataFrame:
    """Ours against the paper's table `table`, per cell: ours, paper, difference (ours - paper).
    `metrics` maps a paper metric to the one of ours it is read against (e.g. planning_sat to
    planning_sat_dtl); unmapped metrics are read against ours of the same name."""
    paper = paper_table(table)
    paper = paper.assign(metric=paper["metric"].map(lambda m: (metrics or {}).get(m, m)))
    on = [k for k in KEYS if k in result.columns and (paper[k] != "").all()] + ["metric"]
    both = result.merge(paper[on + ["mean"]].rename(columns={"mean": "paper"}), on=on)
    both = both.assign(ours=both["mean"].round(1), difference=(both["mean"] - both["paper"]).round(1))
    columns = ["metric"] + (["controller"] if "controller" in on and "controller" not in index else [])
    return both.pivot_table(index=list(index), columns=columns, values=["ours", "paper", "difference"]).round(1)


def quote(result: pd.DataFrame, digits: int = 1, **where) -> str:
    """The "mean ± std" text of the one row of `result` matching `where` (for prose that quotes a number)."""
    rows = result
    for key, value in where.items():
        rows = rows[rows[key] == value]
    if len(rows) != 1:
        raise ValueError(f"{len(rows)} rows match {where}, expected one")
    return cell_text(float(rows["mean"].iloc[0]), float(rows["std"].iloc[0]), digits)


def save_figure(fig, name: str, formats: Sequence[str] = ("png", "pdf"), dpi: int = 120) -> None:
    """Save `fig` as figures/<name>.<ext> for each format (returns nothing, so a notebook cell
    that ends with it shows the figure, not local paths)."""
    FIGURES.mkdir(exist_ok=True)
    for ext in formats:
        fig.savefig(FIGURES / f"{name}.{ext}", dpi=dpi)
