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
