"""Every notebook runs end to end with the smoke profile, as `make` runs them (papermill)."""
import jupytext
import nbformat
import papermill
import pytest

from ltldog.paths import NOTEBOOKS

SOURCES = sorted(NOTEBOOKS.glob("*.py"))


def test_there_are_notebooks():
    assert SOURCES


@pytest.mark.parametrize("source", SOURCES, ids=lambda p: p.stem)
def test_notebook_runs_with_smoke_profile(source, tmp_path, monkeypatch):
    monkeypatch.setenv("LTLDOG_ARTIFACTS", str(tmp_path / "artifacts"))
    monkeypatch.setenv("MPLBACKEND", "agg")
    notebook = jupytext.read(source)
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                       "language": "python"}
    path = tmp_path / f"{source.stem}.ipynb"
    nbformat.write(notebook, path)
    executed = papermill.execute_notebook(
        str(path), str(tmp_path / f"{source.stem}_smoke.ipynb"),
        parameters={"profile": "smoke"}, cwd=str(NOTEBOOKS), progress_bar=False)
    assert any(c.get("metadata", {}).get("tags") == ["injected-parameters"] for c in executed.cells)
