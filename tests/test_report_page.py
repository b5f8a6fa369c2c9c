"""The report page: one section per executed notebook, contents, figures embedded, no network."""
import base64
from html.parser import HTMLParser

import nbformat
import pytest

from ltldog.experiments.report_page import ORDER, build_page
from ltldog.paths import RESULTS

PNG = base64.b64encode(bytes.fromhex(  # a 1x1 PNG
    "89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c4890000000d49444154789c6360f8cfc0f0"
    "1f0005000201a5e3d4aa0000000049454e44ae426082")).decode()


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.sections, self.images, self.links, self.remote = [], 0, [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sections.append(a.get("id"))
        if tag == "img" and a.get("src", "").startswith("data:image/png;base64,"):
            self.images += 1
        if tag == "a" and a.get("href", "").startswith("#"):
            self.links.append(a["href"][1:])
        if tag in ("script", "link", "img") and (a.get("src") or a.get("href") or "").startswith("http"):
            self.remote.append(a.get("src") or a.get("href"))


def parse(path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def executed(title: str, images: int):
    cells = [nbformat.v4.new_markdown_cell(f"# {title}\n\nText."),
             nbformat.v4.new_code_cell("plot()", outputs=[
                 nbformat.v4.new_output("stream", name="stderr", text="training:  50%|#####     | 1/2 [00:01<?, ?it/s]"),
                 *[nbformat.v4.new_output("display_data", data={"image/png": PNG}) for _ in range(images)]])]
    return nbformat.v4.new_notebook(cells=cells)


def test_the_page_has_a_section_and_the_figures_of_every_executed_notebook(tmp_path):
    for name, images in ((ORDER[0], 2), (ORDER[2], 1)):
        nbformat.write(executed(f"Title of {name}", images), tmp_path / f"{name}_laptop.ipynb")
    out = build_page("laptop", tmp_path / "report.html", tmp_path)
    page, html = parse(out), out.read_text()
    assert page.sections == [ORDER[0], ORDER[2]] and page.images == 3 and not page.remote
    assert ORDER[0] in page.links and ORDER[2] in page.links and f"{ORDER[1]}: not executed" in html
    assert "Title of" in html and "it/s" not in html and "plot()" not in html  # code hidden, stderr dropped


def test_no_executed_notebook_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no executed notebook"):
        build_page("laptop", tmp_path / "report.html", tmp_path)


def test_the_committed_laptop_page_holds_every_figure_of_its_notebooks():
    page_path = RESULTS / "report.html"
    if not page_path.exists():
        pytest.fail("results/report.html is missing: run `make report`")
    page = parse(page_path)
    images = {}
    for name in ORDER:
        path = RESULTS / "notebooks" / f"{name}_laptop.ipynb"
        if path.exists():
            nb = nbformat.read(path, as_version=4)
            images[name] = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert page.sections == list(images) and not page.remote
    assert page.images == sum(images.values())
