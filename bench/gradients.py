"""The deep-RL learners' own work, timed alone: the floor beside SUMO's that no harness change
removes.

Each DQN and PPO model `make run` trained says how many updates it made (Stable-Baselines3's
`_n_updates`: DQN's gradient steps, PPO's epochs over its rollout). Those updates are timed
here on the trained networks themselves, fed random transitions of the observation's shape
(an update's cost does not depend on what the transitions hold): DQN's `train` for a batch
of gradient steps from a filled replay buffer, PPO's `train` over a full rollout buffer. The
floor is the updates of every training run at those times, over the stage's workers.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

RUN = Path("results") / "paper"
DQN_STEPS = 2_000  # timed gradient steps, after as many again to warm up


def _quiet(model) -> None:
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(None, []))


def _dqn_step_s(path: Path) -> float:
    from stable_baselines3 import DQN
    from stable_baselines3.common.buffers import ReplayBuffer

    model = DQN.load(path, device="cpu")
    _quiet(model)
    rng = np.random.default_rng(0)
    space, n = model.observation_space, 10_000
    buffer = ReplayBuffer(n, space, model.action_space, device="cpu")
    for _ in range(n):
        obs = rng.normal(size=(1, *space.shape)).astype(space.dtype)
        action = rng.integers(model.action_space.n, size=(1, 1))
        buffer.add(obs, obs, action, np.zeros(1), np.zeros(1), [{}])
    model.replay_buffer = buffer
    model.train(gradient_steps=DQN_STEPS, batch_size=model.batch_size)  # warm-up
    start = time.perf_counter()
    model.train(gradient_steps=DQN_STEPS, batch_size=model.batch_size)
    return (time.perf_counter() - start) / DQN_STEPS


def _ppo_epoch_s(path: Path) -> float:
    import torch
    from stable_baselines3 import PPO

    model = PPO.load(path, device="cpu")
    _quiet(model)
    rng = np.random.default_rng(0)
    buffer = model.rollout_buffer
    buffer.reset()
    space = model.observation_space
    for _ in range(model.n_steps):
        obs = rng.normal(size=(1, *space.shape)).astype(space.dtype)
        with torch.no_grad():
            action, value, log_prob = model.policy(torch.as_tensor(obs))
        buffer.add(obs, action.numpy(), np.zeros(1), np.zeros(1, dtype=bool), value, log_prob)
    buffer.compute_returns_and_advantage(value, np.zeros(1, dtype=bool))
    model.train()  # warm-up; its first pass flattened the buffer, which the timed pass reads
    start = time.perf_counter()
    model.train()
    return (time.perf_counter() - start) / model.n_epochs


def _updates(path: Path) -> int:
    import json
    import zipfile

    with zipfile.ZipFile(path) as z:
        return int(json.loads(z.read("data"))["_n_updates"])


def floor(workers: int, run: Path = RUN) -> dict:
    """Per method: the updates of all its training runs, an update's time on training run
    0's models, and the seconds they come to over `workers`."""
    import torch

    torch.set_num_threads(1)  # as in the stage's workers (`executor._worker_init`)
    out = {}
    for method, timed in (("dqn", _dqn_step_s), ("ppo", _ppo_epoch_s)):
        models = sorted(run.glob(f"baselines/seed-*/{method}_*.zip"))
        if not models:
            continue
        updates = {p: _updates(p) for p in models}
        # timed on training run 0's model of each object count (its network's input size)
        per_update = {p.stem: timed(p) for p in models if p.parent.name == "seed-0"}
        out[method] = {
            "updates": sum(updates.values()),
            "update": "gradient step" if method == "dqn" else "epoch over the rollout",
            "update_ms": {k: 1e3 * v for k, v in per_update.items()},
            "floor_s": sum(n * per_update[p.stem] for p, n in updates.items()) / workers,
        }
    out["floor_s"] = sum(v["floor_s"] for v in out.values() if isinstance(v, dict))
    return out
