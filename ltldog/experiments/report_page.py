"""One self-contained HTML page of a profile's executed notebooks (`make report`).

    python -m ltldog.experiments.report_page [--profile laptop] [--out results/report.html]

The executed notebooks `results/notebooks/<name>_<profile>.ipynb`, in the order of the
paper's experiment section, become one notebook (a contents list first, each notebook a
section anchored at its name, code hidden, outputs and text kept, stderr and widgets dropped) that nbconvert's HTML
exporter writes with its figures embedded as data URIs, so the page needs no other file.
A notebook not executed at that profile is listed as such in the contents.
"""
from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Sequence

import nbformat
from nbconvert import HTMLExporter

from ..integrity import verified_file
from ..paths import RESULTS

ORDER = ("fig_maze2d_world", "planner_check", "table3_maze2d_ltl", "fig_maze2d_ltl", "fig_horizon",
         "table1_maze2d_avoidance", "table9_controllers", "table6_ablation_classifier", "fig_maze2d_avoidance",
         "fig_pusht_world", "fig_pusht_policy", "table2_pusht_avoidance", "table4_pusht_ltl", "table4_pusht_ltl_positions",
         "fig_pusht_ltl", "table5_rooms", "table_generalisation")


def title_of(notebook) -> str | None:
    """The first markdown heading of a notebook, without its hashes."""
    for cell in notebook.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("#"):
                    return line.lstrip("#").strip()
    return None


def shown(output) -> bool:
    """Whether a cell output belongs on the page: not stderr (warnings, progress bars) and not a
    widget (which a static page cannot draw)."""
    return not (output.get("name") == "stderr" or "application/vnd.jupyter.widget-view+json" in output.get("data", {}))


def merged_notebook(profile: str, folder: Path, names: Sequence[str] = ORDER):
    """(notebook, {name: title or None when not executed}): the sections, contents first."""
    merged, titles = nbformat.v4.new_notebook(nbformat_minor=5), {}
    for name in names:
        path = Path(folder) / f"{name}_{profile}.ipynb"
        if not path.exists():
            titles[name] = None
            continue
        notebook = nbformat.read(path, as_version=4)
        titles[name] = title_of(notebook) or name
        merged.cells.append(nbformat.v4.new_markdown_cell(f'<section id="{name}"></section>'))
        for cell in notebook.cells:
            tags = cell.get("metadata", {}).get("tags", [])
            if "parameters" in tags or "injected-parameters" in tags:
                continue
            cell["id"] = f"{name}-{len(merged.cells)}"
            if cell.cell_type == "code":
                cell.outputs = [o for o in cell.outputs if shown(o)]
            merged.cells.append(cell)
    contents = [f"# LTLDoG reproduction: results at the `{profile}` profile", "",
                "Each section is an executed notebook (`results/notebooks/`); code is hidden.", ""]
    contents += [f"- [{title}](#{name})" if title else f"- {name}: not executed at this profile"
                 for name, title in titles.items()]
    merged.cells.insert(0, nbformat.v4.new_markdown_cell("\n".join(contents)))
    merged.metadata["title"] = f"LTLDoG reproduction ({profile})"
    return merged, titles


def offline(html: str) -> str:
    """The page without the scripts nbconvert loads from the network (require.js, MathJax,
    mermaid): nothing in the notebooks needs them, and the page must open without one."""
    html = re.sub(r'<script[^>]*\bsrc="https?://[^"]*"[^>]*>\s*</script>\s*', "", html)
    return re.sub(r'<script type="module">(?:(?!</script>).)*https?://(?:(?!</script>).)*</script>\s*', "", html,
                  flags=re.S)


def build_page(profile: str, out: Path | None = None, folder: Path | None = None) -> Path:
    """Write the page of `profile`'s executed notebooks to `out` (atomically); returns it."""
    out = Path(out or RESULTS / "report.html")
    merged, titles = merged_notebook(profile, Path(folder or RESULTS / "notebooks"))
    if not any(titles.values()):
        raise FileNotFoundError(f"no executed notebook of profile {profile!r} under {folder or RESULTS / 'notebooks'}")
    exporter = HTMLExporter(template_name="lab", exclude_input=True, exclude_input_prompt=True,
                            exclude_output_prompt=True)
    html = offline(exporter.from_notebook_node(merged)[0])
    with verified_file(out, record=False) as tmp:  # a page, not an artifact
        tmp.write_text(html, encoding="utf-8")
    return out


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    print(build_page(args.profile, args.out))


if __name__ == "__main__":
    main()
