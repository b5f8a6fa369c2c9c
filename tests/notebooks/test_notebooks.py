"""Every notebook runs end to end with the smoke profile, as `make` runs them (papermill)."""
import time

import jupytext
import nbformat
import pandas as pd
import papermill
import pytest

from ltldog.paths import FIGURES, NOTEBOOKS, REPO, RESULTS

TIDY = ["env", "method", "formulas", "metric", "mean", "std", "n_groups", "seed"]
OUTPUTS = {  # notebook -> (result CSVs, figures) it writes at the smoke profile
    "fig_maze2d_world": ([], ["maze2d_world_smoke.png"]),
    "planner_check": (["planner_check_smoke.csv"], ["planner_check_smoke.png"]),
    "table3_maze2d_ltl": (["table3_smoke.csv"], ["table3_smoke.png", "table3_smoke.pdf"]),
    "fig_maze2d_ltl": ([], ["fig_maze2d_ltl_smoke.png", "fig_maze2d_ltl_smoke.pdf"]),
    "fig_horizon": (["fig_horizon_smoke.csv"], ["fig_horizon_smoke.png", "fig_horizon_smoke.pdf"]),
    "table1_maze2d_avoidance": (["table1_smoke.csv"], ["table1_smoke.png", "table1_smoke.pdf"]),
    "table9_controllers": (["table9_smoke.csv"], ["table9_smoke.png", "table9_smoke.pdf"]),
    "table6_ablation_classifier": (["table6_smoke.csv"], ["table6_smoke.png", "table6_smoke.pdf"]),
    "fig_maze2d_avoidance": ([], ["fig_maze2d_avoidance_smoke.png", "fig_maze2d_avoidance_smoke.pdf"]),
    "table_generalisation": (["table_generalisation_smoke.csv"],
                             ["table_generalisation_smoke.png", "table_generalisation_smoke.pdf"]),
    "table5_rooms": (["table5_rooms_smoke.csv"], ["fig_rooms_smoke.png", "table5_rooms_smoke.png"]),
    "fig_pusht_world": (["pusht_demos_smoke.csv"], ["pusht_world_smoke.png", "pusht_demo_smoke.png"]),
    "fig_pusht_policy": (["fig_pusht_policy_smoke.csv"],
                         ["fig_pusht_policy_h16_0_smoke.png", "fig_pusht_policy_h192_0_smoke.png"]),
    "table2_pusht_avoidance": (["table2_pusht_avoidance_smoke.csv"],
                               ["table2_pusht_avoidance_smoke.png", "table2_pusht_avoidance_smoke.pdf"]),
    "fig_pusht_ltl": ([], ["fig_pusht_ltl_avoid_smoke.png", "fig_pusht_ltl_temporal_smoke.png"]),
    "table4_pusht_ltl": (["table4_pusht_ltl_smoke.csv"], ["table4_pusht_ltl_smoke.png", "table4_pusht_ltl_smoke.pdf"]),
}

SOURCES = sorted(NOTEBOOKS.glob("*.py"))
NOISE = ("it/s]", "s/it]", "%|", "Tqdm", "Warning:")  # progress-bar fragments and warnings in an output


def test_there_are_notebooks():
    assert SOURCES


@pytest.fixture(scope="module")
def shared_artifacts(tmp_path_factory):
    """One artifact cache for the notebooks, as `make smoke` shares one: a dataset or model the
    first notebook builds, the others read (each notebook's own work still runs)."""
    return tmp_path_factory.mktemp("artifacts")


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_notebook_runs_with_smoke_profile(source, tmp_path, monkeypatch, shared_artifacts):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(shared_artifacts))
    monkeypatch.delenv("MPLBACKEND", raising=False)  # as `make` runs them: the kernel's inline backend
    notebook = jupytext.read(source)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                       "language": "python"}
    path = tmp_path / f"{source.stem}.ipynb"
    started = time.time() - 1
    nbformat.write(notebook, path)
    executed = papermill.execute_notebook(
        str(path), str(tmp_path / f"{source.stem}_smoke.ipynb"),
        parameters={"profile": "smoke"}, cwd=str(NOTEBOOKS), progress_bar=False)
    assert any(c.get("metadata", {}).get("tags") == ["injected-parameters"] for c in executed.cells)
    csvs, figures = OUTPUTS[source.stem]
    for name in csvs:
        assert (RESULTS / name).stat().st_mtime >= started, f"{source.stem} did not write {name}"
        assert list(pd.read_csv(RESULTS / name).columns[: len(TIDY)]) == TIDY
    for name in figures:
        assert (FIGURES / name).stat().st_mtime >= started, f"{source.stem} did not write {name}"
    outputs = [o for c in executed.cells for o in c.get("outputs", [])]
    assert any("image/png" in o.get("data", {}) for o in outputs), f"{source.stem} shows no figure inline"
    texts = [o.get("text", "") for o in outputs if o.get("output_type") == "stream"]
    texts += [o["data"].get("text/plain", "") for o in outputs if o.get("output_type") == "execute_result"]
    noise = [t for t in texts if any(mark in t for mark in NOISE + (str(tmp_path), str(REPO)))]
    assert not noise, f"{source.stem} prints progress bars, warnings or local paths: {noise[:2]}"


def test_every_notebook_has_its_outputs_listed():
    assert sorted(OUTPUTS) == sorted(p.stem for p in SOURCES)


def test_a_mistyped_parameter_stops_the_notebook_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "artifacts"))
    notebook = jupytext.read(NOTEBOOKS / "table3_maze2d_ltl.py")
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path = tmp_path / "table3.ipynb"
    nbformat.write(notebook, path)
    with pytest.raises(papermill.PapermillExecutionError, match="unknown notebook parameter 'profil'.*did you mean 'profile'"):
        papermill.execute_notebook(str(path), str(tmp_path / "out.ipynb"), parameters={"profil": "smoke"},
                                   cwd=str(NOTEBOOKS), progress_bar=False)
    assert not (tmp_path / "artifacts").exists()  # stopped before building anything
    with pytest.raises(papermill.PapermillExecutionError, match="unknown profile 'smok'"):
        papermill.execute_notebook(str(path), str(tmp_path / "out.ipynb"), parameters={"profile": "smok"},
                                   cwd=str(NOTEBOOKS), progress_bar=False)


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_every_notebook_checks_its_parameters_first(source):
    cells = jupytext.read(source).cells
    index = next(k for k, c in enumerate(cells) if "parameters" in c.metadata.get("tags", []))
    assert "check_parameters(globals())" in cells[index + 1].source
