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
    edges as lines."""
    steps = episode.steps
    fig, ax = plt.subplots(figsize=(10, 2.6))
    every = max(1, round(1.0 / max(steps[1][0] - steps[0][0], 1e-9))) if len(steps) > 1 else 1
    others = sorted({vid for _, states in steps for vid in states} - {learner})
    palette = ["tab:red", "tab:orange", "tab:brown"]
    colours = {learner: "tab:blue", **dict(zip(others, palette, strict=False))}
    vehicles = [learner, *others]
    width = max(v.road_width_m for _, states in steps for v in states.values())
    for vid in vehicles:
        path_ = [states[vid] for _, states in steps if vid in states]
        colour = colours.get(vid, "tab:gray")
        ax.plot([v.s for v in path_], [v.d for v in path_], color=colour, lw=1, label=vid)
        for k, v in enumerate(path_[::every]):
            shade = 0.15 + 0.85 * k / max(1, len(path_[::every]) - 1)
            ax.add_patch(plt.Rectangle((v.s - v.length / 2, v.d - v.width / 2), v.length,
                                       v.width, color=colour, alpha=0.5 * shade, lw=0))  # fmt: skip
    ax.axhline(0, color="k", lw=1)
    ax.axhline(width, color="k", lw=1)
    ax.set(xlabel="s along the road [m]", ylabel="d [m]", title=title, ylim=(-1, width + 1))
    ax.legend(loc="upper left", fontsize=8, ncol=len(vehicles))
    _save(fig, path)
