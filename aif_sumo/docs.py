"""The figures of README.md and docs/, written from the committed results: no page states a
results figure by hand.

A page holds each results table in a generated block,

    <!-- generated: table1 -->
    ...
    <!-- /generated -->

which `python -m aif_sumo.docs` (`make docs`) rewrites from `results/` and
`results/bench.json`; `docs/configuration.md` is written whole, from the config's own fields
(their defaults, ranges and the comments above them in `aif_sumo/config.py`).
`python -m aif_sumo.docs --check` changes nothing and fails, naming the page and block, when
a committed page disagrees with what the results give (`tests/test_docs.py` runs it).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import re
import sys
import tokenize
from pathlib import Path

import pandas as pd

from aif_sumo import config as config_module
from aif_sumo import methods, store
from aif_sumo import oncoming as tier
from aif_sumo.config import RL_LEARNERS, BaselinesConfig, Config, EvalConfig, load_config
from aif_sumo.stages import report

ROOT = Path(__file__).resolve().parent.parent
CONFIGURATION = "docs/configuration.md"
BLOCK = re.compile(
    r"(<!-- generated: (?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)"
    r"(<!-- /generated -->)",
    re.S,
)
# the runs whose results the blocks show, by their configs (paths from the repository)
PAPER, GENERALIZE, VALIDATE, VALIDATE_SENSING, ADAPT, ONCOMING, ONCOMING_HELD_OUT = (
    f"pipelines/{n}.toml"
    for n in (
        "paper",
        "generalize",
        "validate",
        "validate_sensing",
        "adapt",
        "oncoming",
        "oncoming_held_out",
    )
)


def _config(path: str) -> Config:
    """A pipeline config, its paths from the repository's folder (where this runs)."""
    return load_config(path)


def _label(method: str) -> str:
    """A method's name in the tables; DQN's and PPO's too where the rl extra, which
    registers them, is not installed (`make test`): the pages read the same either way."""
    if method in methods.METHODS:
        return methods.METHODS[method].label
    return method.upper() if method in RL_LEARNERS else method


def _source(path: str) -> str:
    return f"*From `{path}`'s results (`results/{_config(path).run.name}/`).*"


def table1() -> str:
    """Table 1: the safe overtake % per method and row (mean over training runs), the mean
    over the rows and the worst run of any row."""
    df = report.summary(_config(PAPER))
    rows = list(dict.fromkeys(df.scenario))
    head = "| method | " + " | ".join(rows) + " | mean | worst run |"
    lines = [head, "|---" * (len(rows) + 3) + "|"]
    for method in dict.fromkeys(df.method):
        mine = df[df.method == method].set_index("scenario")
        lines.append(
            f"| {_label(method)} | "
            + " | ".join(f"{mine.overtake_pct[r]:.1f}" for r in rows)
            + f" | {mine.overtake_pct.mean():.1f} | {_worst_run(mine)} |"
        )
    return "\n".join(
        [
            _source(PAPER) + " Safe overtake % on the test seeds, the mean over "
            "training runs; worst run: the lowest of any row (— : not trained).",
            "",
            *lines,
        ]
    )


def _worst_run(mine) -> str:
    """A method's worst run over its rows (`report.summary`'s worst_pct), "—" untrained."""
    worst = mine.worst_pct.min()
    return "—" if pd.isna(worst) else f"{worst:.1f}"


def generalization() -> str:
    """The held-out suite: per method, the mean safe overtake % over its families, in how
    many it reaches 90%, and its worst family."""
    df = report.summary(_config(GENERALIZE))
    n = df.scenario.nunique()
    lines = [
        "| method | mean over the families | families at 90% or more | worst family |",
        "|---|---|---|---|",
    ]
    for method in dict.fromkeys(df.method):
        mine = df[df.method == method].set_index("scenario").overtake_pct
        lines.append(
            f"| {_label(method)} | {mine.mean():.1f} | {(mine >= 90).sum()} "
            f"of {n} | {mine.idxmin()} {mine.min():.1f} |"
        )
    return "\n".join(
        [
            _source(GENERALIZE) + " Safe overtake % on held-out roads no learner "
            "trained on, the mean over training runs.",
            "",
            *lines,
        ]
    )


def validation() -> str:
    """The validation table: per method and row, the mean and the worst run."""
    return _validation(VALIDATE, "")


def validation_sensing() -> str:
    """The validation table with a worse sensor than training's."""
    sensor = _config(VALIDATE_SENSING).eval
    noise = " and ".join(f"{r**0.5:g}" for r in dict.fromkeys(sensor.sensor_R_m2))
    return _validation(
        VALIDATE_SENSING,
        f", with a sensor of {noise} m noise that loses {100 * sensor.sensor_drop:g}% of its steps",
    )


def _validation(path: str, sensor: str) -> str:
    df = report.summary(_config(path))
    rows = list(dict.fromkeys(df.scenario))
    lines = ["| method | " + " | ".join(rows) + " | mean |", "|---" * (len(rows) + 2) + "|"]
    for method in dict.fromkeys(df.method):
        mine = df[df.method == method].set_index("scenario")
        lines.append(
            f"| {_label(method)} | "
            + " | ".join(
                f"{mine.overtake_pct[r]:.1f} (worst {mine.worst_pct[r]:.0f})" for r in rows
            )
            + f" | {mine.overtake_pct.mean():.2f} |"
        )
    return "\n".join(
        [
            _source(path) + f" Safe overtake % on validation seeds{sensor}, the "
            "mean over training runs and the worst run.",
            "",
            *lines,
        ]
    )


def oncoming() -> str:
    """The oncoming tier's table (`_tier`)."""
    return _tier(ONCOMING)


def oncoming_held_out() -> str:
    """The oncoming tier's held-out variants' table (`_tier`)."""
    return _tier(ONCOMING_HELD_OUT)


def _tier(path: str) -> str:
    """Per method, the safe overtake % per family and its mean, and over every family the
    shares of head-on collisions, clearance near misses and timeouts."""
    config = _config(path)
    df = report.summary(config)
    rows = list(dict.fromkeys(df.scenario))
    head = ["method", *rows, "mean", "worst run", "head-on %", "clearance < 1 s %", "timeout %"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    # the tier's measures over all of a method's episodes, as of one family "all"
    over = tier.measures(report.tier_episodes(config).assign(scenario="all"))
    over = over.set_index("method")
    for method in dict.fromkeys(df.method):
        mine = df[df.method == method].set_index("scenario")
        pct = [mine.overtake_pct[r] for r in rows]
        label = _label(method) + (tier.PRIVILEGED if method == "sumo" else "")
        shares = [over.loc[method, m] for m in ("head-on %", "clearance < 1 s %", "timeout %")]
        lines.append(
            f"| {label} | "
            + " | ".join(f"{p:.1f}" for p in [*pct, sum(pct) / len(pct)])
            + f" | {_worst_run(mine)}"
            + "".join(f" | {p:.1f}" for p in shares)
            + " |"
        )
    return "\n".join(
        [
            _source(path) + " Safe overtake % on the test seeds of each family, the "
            "mean over training runs; worst run: the lowest of any family (— : not trained); "
            "the last three columns over all its episodes.",
            "",
            *lines,
        ]
    )


def adaptation() -> str:
    config = _config(ADAPT)
    return "\n".join([_source(ADAPT), "", report.adaptation_table(config)])


def safety() -> str:
    """How AFP's test episodes ended beyond a safe overtake, and the jerk of its safe ones
    against SUMO's driver's."""
    df = report.episodes(_config(PAPER))
    lines = [
        "| method | near miss % | off road % | collision % | timeout % | 95th percentile "
        "max \\|jerk\\| [m/s³] |",
        "|---|---|---|---|---|---|",
    ]
    for method in ("afp", "afp_no_preference", "qlearning_masked", "rule", "sumo"):
        mine = df[df.method == method]
        if mine.empty:
            continue
        share = {
            o: 100 * (mine.outcome == o).mean()
            for o in ("near_miss", "off_road", "collision", "timeout")
        }
        safe = mine[mine.outcome == "overtake"].max_abs_jerk_mps3.dropna()
        jerk = f"{safe.quantile(0.95):.1f}" if len(safe) else "—"
        lines.append(
            f"| {_label(method)} | "
            + " | ".join(f"{v:.2f}" for v in share.values())
            + f" | {jerk} |"
        )
    return "\n".join([_source(PAPER) + " Over every test episode of the six rows.", "", *lines])


def bench() -> str:
    """The performance figures `make bench` measured, as ratios in one run."""
    b = json.loads((ROOT / "results" / "bench.json").read_text())
    rows = [
        ("SUMO steps per second, libsumo", f"{b['backends']['libsumo_steps_per_s']:.0f}"),
        ("traci's speed over libsumo's", f"{b['backends']['traci_over_libsumo']:.2f}"),
        (
            "AFP's step over a bare SUMO step (speed)",
            f"{b['afp_step_cost']['afp_over_bare']['median']:.2f}",
        ),
        (
            "training, 2 workers over 1 (episodes per second)",
            f"{b['training_workers']['b_over_a']['median']:.2f}",
        ),
        (
            "eval, 2 workers over 1 (episodes per second)",
            f"{b['eval_workers']['b_over_a']['median']:.2f}",
        ),
        (
            "a decision with the learned configurations over the expert's alone (time)",
            f"{b['afp_growth_cost']['cost_learned_over_expert']['median']:.2f}",
        ),
    ]
    if "afp_looking_cost" in b:
        rows.append(
            (
                "a decision looking before it leaps over one that does not, on the oncoming "
                "tier (time)",
                f"{b['afp_looking_cost']['cost_looking_over_plain']['median']:.2f}",
            )
        )
    f = b.get("sumo_floor")
    if f and "floor_with_gradients_s" in f:
        rows += [
            ("the protocol's wall time over its SUMO floor", f"{f['wall_over_floor']:.2f}"),
            (
                "the protocol's wall time over its floor of SUMO and the deep-RL updates",
                f"{f['wall_over_floor_with_gradients']:.2f}",
            ),
        ]
    machine = b["machine"]
    lines = [
        f"*From `results/bench.json` (`make bench`; {machine['cpus']} cores, Python "
        f"{machine['python']}, medians of paired runs; the code timed: "
        f"{b.get('code', 'not recorded')}).*",
        "",
        "| measure | value |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in rows),
    ]
    if f:
        rl = {
            m: v["floor_s"] for m, v in b.get("gradient_floor", {}).items() if isinstance(v, dict)
        }
        lines += [
            "",
            "| stage (last `make run`) | wall [s] | SUMO floor [s] | deep-RL updates [s] |",
            "|---|---|---|---|",
        ]
        for name, st in f["stages"].items():
            updates = sum(rl.values()) if name == "paper/baselines" else 0
            timed = f"{updates:.0f}" if rl else "not timed"
            lines.append(f"| {name} | {st['wall_s'] or 0:.0f} | {st['floor_s']:.0f} | {timed} |")
    return "\n".join(lines)


BLOCKS = {
    f.__name__: f
    for f in (
        table1,
        generalization,
        validation,
        validation_sensing,
        adaptation,
        oncoming,
        oncoming_held_out,
        safety,
        bench,
    )
}


# --- the configuration page --------------------------------------------------------------


def _comments(source: str) -> dict[tuple[str, str], str]:
    """(class, field) → what the config module's source says of the field: the comment
    lines right above it and the one on its line. A field right below another, with no
    comment of its own, is of that one's group (the comment above says both)."""
    comments = {
        t.start[0]: t.string.lstrip("#").strip()
        for t in tokenize.generate_tokens(io.StringIO(source).readline)
        if t.type == tokenize.COMMENT
    }
    out: dict[tuple[str, str], str] = {}
    pending: list[str] = []
    cls = head = None  # the class, and the first field of the group the last field is in
    for i, line in enumerate(source.splitlines(), 1):
        stripped = line.strip()
        if line.startswith("class "):
            cls, pending, head = line.split()[1].split("(")[0].rstrip(":"), [], None
        elif stripped.startswith("#"):
            pending.append(comments[i])
            head = None
        elif cls and (field := re.match(r"    (\w+): ", line)):
            name = field[1]
            said = " ".join([*pending, comments.get(i, "")]).strip()
            if said:
                head = name
            out[(cls, name)] = said or (f"see `{head}`" if head else "")
            pending = []
        elif not stripped:
            pending, head = [], None
    return out


def _range(meta: dict) -> str:
    if meta.get("choices"):
        return ", ".join(f"`{c}`" for c in meta["choices"])
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    text = f"[{lo}, {hi}]"
    if meta.get("length"):
        text = f"{meta['length']} values in " + text
    return text + (", or [] (unset)" if meta.get("unset_ok") else "")


def configuration() -> str:
    """docs/configuration.md: every key of every table, with its default, range and meaning,
    from the config's own fields."""
    source = Path(config_module.__file__).read_text()
    comments = _comments(source)
    out = [
        "# Configuration",
        "",
        "Every key of every table of a pipeline config (TOML), with its default, its allowed "
        "values and what it means. Written by `python -m aif_sumo.docs` from "
        "`aif_sumo/config.py` (its fields, their range metadata and the comments above "
        "them): this page cannot disagree with the code. An unknown key, a wrong type or "
        "an out-of-range value is refused with one line naming the file and the key "
        "([errors](errors.md)).",
        "",
    ]
    for section in dataclasses.fields(Config):
        if section.name == "path":
            continue
        cls = type(section.default)
        out += [
            f"## [{section.name}]",
            "",
            "| key | default | allowed | meaning |",
            "|---|---|---|---|",
        ]
        for f in dataclasses.fields(cls):
            if f.name == "per_method":
                meaning = (
                    "a method's own settings, from its table "
                    "`[baselines.<method>]` (any key above but `methods`)"
                )
                out.append(f"| `[baselines.<method>]` | | | {meaning} |")
                continue
            default = f.default
            rl = f.name == "methods" and cls in (BaselinesConfig, EvalConfig)
            if rl:  # the rl extra adds DQN and PPO: the page reads the same either way
                default = tuple(m for m in default if m not in RL_LEARNERS)
            default = json.dumps(list(default) if isinstance(default, tuple) else default)
            default = f"`{default}`" + (", and `dqn`, `ppo` with the rl extra" if rl else "")
            meaning = comments.get((cls.__name__, f.name), "")
            meaning = meaning.replace("|", "\\|").replace("<", "\\<")
            out.append(f"| `{f.name}` | {default} | {_range(f.metadata)} | {meaning} |")
        out.append("")
    return "\n".join(out)


def keys() -> set[str]:
    """Every key the config has, as `[table] key`."""
    return {
        f"[{s.name}] {f.name}"
        for s in dataclasses.fields(Config)
        if s.name != "path"
        for f in dataclasses.fields(type(s.default))
        if f.name != "per_method"
    }


# --- pages -------------------------------------------------------------------------------


def pages() -> list[Path]:
    """README.md and every page under docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def render(text: str, blocks: dict[str, str]) -> str:
    """The page `text` with each generated block written as `blocks` has it (a block whose
    results are not here is left as it is)."""

    def fill(match: re.Match) -> str:
        name = match["name"]
        if name not in BLOCKS:
            raise ValueError(
                f"unknown generated block {name!r} (expected one of: {', '.join(BLOCKS)})"
            )
        if name not in blocks:
            return match[0]
        return f"{match[1]}\n{blocks[name]}\n\n{match[4]}"

    return BLOCK.sub(fill, text)


def _blocks() -> dict[str, str]:
    """Every block whose results are here (a fresh clone has every committed run)."""
    needs = {
        "table1": PAPER,
        "safety": PAPER,
        "generalization": GENERALIZE,
        "validation": VALIDATE,
        "validation_sensing": VALIDATE_SENSING,
        "adaptation": ADAPT,
        "oncoming": ONCOMING,
        "oncoming_held_out": ONCOMING_HELD_OUT,
    }
    # a run's report is written last, from its tables: with it, they are all there
    here = {
        name: (ROOT / "results" / _config(path).run.name / "report.md").is_file()
        for name, path in needs.items()
    }
    here["bench"] = (ROOT / "results" / "bench.json").is_file()
    return {name: f() for name, f in BLOCKS.items() if here[name]}


def stale(among: list[Path] | None = None) -> list[str]:
    """What disagrees with the results and the code, page by page and block by block, among
    the pages `among` (None: every one)."""
    with contextlib.chdir(ROOT):
        blocks = _blocks()
        found = []
        for page in pages() if among is None else among:
            text, rel = page.read_text(), _name(page)
            if rel == CONFIGURATION:
                if text != configuration():
                    found.append(f"{rel}: not what aif_sumo/config.py's fields give")
                continue
            for match in BLOCK.finditer(text):
                name = match["name"]
                if name in blocks and match["body"] != f"\n{blocks[name]}\n\n":
                    found.append(f"{rel}: block {name!r} is not what the results give")
        return found


def _name(page: Path) -> str:
    """A page as the repository names it (one elsewhere: its path)."""
    try:
        return page.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(page)


def outside_blocks(text: str) -> str:
    """A page's text but for its generated blocks: what was written by hand."""
    return BLOCK.sub("", text)


def write() -> list[Path]:
    """Write every page's blocks from the results, and the configuration page; returns the
    pages changed."""
    with contextlib.chdir(ROOT):
        blocks, changed = _blocks(), []
        for page in pages():
            if page.relative_to(ROOT).as_posix() == CONFIGURATION:
                continue
            text = page.read_text()
            new = render(text, blocks)
            if new != text:
                store.write_text(page, new)
                changed.append(page)
        path = ROOT / CONFIGURATION
        if not path.is_file() or path.read_text() != configuration():
            store.write_text(path, configuration())
            changed.append(path)
        return changed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aif_sumo.docs", description=__doc__)
    parser.add_argument(
        "--check",
        action="store_true",
        help="change nothing; exit 1 naming every page that disagrees",
    )
    args = parser.parse_args(argv)
    if args.check:
        found = stale()
        print("\n".join(found) or "docs: every page agrees with the results and the code")
        return 1 if found else 0
    for page in write():
        print(f"docs: wrote {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
