"""report: results/<run>/report.md and a self-contained report.html (images embedded) from
the stored outputs of the earlier stages — Table 1 beside the paper's, the paper's figures,
and how the numbers were made (config, seed, package versions, command)."""

from __future__ import annotations

import base64
import mimetypes
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit

from markdown_it import MarkdownIt

from aif_sumo import methods, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.rollout import OUTCOMES
from aif_sumo.scenario import find_scenario

FIGURES = [
    ("Fig. 2 — situation model (single object)", "offline/fig2_single_left.png"),
    ("Fig. 2 — situation model (two objects)", "offline/fig2_multi_left.png"),
    ("Fig. 3 — actions per episode and success rate over training", "online/fig3.png"),
    ("Fig. 4a — TM of the situation model (single object)", "online/fig4a_single.png"),
    ("Fig. 4b — TM after incremental learning (single object)", "online/fig4b_single.png"),
    ("Fig. 4a — TM of the situation model (two objects)", "online/fig4a_multi.png"),
    ("Fig. 4b — TM after incremental learning (two objects)", "online/fig4b_multi.png"),
    ("Fig. 5 — exploration, imitation cost, free energy and outcomes over training",
     "online/fig5.png"),
]  # fmt: skip


@dataclass(frozen=True)
class ReportSummary:
    table: str  # Table 1 as markdown
    path: str

    def lines(self) -> list[str]:
        return [*table1_lines(self.table), f"report: written to {self.path} and report.html"]


def table1_lines(table: str) -> list[str]:
    """Table 1 as `aif-sumo report` prints it."""
    return ["Table 1 — overtake % (95% Wilson interval) [the paper's figure]", table]


def summary(config: Config):
    """eval's summary as a DataFrame, one row per method and scenario."""
    columns = ["method", "scenario", "episodes"] + [f"{o}_{k}" for o in OUTCOMES
                                                     for k in ("pct", "lo", "hi")]  # fmt: skip
    path = config.run_dir / "eval" / "summary.parquet"
    return store.read_table(path, columns, stage="eval").to_pandas()


def run(config: Config, executor: Executor = IN_PROCESS) -> ReportSummary:
    """Write the report (in this process: `executor` unused)."""
    out = config.run_dir
    df = summary(config)
    table = table1(df)
    md = "\n".join([
        f"# aif_sumo report — run `{config.run.name}`", "",
        "Learned agents tested with learning frozen, on test seeds never used in training. "
        "Overtake % (95% Wilson interval) per method and scenario; the paper's figure in "
        "brackets where it gives one.", "",
        table, "", *verdicts(df), "",
        "## All outcomes", "", outcomes_table(df), "",
        "## Figures", "",
        *[f"### {title}\n\n![{title}]({path})\n" for title, path in FIGURES
          if (out / path).is_file()],
        "## Replays", "",
        "One test episode each method passed and one it did not (the first by scenario and "
        "seed), played again headless; footprints every second, darker as time goes on. "
        "Watch one in sumo-gui, or make a GIF of it, with the command under it.", "",
        *replays(config),
        "## How these numbers were made", "",
        f"- command: `aif-sumo report --config {config.path}` after "
        "`demos`, `offline`, `online`, `baselines` and `eval` with the same config",
        f"- run seed: {config.run.seed}",
        "- package versions: " + ", ".join(f"{k} {v}" for k, v in store.versions().items()),
        "", "Config:", "", "```toml", _config_text(config), "```", "",
    ])  # fmt: skip
    store.write_text(out / "report.md", md)
    store.write_text(out / "report.html", to_html(md, out))
    return ReportSummary(table, str(out / "report.md"))


def replays(config: Config) -> list[str]:
    """Markdown for one success and one failure per method, with their stills drawn from
    headless replays into results/<run>/replays/ (and only theirs: the stills of an earlier
    report go)."""
    from aif_sumo import figures, replay  # matplotlib: slow to import, so only where it draws

    rows = store.read_table(config.run_dir / "eval" / "episodes.parquet",
                            ["method", "scenario", "seed", "outcome"], stage="eval")  # fmt: skip
    df = rows.to_pandas()
    order = {s: i for i, s in enumerate(config.eval.scenarios)}
    df = df.assign(rank=df.scenario.map(order)).sort_values(["rank", "seed"], kind="stable")
    lines, drawn = [], set()
    for method in config.eval.methods:
        mine = df[df.method == method]
        label = methods.get(method).label
        for passed in (True, False):
            pick = mine[(mine.outcome == "overtake") == passed].head(1)
            if pick.empty:
                lines += [f"- {label} {'passed' if passed else 'failed'} no episode", ""]
                continue
            scenario, seed = pick.scenario.iloc[0], int(pick.seed.iloc[0])
            episode = replay.replay(config, method, scenario, seed)
            learner = find_scenario(config.run.scenarios_dir, scenario).learner.id
            title = f"{label} in {scenario}, test seed {seed}: {episode.outcome}"
            still = f"replays/{method}-{scenario}-{seed}.png"
            figures.replay_still(episode, learner, title, config.run_dir / still)
            drawn.add(config.run_dir / still)
            command = (f"aif-sumo replay --run {config.run_dir} --method {method} "
                       f"--scenario {scenario} --seed {seed} --gui")  # fmt: skip
            lines += [f"### {title}", "", f"![{title}]({still})", "", f"`{command}`", ""]
    for old in (config.run_dir / "replays").glob("*.png"):
        if old not in drawn:
            old.unlink()
    return lines


def _config_text(config: Config) -> str:
    try:
        return Path(config.path).read_text().strip()
    except OSError:
        return "(defaults)"


def table1(df) -> str:
    """Table 1: a row per scenario, a column per method (overtake % and interval)."""
    shown = list(dict.fromkeys(df.method))
    head = "| scenario | " + " | ".join(_label(m) for m in shown) + " |"
    lines = [head, "|---" * (len(shown) + 1) + "|"]
    for scenario in dict.fromkeys(df.scenario):
        cells = []
        for m in shown:
            r = df[(df.method == m) & (df.scenario == scenario)]
            if r.empty:
                cells.append("—")
                continue
            r = r.iloc[0]
            cell = f"{r.overtake_pct:.2f} ({r.overtake_lo:.1f}–{r.overtake_hi:.1f})"
            paper = _paper(m, scenario)
            cells.append(cell + (f" [{paper:.2f}]" if paper is not None else ""))
        lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcomes_table(df) -> str:
    lines = ["| method | scenario | episodes | " + " | ".join(f"{o} %" for o in OUTCOMES) + " |",
             "|---" * (3 + len(OUTCOMES)) + "|"]  # fmt: skip
    for r in df.itertuples():
        cells = [f"{getattr(r, o + '_pct'):.2f}" for o in OUTCOMES]
        lines.append(f"| {_label(r.method)} | {r.scenario} | {r.episodes} | "
                     + " | ".join(cells) + " |")  # fmt: skip
    return "\n".join(lines)


def verdicts(df) -> list[str]:
    """Plain sentences: where AFP falls short of the paper or of a baseline."""
    lines = []
    afp = df[df.method == "afp"].set_index("scenario")
    if afp.empty:
        return ["AFP was not evaluated in this run."]
    for scenario, r in afp.iterrows():
        paper = _paper("afp", scenario)
        ours = r.overtake_pct
        if paper is not None and ours < paper:
            lines.append(
                f"- {scenario}: AFP overtakes in {ours:.2f}%, "
                f"{paper - ours:.2f} points below the paper's {paper:.2f}%."
            )
        for other in df[(df.scenario == scenario) & (df.method != "afp")].itertuples():
            if other.overtake_pct >= ours:
                name = _label(other.method)
                lines.append(
                    f"- {scenario}: AFP ({ours:.2f}%) is not ahead of {name} "
                    f"({other.overtake_pct:.2f}%)."
                )
    return lines or ["AFP is at or above the paper's figure and ahead of every other method "
                     "in every row."]  # fmt: skip


def _label(method: str) -> str:
    """The method's name in the report (a run may hold a method no longer registered)."""
    return methods.METHODS[method].label if method in methods.METHODS else method


def _paper(method: str, scenario: str) -> float | None:
    """The paper's overtake % for the method in the scenario, where it gives one."""
    return methods.METHODS[method].paper.get(scenario) if method in methods.METHODS else None


def to_html(md: str, base: Path) -> str:
    """The markdown (CommonMark and tables) as one HTML page with every image inlined, so it
    opens offline: an image's src, a path relative to `base`, becomes a data: URI."""
    parser = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = parser.parse(md)
    for token in tokens:
        for child in token.children or []:
            if child.type == "image":
                child.attrSet("src", _inline(str(child.attrGet("src")), base))
    body = parser.renderer.render(tokens, parser.options, {})
    style = ("body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em}"
             "img{max-width:100%}pre{background:#f4f4f4;padding:.5em}")  # fmt: skip
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>aif_sumo report</title>"
            f"<style>{style}</style></head><body>{body}</body></html>\n")  # fmt: skip


def _inline(src: str, base: Path) -> str:
    """An image's src as a data: URI of the file it names under `base` (a src with a scheme,
    such as data: or https:, is left as it is)."""
    if urlsplit(src).scheme:
        return src
    path = base / unquote(src)  # markdown-it percent-encodes the link
    mime = mimetypes.guess_type(path.name)[0] or "image/png"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()}"
