"""report.to_html: the report's markdown as one page that opens offline."""

import base64
import re

from PIL import Image

from aif_sumo.stages import report


def _png(path, colour):
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", (2, 2), colour).save(path)
    return path.read_bytes()


def test_the_page_has_the_markdown_and_every_image_inlined(tmp_path):
    red = _png(tmp_path / "offline" / "fig2.png", "red")
    blue = _png(tmp_path / "replays" / "afp one.png", "blue")
    md = "\n".join([
        "# aif_sumo report — run `smoke`", "",
        "| method | single_left |", "|---|---:|", "| AFP (ours) | 97.42 <b>x</b> |", "",
        "- command: `aif-sumo report --config x.toml`", "",
        "```toml", "[run]", 'name = "a<b"', "```", "",
        "## Figures", "", "![Fig. 2 — situation model](offline/fig2.png)", "",
        "![replay](<replays/afp one.png>)", "",
    ])  # fmt: skip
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
    prefix = "data:image/png;base64,"
    assert all(src.startswith(prefix) for src, _ in sources)
    assert [base64.b64decode(src.removeprefix(prefix)) for src, _ in sources] == [red, blue]
    assert 'src="offline/' not in html and 'src="replays/' not in html


def test_a_src_with_a_scheme_is_left_alone(tmp_path):
    html = report.to_html("![x](https://example.org/x.png)\n", tmp_path)
    assert '<img src="https://example.org/x.png" alt="x"' in html
