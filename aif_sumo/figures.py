"""The paper's figures, drawn from stored results with matplotlib (no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from aif_sumo import store  # noqa: E402


def _save(fig, path: Path) -> None:
    tmp = store.atomic_path(path)
    try:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
        store.commit(tmp, path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)


def fig2_situation(
    scenario: str, generalized_states: list[np.ndarray], clusters: list[np.ndarray], path: Path
) -> None:
    """Fig. 2: a) trajectories of E and O in the road frame; b) their generalized errors
    (innovation / dt) coloured by cluster, E and O side by side.

    generalized_states[i]: (1 + n_objects, T, 4) of demo i; clusters[i]: (T, 1 + n_objects).
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for gs in generalized_states:
        axes[0].plot(gs[0, :, 0], gs[0, :, 1], color="tab:blue", lw=0.8, alpha=0.6)
        for o in gs[1:]:
            axes[0].plot(o[:, 0], o[:, 1], color="tab:red", lw=0.8, alpha=0.6)
    axes[0].plot([], [], color="tab:blue", label="E (expert)")
    axes[0].plot([], [], color="tab:red", label="O (object)")
    axes[0].set(
        xlabel="s along the route [m]",
        ylabel="d from the right edge [m]",
        title=f"a) {scenario}: trajectories",
    )
    axes[0].legend(loc="upper right")
    for ax, agent, rows in ((axes[1], "E", slice(0, 1)), (axes[2], "O", slice(1, None))):
        ge = np.vstack([gs[rows, :, 2:].reshape(-1, 2) for gs in generalized_states])
        labels = np.concatenate([c[:, rows].T.reshape(-1) for c in clusters])
        points = ax.scatter(ge[:, 0], ge[:, 1], c=labels, cmap="tab10", s=5, vmin=0, vmax=9)
        ax.set(
            xlabel="innovation/dt along s [m/s]",
            ylabel="innovation/dt along d [m/s]",
            title=f"b) generalized errors of {agent} by cluster",
        )
        ax.legend(*points.legend_elements(), title="cluster", loc="best", fontsize="small")
    _save(fig, path)


def fig4_transitions(TM: np.ndarray, title: str, path: Path) -> None:
    """Fig. 4: the transition matrix P(D_{k+1} | D_k) as a heat map."""
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    image = ax.imshow(TM, cmap="viridis", vmin=0, vmax=1)
    ax.set(xlabel="configuration at k+1", ylabel="configuration at k", title=title)
    fig.colorbar(image, ax=ax, label="probability")
    _save(fig, path)


def _rolling(values, window: int) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    window = max(1, min(window, len(values)))
    return np.convolve(values, np.ones(window) / window, mode="valid")


def fig3_training(episodes, path: Path) -> None:
    """Fig. 3: a) actions per episode over training, b) success rate over training, per agent.

    episodes: the online stage's episodes table as a DataFrame."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    window = max(1, len(episodes) // 20)
    for agent, df in episodes.groupby("agent", sort=True):
        x = df.episode.to_numpy()
        axes[0].plot(x[window - 1 :], _rolling(df.actions, window), label=agent)
        axes[1].plot(x[window - 1 :], 100 * _rolling(df.outcome == "overtake", window), label=agent)
    axes[0].set(
        xlabel="training episode",
        ylabel=f"actions per episode (mean of {window})",
        title="a) actions performed by L",
    )
    axes[1].set(
        xlabel="training episode",
        ylabel=f"overtakes [%] (mean of {window})",
        title="b) success rate",
        ylim=(0, 100),
    )
    for ax in axes:
        ax.legend(title="AFP agent")
    _save(fig, path)


def fig5_learning(episodes, path: Path) -> None:
    """Fig. 5: a) exploration share and imitation cost (mean free energy) per training
    quarter, b) free energy over training, c) training outcomes."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.2))
    quarter = 1 + 4 * np.arange(len(episodes)) // len(episodes)  # episodes in training order
    by_quarter = episodes.assign(quarter=quarter).groupby("quarter")
    q = by_quarter[["exploration_share", "mean_free_energy"]].mean()
    width = 0.38
    axes[0].bar(q.index - width / 2, q.exploration_share, width, label="exploration share")
    axes[0].bar(q.index + width / 2, q.mean_free_energy, width, label="imitation cost (mean F)")
    axes[0].set(
        xlabel="training quarter",
        ylim=(0, 1),
        xticks=q.index,
        title="a) exploration and imitation cost",
    )
    axes[0].legend()
    window = max(1, len(episodes) // 20)
    axes[1].plot(
        episodes.episode.to_numpy()[window - 1 :], _rolling(episodes.mean_free_energy, window)
    )
    axes[1].set(
        xlabel="training episode",
        ylabel=f"free energy F (mean of {window})",
        ylim=(0, 1),
        title="b) free energy",
    )
    outcomes = episodes.groupby(["agent", "outcome"]).size().unstack(fill_value=0)
    share = 100 * outcomes.div(outcomes.sum(axis=1), axis=0)
    share.plot.bar(ax=axes[2], rot=0)
    axes[2].set(
        xlabel="AFP agent", ylabel="share of training episodes [%]", title="c) training outcomes"
    )
    _save(fig, path)


def replay_still(episode, learner: str, title: str, path: Path) -> None:
    """A replay as one picture, in the road frame: every car's path along the road (s) and
    across it (d), its footprint drawn every second, darker as time goes on; the road's
    edges as lines, and the centre line of a two-way road dashed (its oncoming cars grey,
    one entry in the legend)."""
    steps = episode.steps
    fig, ax = plt.subplots(figsize=(10, 2.6))
    every = max(1, round(1.0 / max(steps[1][0] - steps[0][0], 1e-9))) if len(steps) > 1 else 1
    seen = {vid: v for _, states in steps for vid, v in states.items()}
    oncoming = sorted(vid for vid, v in seen.items() if v.role == "oncoming")
    others = sorted(set(seen) - {learner} - set(oncoming))
    palette = ["tab:red", "tab:orange", "tab:brown"]
    colours = {learner: "tab:blue", **dict(zip(others, palette, strict=False))}
    vehicles = [learner, *others, *oncoming]
    width = max(v.road_width_m for v in seen.values())
    for vid in vehicles:
        path_ = [states[vid] for _, states in steps if vid in states]
        colour = colours.get(vid, "tab:gray")
        label = vid if vid not in oncoming else ("oncoming" if vid == oncoming[0] else None)
        ax.plot([v.s for v in path_], [v.d for v in path_], color=colour, lw=1, label=label)
        for k, v in enumerate(path_[::every]):
            shade = 0.15 + 0.85 * k / max(1, len(path_[::every]) - 1)
            ax.add_patch(
                plt.Rectangle(
                    (v.s - v.length / 2, v.d - v.width / 2),
                    v.length,
                    v.width,
                    color=colour,
                    alpha=0.5 * shade,
                    lw=0,
                )
            )
    ax.axhline(0, color="k", lw=1)
    ax.axhline(width, color="k", lw=1)
    if learner in seen and seen[learner].centre_line_m < width:
        ax.axhline(seen[learner].centre_line_m, color="k", lw=0.8, ls="--")
    ax.set(xlabel="s along the road [m]", ylabel="d [m]", title=title, ylim=(-1, width + 1))
    ax.legend(loc="upper left", fontsize=8, ncol=len(vehicles) - max(len(oncoming) - 1, 0))
    _save(fig, path)


# SUMO's defaults for a passenger car: the lateral gap kept to a car alongside and the gap
# kept to the car ahead in the lane [m]
SUMO_MIN_GAP_LAT_M = 0.6
SUMO_MIN_GAP_M = 2.5
SAFETY_PANELS = [  # (column of eval/episodes.parquet, axis label, (SUMO's margin, m) or None)
    (
        "min_lateral_clearance_m",
        "min lateral clearance alongside [m]",
        ("minGapLat", SUMO_MIN_GAP_LAT_M),
    ),
    ("min_gap_in_line_m", "min gap in line [m]", ("minGap", SUMO_MIN_GAP_M)),
    ("min_ttc_s", "min time to collision [s]", None),
    ("max_abs_lateral_accel_mps2", "max |lateral accel| [m/s²]", None),
    ("max_abs_jerk_mps3", "max |jerk| along the road [m/s³]", None),
]


def safety_boxes(episodes, labels: dict[str, str], path: Path) -> None:
    """The safety and comfort metrics of the test episodes as box plots, one panel per
    metric: x the scenario, one box per method; SUMO's default minGapLat and minGap as
    dashed lines on the two clearance panels.

    episodes: eval's episodes table as a DataFrame; labels: each method's name in the report."""
    method_names = list(dict.fromkeys(episodes.method))
    scenario_names = list(dict.fromkeys(episodes.scenario))
    colours = {m: plt.get_cmap("tab20").colors[i % 20] for i, m in enumerate(method_names)}
    width = 0.8 / max(1, len(method_names))
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5))
    for ax, (column, ylabel, margin) in zip(axes.flat, SAFETY_PANELS, strict=False):
        for i, method in enumerate(method_names):
            offset = (i - (len(method_names) - 1) / 2) * width
            data, positions = [], []
            for j, scenario in enumerate(scenario_names):
                rows = episodes[(episodes.method == method) & (episodes.scenario == scenario)]
                values = rows[column].dropna().to_numpy(dtype=float)
                if values.size:
                    data.append(values)
                    positions.append(j + offset)
            if data:
                ax.boxplot(
                    data,
                    positions=positions,
                    widths=0.9 * width,
                    patch_artist=True,
                    boxprops={"facecolor": colours[method], "alpha": 0.6},
                    medianprops={"color": "k"},
                    flierprops={"markersize": 3},
                )
        if margin is not None:
            name, margin_m = margin
            ax.axhline(margin_m, color="k", ls="--", lw=1)
            ax.annotate(
                f"SUMO's default {name} {margin_m} m",
                (1, margin_m),
                xycoords=("axes fraction", "data"),
                ha="right",
                va="bottom",
                fontsize=8,
            )
        ax.set_xticks(range(len(scenario_names)), scenario_names, rotation=20)
        ax.set(ylabel=ylabel, xlim=(-0.6, len(scenario_names) - 0.4))
    legend = axes.flat[-1]
    legend.axis("off")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[m], alpha=0.6) for m in method_names]
    legend.legend(handles, [labels.get(m, m) for m in method_names], title="method", loc="center")
    fig.suptitle("Safety and comfort per test episode")
    fig.tight_layout()
    _save(fig, path)


def safe_share_heatmap(summary_df, labels: dict[str, str], learners: set[str], path: Path) -> None:
    """The report's figure at a glance: the safe-overtake % of every method (columns) in
    every scenario (rows), coloured from red (0) to green (100), each cell with its 95%
    interval under it; the best learner of each row framed (all of the best where several
    tie). The methods not in `learners` (the rule, SUMO's driver: the floor and ceiling) are
    never framed.

    summary_df: the report's summary (method, scenario, overtake_pct, overtake_lo,
    overtake_hi)."""
    method_names = list(dict.fromkeys(summary_df.method))
    scenario_names = list(dict.fromkeys(summary_df.scenario))
    cell = summary_df.set_index(["scenario", "method"])
    pct = np.full((len(scenario_names), len(method_names)), np.nan)
    for i, scenario in enumerate(scenario_names):
        for j, method in enumerate(method_names):
            if (scenario, method) in cell.index:
                pct[i, j] = cell.loc[(scenario, method), "overtake_pct"]
    fig, ax = plt.subplots(
        figsize=(1.25 * len(method_names) + 2.5, 0.5 * len(scenario_names) + 1.6)
    )
    ax.imshow(np.ma.masked_invalid(pct), cmap="RdYlGn", vmin=0, vmax=100, aspect="auto")
    learned = np.array([m in learners for m in method_names])
    for i, scenario in enumerate(scenario_names):
        theirs = pct[i][learned]
        best = np.nanmax(theirs) if np.isfinite(theirs).any() else np.nan
        for j, method in enumerate(method_names):
            if np.isnan(pct[i, j]):
                ax.text(j, i, "—", ha="center", va="center", fontsize=8)
                continue
            r = cell.loc[(scenario, method)]
            framed = learned[j] and pct[i, j] == best
            ink = "white" if not 15 <= pct[i, j] <= 85 else "black"  # the map's dark ends
            ax.text(
                j,
                i - 0.1,
                f"{r.overtake_pct:.1f}",
                ha="center",
                va="center",
                fontsize=9,
                weight="bold" if framed else "normal",
                color=ink,
            )
            ax.text(
                j,
                i + 0.25,
                f"{r.overtake_lo:.0f}–{r.overtake_hi:.0f}",
                ha="center",
                va="center",
                fontsize=6.5,
                color=ink,
            )
            if framed:
                ax.add_patch(
                    plt.Rectangle((j - 0.48, i - 0.48), 0.96, 0.96, fill=False, lw=1.8, ec="k")
                )
    for j in range(1, len(method_names)):  # a gap between the learners and the references
        if learned[j - 1] != learned[j]:
            ax.axvline(j - 0.5, color="white", lw=4)
    ax.set_xticks(
        range(len(method_names)), [labels.get(m, m) for m in method_names], rotation=30, ha="right"
    )
    ax.set_yticks(range(len(scenario_names)), scenario_names)
    ax.tick_params(length=0)
    ax.set_title(
        "Safe overtakes [%], the mean over training runs (95% interval under it; "
        "the best of each row framed)",
        fontsize=10,
    )
    fig.tight_layout()
    _save(fig, path)


def learning_curves(curve_df, labels: dict[str, str], path: Path) -> None:
    """Success over training, one panel per agent (single, multi): x the agent's training
    episodes (the end of each block), y the overtakes [%], one line per method (the mean over
    training seeds) with its 95% bootstrap interval over them shaded.

    curve_df: `aif_sumo.curves.success_curve`'s table; labels: each method's name in the
    report."""
    agents = [a for a in ("single", "multi") if a in set(curve_df.agent)]
    agents += sorted(set(curve_df.agent) - set(agents))
    agents = agents or ["single", "multi"]
    method_names = list(dict.fromkeys(curve_df.method))
    colours = {m: plt.get_cmap("tab20").colors[i % 20] for i, m in enumerate(method_names)}
    fig, axes = plt.subplots(1, len(agents), figsize=(6 * len(agents), 4.2), squeeze=False)
    for ax, agent in zip(axes[0], agents, strict=True):
        for method in method_names:
            rows = curve_df[(curve_df.method == method) & (curve_df.agent == agent)]
            rows = rows.sort_values("episodes_end")
            if rows.empty:
                continue
            x = rows.episodes_end.to_numpy(dtype=float)
            colour = colours[method]
            ax.plot(
                x,
                100 * rows.success_mean.to_numpy(dtype=float),
                color=colour,
                marker="o",
                markersize=3,
                label=labels.get(method, method),
            )
            ax.fill_between(
                x,
                100 * rows.success_lo.to_numpy(dtype=float),
                100 * rows.success_hi.to_numpy(dtype=float),
                color=colour,
                alpha=0.2,
                lw=0,
            )
        ax.set(
            xlabel="training episodes",
            ylabel="overtakes [%]",
            ylim=(0, 100),
            title=f"{agent} agent",
        )
        if ax.get_legend_handles_labels()[0]:
            ax.legend(title="method", loc="lower right")
    fig.suptitle("Success over training (mean over training seeds, 95% bootstrap interval)")
    fig.tight_layout()
    _save(fig, path)


def afp_dynamics(over_seeds_df, labels: dict[str, str], path: Path) -> None:
    """AFP's learning over training (Figs. 3a and 5 over training seeds): one panel per
    measure, x the agent's training episodes (the end of each block), one line per scenario
    family (the mean over training seeds) with its 95% bootstrap interval shaded.

    over_seeds_df: `aif_sumo.dynamics.over_seeds`'s table; labels: each measure's name."""
    families = list(dict.fromkeys(sorted(over_seeds_df.scenario)))
    colours = dict(zip(families, plt.get_cmap("tab10").colors, strict=False))
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), squeeze=False)
    for ax, (measure, label) in zip(axes.flat, labels.items(), strict=False):
        for family in families:
            df = over_seeds_df
            rows = df[(df.scenario == family) & (df.measure == measure)].sort_values("block")
            if rows.empty:
                continue
            x = rows.episodes_end.to_numpy(dtype=float)
            ax.plot(
                x,
                rows["mean"].to_numpy(dtype=float),
                color=colours[family],
                marker="o",
                markersize=3,
                label=family,
            )
            ax.fill_between(
                x,
                rows.lo.to_numpy(dtype=float),
                rows.hi.to_numpy(dtype=float),
                color=colours[family],
                alpha=0.2,
                lw=0,
            )
        ax.set(xlabel="the agent's training episodes", title=label)
    axes.flat[0].legend(title="family", fontsize="small")
    fig.suptitle(
        "AFP over training, per block of 500 episodes (mean over training seeds, "
        "95% bootstrap interval)"
    )
    fig.tight_layout()
    _save(fig, path)


def adaptation_curves(curves_df, path: Path, labels: dict[str, str] | None = None) -> None:
    """The safe share on each held-out family over its adaptation, one panel per family: x
    the adaptation episodes (the checkpoints), y safe overtakes [%], per method a solid line
    learning on from the trained models and a dashed one from scratch (the mean over
    training runs, the 95% bootstrap interval shaded).

    curves_df: `aif_sumo.adaptation.curves`'s table."""
    labels = labels or {}
    families = list(dict.fromkeys(curves_df.family))
    method_names = list(dict.fromkeys(curves_df.method))
    colours = {m: plt.get_cmap("tab10").colors[i % 10] for i, m in enumerate(method_names)}
    cols = min(3, len(families)) or 1
    rows_n = -(-len(families) // cols) or 1
    fig, axes = plt.subplots(rows_n, cols, figsize=(5 * cols, 3.8 * rows_n), squeeze=False)
    for ax, family in zip(axes.flat, families, strict=False):
        for method in method_names:
            for start, style in (("adapted", "-"), ("scratch", "--")):
                df = curves_df
                rows = df[(df.family == family) & (df.method == method) & (df.start == start)]
                if rows.empty:
                    continue
                rows = rows.sort_values("checkpoint")
                x = rows.checkpoint.to_numpy(dtype=float)
                label = labels.get(method, method) + ("" if start == "adapted" else ", scratch")
                ax.plot(
                    x,
                    rows.safe_pct.to_numpy(dtype=float),
                    style,
                    color=colours[method],
                    marker="o",
                    markersize=3,
                    label=label,
                )
                ax.fill_between(
                    x,
                    rows.lo.to_numpy(dtype=float),
                    rows.hi.to_numpy(dtype=float),
                    color=colours[method],
                    alpha=0.12,
                    lw=0,
                )
        ax.axhline(90, color="grey", lw=0.8, ls=":")
        ax.set(
            xlabel="adaptation episodes", ylabel="safe overtakes [%]", ylim=(0, 100), title=family
        )
    for ax in list(axes.flat)[len(families) :]:
        ax.axis("off")
    if families:
        axes.flat[0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle(
        "Adapting to held-out roads: learning on (solid) and from scratch (dashed); "
        "mean over training runs, 95% bootstrap interval"
    )
    fig.tight_layout()
    _save(fig, path)


def adaptation_epsilon(training_df, path: Path, window: int = 10) -> None:
    """AFP's ε over each adaptation: x the adaptation episode, y its mean ε over the
    episode's decisions (the mean over training runs, then over `window` episodes), one
    line per family, learning on (solid) and from scratch (dashed).

    training_df: the adapt stage's training.parquet as a DataFrame."""
    df = training_df[training_df.epsilon.notna()]
    families = list(dict.fromkeys(df.family))
    colours = dict(zip(families, plt.get_cmap("tab10").colors, strict=False))
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for family in families:
        for start, style in (("adapted", "-"), ("scratch", "--")):
            rows = df[(df.family == family) & (df.start == start)]
            if rows.empty:
                continue
            mean = rows.groupby("episode").epsilon.mean().sort_index()
            y = _rolling(mean.to_numpy(), window)  # each point at its window's last episode
            ax.plot(
                mean.index[len(mean) - len(y) :],
                y,
                style,
                color=colours[family],
                label=family if start == "adapted" else None,
            )
    ax.set(
        xlabel="adaptation episode",
        ylabel="mean ε of the episode",
        ylim=(0, 1),
        title=f"AFP's ε over adaptation (solid: learning on, dashed: from scratch; "
        f"rolling mean of {window})",
    )
    if families:
        ax.legend(title="family", fontsize="small")
    fig.tight_layout()
    _save(fig, path)
