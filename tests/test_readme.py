"""The README's results block is what the committed CSVs say, and the README stays a front door."""
import pytest

from ltldog.experiments import readme_tables
from ltldog.paths import REPO


def test_the_readme_results_block_matches_the_csvs():
    assert readme_tables.block_of((REPO / "README.md").read_text()) == readme_tables.render("laptop"), \
        "README.md's results block differs from results/*_laptop.csv: run `make readme`"


def test_rewrite_replaces_only_the_block(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{readme_tables.BEGIN}\nstale\n{readme_tables.END}\n\nrest\n")
    assert readme_tables.rewrite(readme) and not readme_tables.rewrite(readme)
    text = readme.read_text()
    assert text.startswith("# title\n\n") and text.endswith("\n\nrest\n") and "stale" not in text
    assert "| U-Maze | training |" in text


def test_a_readme_without_markers_is_refused(tmp_path):
    with pytest.raises(ValueError, match="no generated results block"):
        readme_tables.block_of("# nothing here\n")


def test_the_readme_is_short_and_has_no_history():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 220
    assert "issue" not in text.lower() and "2026-" not in text


def test_table4_gains_the_position_variant_rows_but_not_a_second_baseline(tmp_path):
    rows = "method,formulas,metric,mean,std\n{}"
    (tmp_path / "table4.csv").write_text(rows.format("diffusion_policy,test,score,0.1,0.0\nltldog_s,test,score,0.2,0.0\n"))
    merged = readme_tables._with_positions(tmp_path / "table4.csv", tmp_path / "positions.csv")
    assert list(merged["method"]) == ["diffusion_policy", "ltldog_s"]
    (tmp_path / "positions.csv").write_text(
        rows.format("diffusion_policy,test,score,0.1,0.0\nltldog_r_positions,test,score,0.3,0.0\n"))
    merged = readme_tables._with_positions(tmp_path / "table4.csv", tmp_path / "positions.csv")
    assert list(merged["method"]) == ["diffusion_policy", "ltldog_s", "ltldog_r_positions"]
