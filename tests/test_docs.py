"""README.md and docs/: every results figure a page states is written by the code
(`aif_sumo.docs`) from the committed results, the configuration page from the config's own
fields, and every link between pages and to the repository's files resolves."""

import dataclasses
import re

from aif_sumo import docs
from aif_sumo.config import Config

from .conftest import ROOT

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
# a results figure: a share with decimals, or a difference in points
FIGURE = re.compile(r"\b\d+\.\d+ ?%|\b\d+\.\d+ points\b")


def test_every_page_agrees_with_the_committed_results_and_the_code():
    assert docs.stale() == []


def test_a_figure_edited_by_hand_is_found(tmp_path):
    page = next(p for p in docs.pages() if docs.BLOCK.search(p.read_text()))
    text = page.read_text()
    block = docs.BLOCK.search(text)
    figure = re.search(r"\d+\.\d", block["body"])
    edited = (
        text[: block.start("body") + figure.start()]
        + "0.1"
        + text[block.start("body") + figure.end() :]
    )
    assert edited != text
    copy = tmp_path / page.name
    copy.write_text(edited)
    assert docs.stale([copy]) == [f"{copy}: block {block['name']!r} is not what the results give"]


def test_no_page_states_a_results_figure_by_hand():
    for page in docs.pages():
        # a figure in a code span is what a command prints (an error message, say): an example
        hand = re.sub(r"`[^`\n]*`", "", docs.outside_blocks(page.read_text()))
        assert not FIGURE.findall(hand), (page.name, FIGURE.findall(hand)[:5])


def test_the_configuration_page_lists_every_key_of_every_table():
    text = (ROOT / docs.CONFIGURATION).read_text()
    listed, table = set(), None
    for line in text.splitlines():
        if line.startswith("## ["):
            table = line[3:].strip()
        elif m := re.match(r"\| `(\w+)` \|", line):
            listed.add(f"{table} {m[1]}")
    assert listed == docs.keys()
    assert {f"[{s.name}]" for s in dataclasses.fields(Config) if s.name != "path"} == {
        k.split()[0] for k in listed
    }


def test_every_link_between_pages_and_to_the_repository_resolves():
    for page in docs.pages():
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a web address or an anchor in the page
            path = (page.parent / target.split("#")[0]).resolve()
            assert path.exists(), f"{page.relative_to(ROOT)}: {target} does not exist"
