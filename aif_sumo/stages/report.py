"""report: results/<run>/report.md and report.html (its images the run folder's PNGs, by
relative path) from the stored outputs of the earlier stages — Table 1 beside the paper's,
the paper's figures, and how the numbers were made (config, seed, package versions,
command)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlsplit

from markdown_it import MarkdownIt

from aif_sumo import methods, oncoming, store
from aif_sumo.config import Config
from aif_sumo.executor import IN_PROCESS, Executor
from aif_sumo.rollout import OUTCOMES
from aif_sumo.scenario import find_scenario
from aif_sumo.seeds import derive_rng
from aif_sumo.stats import bootstrap_mean

FIGURES = [
    ("Fig. 2 — situation model (single object)", "offline/fig2_single_left.png"),
    ("Fig. 2 — situation model (two objects)", "offline/fig2_multi_left.png"),
    ("Fig. 3 — actions per episode and success rate over training", "online/fig3.png"),
    ("Fig. 4a — TM of the situation model (single object)", "online/fig4a_single.png"),
    ("Fig. 4b — TM after incremental learning (single object)", "online/fig4b_single.png"),
    ("Fig. 4a — TM of the situation model (two objects)", "online/fig4a_multi.png"),
    ("Fig. 4b — TM after incremental learning (two objects)", "online/fig4b_multi.png"),
    (
        "Fig. 5 — exploration, imitation cost, free energy and outcomes over training",
        "online/fig5.png",
    ),
]


@dataclass(frozen=True)
class ReportSummary:
    table: str  # Table 1 (or, for a run playing another's models, the generalization table)
    path: str
    heading: str

    def lines(self) -> list[str]:
        return [self.heading, self.table, f"report: written to {self.path} and report.html"]


GENERALIZATION = (
    "Generalization — safe overtake % on held-out scenarios, the mean over "
    "training runs (95% bootstrap interval over the runs; over test episodes, "
    "Wilson, for a method not trained), and the worst run"
)
TABLE1 = (
    "Table 1 — safe overtake %, the mean over training runs (95% bootstrap interval "
    "over the runs; over test episodes, Wilson, for a method not trained), the worst "
    "run, [the paper's figure]"
)
VALIDATION = (
    "Validation — safe overtake % on validation seeds, the mean over training runs "
    "(95% bootstrap interval over the runs), and the worst run"
)


TIER = (
    "The oncoming tier — safe overtake % on test seeds, the mean over training runs (95% "
    "bootstrap interval over the runs; over test episodes, Wilson, for a method not "
    "trained), and the worst run"
)


def heading(config: Config) -> str:
    """What the run's main table is: Table 1, the generalization table (a run playing
    another's models on its own scenarios), the oncoming tier's or the validation table."""
    if config.eval.split == "validation":
        return VALIDATION
    if config.run.models_of:
        return GENERALIZATION
    return (
        TIER if oncoming.has_oncoming(config.run.scenarios_dir, config.eval.scenarios) else TABLE1
    )


def table1_lines(config: Config) -> list[str]:
    """Table 1 (the generalization table, for a run playing another's models; the
    adaptation table, for an adaptation run) as `aif-sumo report` prints it."""
    if config.adapt.families:
        return [ADAPTATION, adaptation_table(config)]
    return [heading(config), table1(summary(config))]


def summary(config: Config):
    """eval's summary as a DataFrame, one row per method and scenario, with the worst
    training run's safe overtake % (`worst_pct`, NaN for a method not trained)."""
    columns = ["method", "scenario", "training_seeds", "episodes", "interval"] + [
        f"{o}_{k}" for o in OUTCOMES for k in ("pct", "lo", "hi")
    ]
    path = config.run_dir / "eval" / "summary.parquet"
    df = store.read_table(path, columns, stage="eval").to_pandas()
    runs = per_run(config)
    worst = runs[runs.training_seed.notna()].groupby(["method", "scenario"]).overtake_pct.min()
    return df.join(worst.rename("worst_pct"), on=["method", "scenario"])


def per_run(config: Config):
    """eval's outcome shares per method, training run and scenario."""
    return _eval_table(
        config,
        "seeds.parquet",
        ["method", "training_seed", "scenario", *(f"{o}_pct" for o in OUTCOMES)],
    )


def _eval_table(config: Config, name: str, columns: list[str]):
    return store.read_table(config.run_dir / "eval" / name, columns, stage="eval").to_pandas()


def difficulty(df) -> list[str]:
    """How hard each scenario is: the safe-overtake % of the hand-written rule (a floor a
    learner should clear) and of SUMO's own driver (a ceiling), where both were evaluated."""
    have = set(df.method)
    if not {"rule", "sumo"} <= have:
        return ["The rule and SUMO's driver were not both evaluated in this run."]
    lines = ["| scenario | Rule (floor) | SUMO's driver (ceiling) |", "|---|---|---|"]
    easy, below = [], []
    for scenario in dict.fromkeys(df.scenario):
        row = df[df.scenario == scenario].set_index("method").overtake_pct
        lines.append(f"| {scenario} | {row['rule']:.2f} | {row['sumo']:.2f} |")
        if row["rule"] >= 99:
            easy.append(scenario)
        if row["sumo"] < row["rule"]:
            below.append(scenario)
    if easy:
        lines += [
            "",
            f"The rule passes {', '.join(easy)} in 99% or more of the test episodes: "
            "these scenarios cannot tell a good learner from a perfect one.",
        ]
    if below:
        lines += [
            "",
            f"SUMO's driver passes safely less often than the rule in {', '.join(below)}: "
            "there it is no ceiling.",
        ]
    return lines


def per_seed_table(config: Config) -> str:
    """Each trained method's safe-overtake % in each scenario, training run by run."""
    df = per_run(config)
    df = df[df.training_seed.notna()]
    runs = sorted(int(k) for k in df.training_seed.unique())
    head = ["method", "scenario", *(f"run {k}" for k in runs)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for (method, scenario), group in df.groupby(["method", "scenario"], sort=False):
        pct = dict(zip(group.training_seed.astype(int), group.overtake_pct, strict=True))
        cells = [f"{pct[k]:.1f}" if k in pct else "—" for k in runs]
        lines.append(f"| {_label(method)} | {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcome_mix_table(config: Config, method: str = "afp") -> str:
    """How `method`'s episodes ended in each scenario, training run by run [% of episodes]."""
    df = per_run(config)
    df = df[(df.method == method) & df.training_seed.notna()]
    if df.empty:
        return f"{_label(method)} has no training runs in this run."
    head = ["scenario", "run", *(o.replace("_", " ") for o in OUTCOMES)]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for r in df.sort_values(["scenario", "training_seed"], kind="stable").itertuples():
        cells = [f"{getattr(r, o + '_pct'):.1f}" for o in OUTCOMES]
        lines.append(f"| {r.scenario} | {int(r.training_seed)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _differences(config: Config):
    return _eval_table(
        config,
        "differences.parquet",
        ["against", "scenario", "difference_pct", "lo", "hi", "significant"],
    )


def at_a_glance(config: Config, df, labels: dict[str, str]) -> list[str]:
    """What leads the report: the safe share of every method in every scenario as a heatmap
    (results/<run>/figures/safe_share.png), the best trained method of each row framed, and
    the significant differences between AFP and the other trained methods as one compact
    table: a row per scenario that has one, a column per method, AFP's lead in points (a
    lag in bold), the cell empty where the difference is not significant."""
    from aif_sumo import figures  # matplotlib: slow to import, so only where it draws

    learners = {m for m in labels if m in methods.METHODS and methods.METHODS[m].trained}
    figures.safe_share_heatmap(df, labels, learners, config.run_dir / HEATMAP)
    diff = _differences(config)
    diff = diff[diff.significant]
    lines = [f"![Safe overtakes [%] of every method in every scenario]({HEATMAP})", ""]
    if "afp" not in labels:
        return lines
    if diff.empty:
        return lines + [
            "AFP differs significantly from no other trained method in any "
            "scenario (95% bootstrap interval of the difference over training "
            "runs).",
            "",
        ]
    against = [m for m in labels if m in set(diff.against)]
    ahead, behind = int((diff.lo > 0).sum()), int((diff.hi < 0).sum())
    lines += [
        f"AFP is significantly ahead in {ahead} comparisons with another trained method "
        f"and behind in {behind} (the difference of their mean safe-overtake % in "
        "points, where its 95% bootstrap interval over training runs excludes 0; behind "
        'in bold; every comparison with its interval is under "AFP against each '
        'trained method"):',
        "",
        "| scenario | " + " | ".join(labels[m] for m in against) + " |",
        "|---|" + "---|" * len(against),
    ]
    for scenario in (s for s in dict.fromkeys(df.scenario) if s in set(diff.scenario)):
        cell = {
            r.against: (f"{r.difference_pct:+.1f}" if r.lo > 0 else f"**{r.difference_pct:+.1f}**")
            for r in diff[diff.scenario == scenario].itertuples()
        }
        lines.append(f"| {scenario} | " + " | ".join(cell.get(m, "") for m in against) + " |")
    return lines + [""]


HEATMAP = "figures/safe_share.png"


def differences_table(config: Config) -> str:
    """AFP's mean safe-overtake % minus each other trained method's, with the 95% bootstrap
    interval of the difference over both methods' training runs."""
    df = _differences(config)
    if df.empty:
        return "No other method has several training runs to compare with."
    lines = ["| scenario | against | AFP − it [points] | 95% interval | |", "|---|---|---|---|---|"]
    for r in df.itertuples():
        verdict = ("AFP ahead" if r.lo > 0 else "AFP behind") if r.significant else "no difference"
        lines.append(
            f"| {r.scenario} | {_label(r.against)} | {r.difference_pct:+.2f} | "
            f"{r.lo:+.2f} to {r.hi:+.2f} | {verdict} |"
        )
    return "\n".join(lines)


# eval/episodes.parquet's safety and comfort columns, as the report shows them (aif_sumo.metrics)
SAFETY_COLUMNS = [
    ("min_lateral_clearance_m", "min lateral clearance [m]"),
    ("min_gap_in_line_m", "min gap in line [m]"),
    ("min_ttc_s", "min TTC [s]"),
    ("time_to_overtake_s", "time to overtake [s]"),  # overtakes only: null otherwise
    ("max_abs_lateral_accel_mps2", "max \\|lateral accel\\| [m/s²]"),
    ("max_abs_jerk_mps3", "max \\|jerk\\| [m/s³]"),
    ("lane_changes", "lane changes"),
]
SAFETY_FIGURE = "figures/safety.png"


def episodes(config: Config):
    """eval's episodes as a DataFrame, one row per test episode: method, scenario, outcome
    and the safety and comfort metrics."""
    columns = ["method", "scenario", "outcome", *(c for c, _ in SAFETY_COLUMNS), "ends_in_lane"]
    path = config.run_dir / "eval" / "episodes.parquet"
    return store.read_table(path, columns, stage="eval").select(columns).to_pandas()


def safety_table(df) -> str:
    """Per method and scenario (in the order of `df`, eval's episodes): the median of each
    safety and comfort metric over the episodes where it has a value ("—" where none has),
    and the share of episodes that end inside a lane."""
    head = [
        "method",
        "scenario",
        "episodes",
        *(title for _, title in SAFETY_COLUMNS),
        "ends inside a lane %",
    ]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for (method, scenario), group in df.groupby(["method", "scenario"], sort=False):
        cells = [_label(method), scenario, str(len(group))]
        for column, _ in SAFETY_COLUMNS:
            median = group[column].astype(float).median()
            cells.append("—" if math.isnan(median) else f"{median:.2f}")
        ends = group.ends_in_lane.dropna().astype(bool)
        cells.append(f"{100 * ends.mean():.1f}" if len(ends) else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def safety(config: Config) -> list[str]:
    """The report's section on safety and comfort: the medians table and the box plots,
    drawn into results/<run>/figures/safety.png."""
    from aif_sumo import figures  # matplotlib: slow to import, so only where it draws

    df = episodes(config)
    labels = {m: _label(m) for m in dict.fromkeys(df.method)}
    figures.safety_boxes(df, labels, config.run_dir / SAFETY_FIGURE)
    title = "Safety and comfort per test episode, by method and scenario"
    return [
        "Medians over the test episodes of each method in each scenario, of the episodes "
        "where the metric has a value: the smallest lateral clearance to an object alongside, "
        "the smallest gap to an object in line (either car the follower), the smallest time "
        "to collision with an object in line ahead while closing on it, the time to overtake "
        "(overtakes only), the largest lateral acceleration and jerk along the road of the "
        "learner car, its lane changes; and the share of episodes whose last step has the "
        f"learner's footprint inside one lane. SUMO's default minGapLat is "
        f"{figures.SUMO_MIN_GAP_LAT_M} m, its minGap {figures.SUMO_MIN_GAP_M} m.",
        "",
        safety_table(df),
        "",
        *comfort_lines(df),
        f"![{title}]({SAFETY_FIGURE})",
        "",
    ]


def comfort_lines(df) -> list[str]:
    """How smoothly each method drives its safe overtakes: the median and the 95th
    percentile of the episode's max |jerk| along the road, over every scenario, and the
    95th percentile's ratio to SUMO's driver's where it was played."""
    safe = df[df.outcome == "overtake"].dropna(subset=["max_abs_jerk_mps3"])
    p95 = safe.groupby("method", sort=False).max_abs_jerk_mps3.quantile(0.95)
    median = safe.groupby("method", sort=False).max_abs_jerk_mps3.median()
    sumo = p95.get("sumo")
    lines = [
        "Comfort over the safe overtakes of every scenario: the episode's max \\|jerk\\| "
        "along the road (the second difference of the learner's speed over the step).",
        "",
        "| method | safe overtakes | median [m/s³] | 95th percentile [m/s³] | × SUMO's driver |",
        "|---|---|---|---|---|",
    ]
    for method in p95.index:
        ratio = "—" if sumo is None or not sumo else f"{p95[method] / sumo:.2f}"
        lines.append(
            f"| {_label(method)} | {int((safe.method == method).sum())} | "
            f"{median[method]:.1f} | {p95[method]:.1f} | {ratio} |"
        )
    return [*lines, ""]


CURVES_FIGURE = "figures/learning_curves.png"


def learning(config: Config) -> list[str]:
    """The report's section on learning: success per 250 training episodes over the
    training runs (a figure) and how many episodes each run took to reach 90%."""
    from aif_sumo import curves, figures  # matplotlib: slow to import, so only where it draws

    learners = [m for m in config.eval.methods if methods.get(m).trained]
    logs = curves.training_logs(config.run_dir, [m for m in learners if m != "afp"])
    if logs.empty:
        return ["No training logs in this run."]
    rng = derive_rng(config.run.seed, "report", "curves")
    figures.learning_curves(
        curves.success_curve(logs, rng),
        {m: _label(m) for m in learners},
        config.run_dir / CURVES_FIGURE,
    )
    reached = curves.episodes_to(logs, level=0.9, window=250)
    head = ["method", "agent", "training runs", "reached 90%", "median episodes to reach it"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for (method, agent), group in reached.groupby(["method", "agent"], sort=False):
        done = group.episodes.dropna()
        median = f"{done.median():.0f}" if len(done) else "—"
        lines.append(f"| {_label(method)} | {agent} | {len(group)} | {len(done)} | {median} |")
    title = "Safe overtakes per 250 training episodes, mean over the training runs"
    return [
        "Each learner's share of safe overtakes over its own training episodes, per block of "
        "250, with its 95% bootstrap interval over the training runs; and the number of "
        "training episodes until a run's rolling share over the last 250 first reached 90% "
        "(the paper's claim of faster learning, measured).",
        "",
        f"![{title}]({CURVES_FIGURE})",
        "",
        *lines,
        "",
    ]


DYNAMICS_FIGURE = "figures/afp_dynamics.png"


def afp_dynamics(config: Config) -> list[str]:
    """The report's section on AFP's own learning: its exploring share, ε, free energy and
    actions per safe overtake over training per family (a figure, and the first and last 500
    episodes as numbers), and the ROC AUC of ε before and after incremental learning."""
    from aif_sumo import dynamics, figures  # matplotlib: slow to import, so only where it draws

    if not (config.run_dir / "online" / "episodes.parquet").is_file():
        return ["No online training log in this run."]
    rng = derive_rng(config.run.seed, "report", "dynamics")
    episodes = dynamics.training_episodes(config.run_dir)
    curves = dynamics.over_seeds(dynamics.per_block(episodes), rng)
    figures.afp_dynamics(curves, dynamics.MEASURES, config.run_dir / DYNAMICS_FIGURE)
    ends = dynamics.over_seeds(dynamics.first_and_last(episodes), rng)

    def cell(family: str, measure: str, window: int) -> str:
        rows = ends[(ends.scenario == family) & (ends.measure == measure) & (ends.block == window)]
        if rows.empty:
            return "—"
        r, f = rows.iloc[0], ".1f" if measure == "actions" else ".2f"
        return f"{r['mean']:{f}} ({r.lo:{f}}–{r.hi:{f}})"

    head = ["family", *[f"{label}: first 500 → last 500" for label in dynamics.MEASURES.values()]]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for family in sorted(set(ends.scenario)):
        cells = [f"{cell(family, m, 0)} → {cell(family, m, 1)}" for m in dynamics.MEASURES]
        lines.append(f"| {family} | " + " | ".join(cells) + " |")
    before = config.online.incremental_every or int(episodes.order.max()) + 1
    tables = {
        f"first {before} episodes (before any learned configuration)": dynamics.epsilon_auc(
            episodes, first=before
        ),
        "last 250 episodes": dynamics.epsilon_auc(episodes, last=250),
    }
    auc = ["| agent | " + " | ".join(tables) + " |", "|---" * (len(tables) + 1) + "|"]
    for agent in ("single", "multi"):
        cells = []
        for table in tables.values():
            values = table.auc[table.agent == agent].to_numpy()
            if len(values) < 2:
                cells.append(f"{values.mean():.3f}" if len(values) else "—")
                continue
            lo, hi = bootstrap_mean(values, rng)
            cells.append(f"{values.mean():.3f} ({lo:.3f}–{hi:.3f})")
        auc.append(f"| {agent} | " + " | ".join(cells) + " |")
    shown, unshown = dynamics.SHOWN, dynamics.UNSHOWN
    return [
        "What the paper's Figs. 3a and 5 claim for AFP, over its training runs: per scenario "
        "family and block of 500 of the agent's own training episodes, the share of its "
        "decisions that explore (ε ≥ ρ), its mean ε, the mean free energy of its episodes and "
        "the actions of its safe overtakes, each the mean over the training runs with a 95% "
        "bootstrap interval over them.",
        "",
        f"![AFP over training]({DYNAMICS_FIGURE})",
        "",
        *lines,
        "",
        "Whether ε means something: the ROC AUC of an episode's mean ε at telling the "
        f"episodes of a family the expert never showed ({', '.join(unshown.values())}) from "
        f"those of its own ({', '.join(shown.values())}); 1 separates them perfectly, "
        "0.5 not at all. Once the agent has learned the unshown situations they are meant to "
        "look normal, so the AUC late in training measures how much of them it learned, not a "
        "fault. Mean over the training runs with a 95% bootstrap interval.",
        "",
        *auc,
        "",
    ]


def run(config: Config, executor: Executor = IN_PROCESS, stale=None) -> ReportSummary:
    """Write the report (in this process: `executor` unused)."""
    out = config.run_dir
    if config.adapt.families:
        md = adaptation_report(config)
        store.write_text(out / "report.md", md)
        store.write_text(out / "report.html", to_html(md, out))
        return ReportSummary(adaptation_table(config), str(out / "report.md"), ADAPTATION)
    df = summary(config)
    two_way = oncoming.has_oncoming(config.run.scenarios_dir, config.eval.scenarios)
    labels = {
        m: _label(m) + (oncoming.PRIVILEGED if two_way and m == "sumo" else "") for m in df.method
    }
    table = table1(df, labels)
    trained_here = not config.run.models_of
    has_afp = "afp" in config.eval.methods
    trains = trained_here and any(methods.get(m).trained for m in config.eval.methods)
    validating = config.eval.split == "validation"
    title = (
        f"# aif_sumo report — run `{config.run.name}`"
        if trained_here
        else f"# aif_sumo report — run `{config.run.name}`: "
        + ("validation" if validating else "generalization")
    )
    played = (
        ""
        if trained_here
        else f"The models trained by `{config.run.models_of}` ({config.models_dir}), as they "
        f"are, on "
        + (
            "their own scenarios' validation seeds. "
            if validating
            else f"scenarios none of them trained or was demonstrated on "
            f"(`{config.run.scenarios_dir}`; only their validation seeds "
            "have checked choices of design). "
        )
    )
    seeds = (
        "validation seeds, the split every setting is chosen on (training draws from "
        "neither it nor the test)"
        if validating
        else "test seeds that neither training nor the choice of any setting draws from"
    )
    md = "\n".join(
        [
            title,
            "",
            played + f"Learned agents played with learning frozen, on {seeds}. "
            "An overtake counts only when it "
            "is safe: the learner kept SUMO's own margins of its vType all the way (minGapLat to "
            "a car alongside, minGap in line); breaking one is a near miss, touching a collision. "
            f"{heading(config)}; {config.run.training_seeds} training "
            "run(s) per learned method.",
            "",
            *at_a_glance(config, df, labels),
            *(tier_section(config, df, labels) if two_way else []),
            "## The full table",
            "",
            table,
            "",
            *(verdicts(df) if has_afp else []),
            "",
            "## How hard the scenarios are",
            "",
            *difficulty(df),
            "",
            "## All outcomes",
            "",
            outcomes_table(df),
            "",
            *(afp_sections(config) if has_afp else []),
            "## Safety and comfort",
            "",
            *safety(config),
            *(training_sections(config) if trains else []),
            "## Replays",
            "",
            "One test episode each method passed and one it did not (the first by scenario and "
            "seed), played again headless; footprints every second, darker as time goes on. "
            "Watch one in sumo-gui, or make a GIF of it, with the command under it.",
            "",
            *replays(config),
            "## How these numbers were made",
            "",
            f"- command: `aif-sumo report --config {config.path}` after "
            + (
                "`demos`, `offline`, `online`, `baselines` and `eval` with the same config"
                if trained_here
                else f"`eval` with the same config, and the training stages "
                f"with `{config.run.models_of}`"
            ),
            f"- run seed: {config.run.seed}",
            "- package versions: " + ", ".join(f"{k} {v}" for k, v in store.versions().items()),
            "",
            "Config:",
            "",
            "```toml",
            _config_text(config),
            "```",
            "",
        ]
    )
    store.write_text(out / "report.md", md)
    store.write_text(out / "report.html", to_html(md, out))
    return ReportSummary(table, str(out / "report.md"), heading(config))


ADAPTATION = (
    "Adaptation — safe overtake % on each held-out family, learning on from the "
    "trained models: on arrival, at the budget (mean over training runs, 95% "
    "bootstrap interval, worst run), from scratch at the budget, and the episodes "
    "each needs to reach 90% (—: not within the budget)"
)


def _adapt_table(config: Config, name: str):
    path = config.run_dir / "adapt" / f"{name}.parquet"
    return store.read_table(path, [], stage="adapt").to_pandas()


def _ci(mean: float, lo: float, hi: float, digits: int = 1) -> str:
    if math.isnan(lo):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def adaptation_table(config: Config) -> str:
    """Per family and method: arrival, budget, scratch and episodes to 90%."""
    df = _adapt_table(config, "transfer")
    head = (
        "| family | method | on arrival | after the budget | worst run | from scratch | "
        "episodes to 90% (scratch) | forward transfer |"
    )
    lines = [head, "|" + "---|" * 8]
    for r in df.itertuples():
        to = (
            "—"
            if r.episodes_to_90 is None or math.isnan(r.episodes_to_90)
            else f"{int(r.episodes_to_90)}"
        )
        ref = (
            "—"
            if r.scratch_episodes_to_90 is None or math.isnan(r.scratch_episodes_to_90)
            else f"{int(r.scratch_episodes_to_90)}"
        )
        lines.append(
            f"| {r.family} | {_label(r.method)} | {r.arrival_pct:.1f} | "
            f"{_ci(r.final_pct, r.final_lo, r.final_hi)} | {r.final_worst_pct:.1f} | "
            f"{r.scratch_final_pct:.1f} | {to} ({ref}) | "
            f"{_ci(r.forward_transfer, r.ft_lo, r.ft_hi, 2)} |"
        )
    return "\n".join(lines)


def _to_90(value) -> float:
    """Episodes to 90% for comparing: never within the budget counts as past it."""
    return math.inf if value is None or math.isnan(value) else float(value)


def adaptation_verdicts(transfer, forgetting, arrival, ours: str = "afp") -> list[str]:
    """How `ours` stands against the adaptation's targets, one line each."""
    mine = transfer[transfer.method == ours]
    if mine.empty:
        return []
    rivals = transfer[transfer.method != ours]
    below = [f"{r.family} {r.final_pct:.1f}%" for r in mine.itertuples() if r.final_pct < 90]
    slower = [
        f"{r.family} ({_label(x.method)} {_to_90(x.episodes_to_90):.0f} vs "
        f"{_to_90(r.episodes_to_90):.0f})"
        for r in mine.itertuples()
        for x in rivals[rivals.family == r.family].itertuples()
        if math.isfinite(_to_90(x.episodes_to_90))  # a rival that never gets there
        and _to_90(x.episodes_to_90) <= _to_90(r.episodes_to_90)
    ]
    behind = [
        f"{r.family} ({r.final_pct:.1f} vs {r.scratch_final_pct:.1f})"
        for r in mine.itertuples()
        if r.final_pct < r.scratch_final_pct
    ]
    lost = forgetting[forgetting.method == ours]
    over = [
        f"{r.scenario} after {r.family}: {r.forgetting:.1f} (to {r.hi:.1f})"
        for r in lost.itertuples()
        if r.forgetting > 2 or r.hi > 2
    ]
    auc = arrival[arrival.method == ours]
    low = [f"{r.family} {r.roc_auc:.3f}" for r in auc.itertuples() if r.roc_auc < 0.9]
    label = _label(ours)

    def verdict(claim: str, failures: list[str]) -> str:
        return f"- {claim}: " + ("yes." if not failures else "no: " + "; ".join(failures) + ".")

    return [
        f"How {label} stands against the targets:",
        "",
        verdict("safe in at least 90% of every family's episodes after the budget", below),
        verdict(
            "90% in fewer episodes than every other learner, on every family (—: never)", slower
        ),
        verdict("at least as safe after the budget as itself learning from scratch", behind),
        verdict("forgetting at most 2 points on every row (mean and the interval's top)", over),
        verdict("ROC AUC of ε at arrival at least 0.9 on every family", low),
    ]


def adaptation_report(config: Config) -> str:
    """The report of an adaptation run (`stages.adapt`): how fast each learner adapts to
    each held-out family, against one from scratch, what it forgets, and AFP's ε."""
    a, source = config.adapt, config.continued
    curves = _adapt_table(config, "curves")
    forgetting = _adapt_table(config, "forgetting")
    arrival = _adapt_table(config, "arrival")
    checkpoints = list(a.checkpoints)
    steps = [
        "| family | method | start | " + " | ".join(f"{c}" for c in checkpoints) + " |",
        "|" + "---|" * (3 + len(checkpoints)),
    ]
    for (family, method, start), g in curves.groupby(["family", "method", "start"], sort=False):
        by = g.set_index("checkpoint")
        steps.append(
            f"| {family} | {_label(method)} | {start} | "
            + " | ".join(
                _ci(by.safe_pct[c], by.lo[c], by.hi[c]) if c in by.index else ""
                for c in checkpoints
            )
            + " |"
        )
    lost = [
        "| method | family | row | before | after | forgetting [points] | worst run |",
        "|" + "---|" * 7,
    ]
    for r in forgetting.itertuples():
        lost.append(
            f"| {_label(r.method)} | {r.family} | {r.scenario} | {r.before_pct:.1f} | "
            f"{r.after_pct:.1f} | {_ci(r.forgetting, r.lo, r.hi)} | {r.worst:.1f} |"
        )
    eps = [
        "| family | ROC AUC of ε at arrival | worst run | mean ε: family | mean ε: trained rows |",
        "|---|---|---|---|---|",
    ]
    for r in arrival.itertuples():
        eps.append(
            f"| {r.family} | {_ci(r.roc_auc, r.lo, r.hi, 3)} | {r.worst:.3f} | "
            f"{r.epsilon_family:.3f} | {r.epsilon_trained:.3f} |"
        )
    return "\n".join(
        [
            f"# aif_sumo report — run `{config.run.name}`: adaptation",
            "",
            f"The models `{source.path}` trained ({config.run.training_seeds} training runs), each "
            f"learning on, separately, on each held-out family of `{config.run.scenarios_dir}` "
            f"for {checkpoints[-1]} episodes of its training seeds; beside each, the same learner "
            f"from scratch (AFP from its offline model, a tabular learner from an empty table) "
            f"with the same episodes. At each checkpoint a frozen copy plays "
            f"{a.episodes} {a.split} seeds of the family; after the last, "
            f"{a.forgetting_episodes} {a.split} seeds of each row of its object count that "
            f"`{source.path}` tested on, against the models as they were on the same seeds. "
            "Only a safe overtake counts (SUMO's vType margins kept all the way).",
            "",
            ADAPTATION,
            "",
            adaptation_table(config),
            "",
            *adaptation_verdicts(_adapt_table(config, "transfer"), forgetting, arrival),
            "",
            "Forward transfer is (AUC − AUC_scratch) / (1 − AUC_scratch), the AUC the area under "
            "the safe-share curve over the budget (Continual World, Wołczyk et al. 2021): 1, "
            "safe from the start; 0, no better than learning from scratch.",
            "",
            "## Safe share at every checkpoint",
            "",
            "Safe overtake % after each number of adaptation episodes (mean over runs, 95% "
            "bootstrap interval).",
            "",
            *steps,
            "",
            "![Adaptation curves](adapt/curves.png)",
            "",
            "## Forgetting",
            "",
            "The safe overtake % on each row the models were tested on, before adaptation and "
            "after it; forgetting is before − after (positive: forgotten), run by run, with its "
            "95% bootstrap interval over runs and the worst run.",
            "",
            *lost,
            "",
            "## AFP's ε: noticing the new road",
            "",
            "How well AFP's mean ε per episode tells a family's episodes on arrival (its trained "
            "models, frozen) from those of the rows it trained on, as the ROC AUC (1: every new "
            "episode above every known one), per run; and its ε over each adaptation.",
            "",
            *eps,
            "",
            "![AFP's ε over adaptation](adapt/epsilon.png)",
            "",
            "## How these numbers were made",
            "",
            f"- command: `aif-sumo adapt --config {config.path}`, then `aif-sumo report` with it "
            f"(`make adapt`), on the models of `{source.path}`",
            f"- run seed: {config.run.seed}",
            "- package versions: " + ", ".join(f"{k} {v}" for k, v in store.versions().items()),
            "",
            "Config:",
            "",
            "```toml",
            _config_text(config),
            "```",
            "",
        ]
    )


def afp_sections(config: Config) -> list[str]:
    """AFP's runs one by one, and AFP against each trained method."""
    return [
        "## Training run by training run",
        "",
        per_seed_table(config),
        "",
        f"How {_label('afp')}'s episodes ended, run by run [% of episodes]:",
        "",
        outcome_mix_table(config),
        "",
        "## AFP against each trained method",
        "",
        "The difference of the mean safe-overtake % over the training runs; significant when "
        "its 95% bootstrap interval excludes 0.",
        "",
        differences_table(config),
        "",
    ]


def tier_section(config: Config, df, labels: dict[str, str]) -> list[str]:
    """The oncoming tier's own measures (`aif_sumo.oncoming`), and whether it ranks: the
    rule's mean safe share over its families against the 90% the tier must hold it to."""
    episodes = tier_episodes(config)
    lines = [
        "## Against oncoming traffic",
        "",
        "Two-way roads, one lane each way: a pass goes out into the lane of oncoming "
        "traffic. Safe means SUMO's margins kept to the cars passed and, back in its own "
        "lane, at least 1 s left to the oncoming car (a shorter gap is a clearance near "
        "miss); touching an oncoming car is a head-on collision. An aborted pass, back "
        "behind, is allowed and counted; never passing times out. Every method sees an "
        "oncoming car only within the road's sight distance and not while a vehicle hides "
        f"it, but SUMO's driver, who sees everything: its row{oncoming.PRIVILEGED} is a "
        "privileged ceiling. Time to pass over the safe overtakes; time in the opposite "
        "lane, the smallest time gap to an oncoming car while out there and TTC conflicts "
        "(TTC below 3 s, SUMO's SSM threshold) over every episode.",
        "",
        oncoming.table(oncoming.measures(episodes), labels),
        "",
    ]
    rule = df[df.method == "rule"]
    if not rule.empty:
        mean = rule.overtake_pct.mean()
        verdict = "ranks" if mean <= 90 else "does not rank: the rule is above 90%"
        lines += [
            f"The rule passes safely in {mean:.1f}% of the episodes on the mean over the "
            f"{len(rule)} families: the tier {verdict}.",
            "",
        ]
    return lines


def tier_episodes(config: Config):
    """eval's episodes as the oncoming tier's measures read them (`oncoming.COLUMNS`)."""
    path = config.run_dir / "eval" / "episodes.parquet"
    return store.read_table(path, oncoming.COLUMNS, stage="eval").to_pandas()


def training_sections(config: Config) -> list[str]:
    """What only a run that trained its learners has: how they learned, and the figures."""
    return [
        "## Learning over training",
        "",
        *learning(config),
        "## AFP's learning dynamics",
        "",
        *afp_dynamics(config),
        "## Figures",
        "",
        *[
            f"### {title}\n\n![{title}]({path})\n"
            for title, path in FIGURES
            if (config.run_dir / path).is_file()
        ],
    ]


def replays(config: Config) -> list[str]:
    """Markdown for one success and one failure per method, with their stills drawn from
    headless replays into results/<run>/replays/ (and only theirs: the stills of an earlier
    report go)."""
    from aif_sumo import figures, replay  # matplotlib: slow to import, so only where it draws

    rows = store.read_table(
        config.run_dir / "eval" / "episodes.parquet",
        ["method", "training_seed", "scenario", "seed", "outcome"],
        stage="eval",
    )
    df = rows.to_pandas()
    df = df[df.training_seed.isna() | (df.training_seed == 0)]  # training run 0's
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
            title = f"{label} in {scenario}, {config.eval.split} seed {seed}: {episode.outcome}"
            still = f"replays/{method}-{scenario}-{seed}.png"
            figures.replay_still(episode, learner, title, config.run_dir / still)
            drawn.add(config.run_dir / still)
            command = (
                f"aif-sumo replay --run {config.run_dir} --method {method} "  # run 0
                f"--scenario {scenario} --seed {seed} --gui"
            )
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


def table1(df, labels: dict[str, str] | None = None) -> str:
    """Table 1: a row per scenario, a column per method (overtake % and interval)."""
    shown = list(dict.fromkeys(df.method))
    labels = labels or {}
    head = "| scenario | " + " | ".join(labels.get(m, _label(m)) for m in shown) + " |"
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
            if r.worst_pct == r.worst_pct:  # a trained method: its worst run (NaN: none)
                cell += f", worst {r.worst_pct:.1f}"
            paper = _paper(m, scenario)
            cells.append(cell + (f" [{paper:.2f}]" if paper is not None else ""))
        lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcomes_table(df) -> str:
    lines = [
        "| method | scenario | episodes | " + " | ".join(f"{o} %" for o in OUTCOMES) + " |",
        "|---" * (3 + len(OUTCOMES)) + "|",
    ]
    for r in df.itertuples():
        cells = [f"{getattr(r, o + '_pct'):.2f}" for o in OUTCOMES]
        lines.append(
            f"| {_label(r.method)} | {r.scenario} | {r.episodes} | " + " | ".join(cells) + " |"
        )
    return "\n".join(lines)


def verdicts(df) -> list[str]:
    """Plain sentences: where AFP falls short of the paper or of a learned baseline (the rule
    and SUMO's driver are the scenarios' floor and ceiling, shown on their own)."""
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
            learned = other.method in methods.METHODS and methods.METHODS[other.method].trained
            if learned and other.overtake_pct >= ours:
                name = _label(other.method)
                lines.append(
                    f"- {scenario}: AFP ({ours:.2f}%) is not ahead of {name} "
                    f"({other.overtake_pct:.2f}%)."
                )
    return lines or [
        "AFP is at or above the paper's figure and ahead of every learned baseline in every row."
    ]


def _label(method: str) -> str:
    """The method's name in the report (a run may hold a method no longer registered)."""
    return methods.METHODS[method].label if method in methods.METHODS else method


def _paper(method: str, scenario: str) -> float | None:
    """The paper's overtake % for the method in the scenario, where it gives one."""
    return methods.METHODS[method].paper.get(scenario) if method in methods.METHODS else None


def to_html(md: str, base: Path) -> str:
    """The markdown (CommonMark and tables) as one HTML page to be written into `base`: an
    image's src stays the path relative to `base` that the markdown has, so the page shows
    the PNGs beside it in the run folder and git holds no second copy of them. A src with a
    scheme (https:, data:) is left as it is; one naming no file inside `base` is an error,
    so a page is never written with a broken image."""
    parser = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = parser.parse(md)
    for token in tokens:
        for child in token.children or []:
            if child.type == "image":
                _check_image(str(child.attrGet("src")), base)
    body = parser.renderer.render(tokens, parser.options, {})
    style = (
        "body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em}"
        "img{max-width:100%}pre{background:#f4f4f4;padding:.5em}"
    )
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>aif_sumo report</title>"
        f"<style>{style}</style></head><body>{body}</body></html>\n"
    )


def _check_image(src: str, base: Path) -> None:
    """Raise FileNotFoundError unless `src` has a scheme or names a file inside `base` (not
    above it nor absolute: the page moves with its run folder)."""
    if urlsplit(src).scheme:
        return
    path = (base / unquote(src)).resolve()  # markdown-it percent-encodes the link
    if not (path.is_file() and path.is_relative_to(base.resolve())):
        raise FileNotFoundError(
            f"{base / unquote(src)}: an image of the report, not a file inside {base}"
        )
