"""report.to_html: the report's markdown as one page showing the PNGs beside it."""

import html as markup
import re
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest
from PIL import Image

from aif_sumo.stages import report


def _png(path, colour):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", (2, 2), colour).save(path)


def images_beside(html: str, folder: Path) -> list[str]:
    """Every <img> src of the page written into `folder`, each checked to be a relative path
    to a file inside it (as a browser resolves it: unescaped, percent-decoded)."""
    sources = [markup.unescape(src) for src in re.findall(r'<img src="([^"]*)"', html)]
    for src in sources:
        path = unquote(src)
        assert not urlsplit(src).scheme and not Path(path).is_absolute(), src
        assert (folder / path).resolve().is_relative_to(folder.resolve()), src
        assert (folder / path).is_file(), src
    return sources


def test_the_page_has_the_markdown_and_links_every_image_beside_it(tmp_path):
    _png(tmp_path / "offline" / "fig2.png", "red")
    _png(tmp_path / "replays" / "afp one.png", "blue")
    md = "\n".join(
        [
            "# aif_sumo report — run `smoke`",
            "",
            "| method | single_left |",
            "|---|---:|",
            "| AFP (ours) | 97.42 <b>x</b> |",
            "",
            "- command: `aif-sumo report --config x.toml`",
            "",
            "```toml",
            "[run]",
            'name = "a<b"',
            "```",
            "",
            "## Figures",
            "",
            "![Fig. 2 — situation model](offline/fig2.png)",
            "",
            "![replay](<replays/afp one.png>)",
            "",
        ]
    )
    html = report.to_html(md, tmp_path)

    assert html.startswith("<!doctype html>") and "<style>" in html
    assert "<h1>aif_sumo report — run <code>smoke</code></h1>" in html
    assert "<h2>Figures</h2>" in html
    assert "<table>" in html and "<th>method</th>" in html
    assert re.search(r'<td style="text-align:right">97\.42 &lt;b&gt;x&lt;/b&gt;</td>', html)
    assert "<li>command: <code>aif-sumo report --config x.toml</code></li>" in html
    code = '<pre><code class="language-toml">[run]\nname = &quot;a&lt;b&quot;\n</code></pre>'
    assert code in html
    sources = re.findall(r'<img src="([^"]*)" alt="([^"]*)"', html)
    assert [alt for _, alt in sources] == ["Fig. 2 — situation model", "replay"]
    assert images_beside(html, tmp_path) == ["offline/fig2.png", "replays/afp%20one.png"]
    assert "base64" not in html  # no copy of a PNG in the page


@pytest.mark.parametrize("src", ["figures/missing.png", "../outside.png"])
def test_an_image_not_inside_the_run_folder_is_an_error(tmp_path, src):
    _png(tmp_path / "outside.png", "red")
    with pytest.raises(FileNotFoundError, match="an image of the report"):
        report.to_html(f"![x]({src})\n", tmp_path / "run")


def test_a_src_with_a_scheme_is_left_alone(tmp_path):
    html = report.to_html("![x](https://example.org/x.png)\n", tmp_path)
    assert '<img src="https://example.org/x.png" alt="x"' in html
