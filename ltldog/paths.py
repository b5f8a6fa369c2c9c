"""Where things live: absolute paths, so notebooks and scripts run from any directory."""
from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "notebooks"
RESULTS = REPO / "results"
FIGURES = REPO / "figures"


def artifacts() -> Path:
    """Datasets and checkpoints: `LTLDOG_ARTIFACTS` if set, else `artifacts/` (git-ignored)."""
    return Path(os.environ.get("LTLDOG_ARTIFACTS", REPO / "artifacts"))
