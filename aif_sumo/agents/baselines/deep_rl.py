"""Baselines DQN and PPO from Stable-Baselines3 (the optional extra `aif_sumo[rl]`, CPU
only), trained through the Gymnasium environment (`aif_sumo.gym.OvertakeEnv`) on the other
learners' protocol: the same start positions × attempts over the same training scenarios,
in the same order, with the same training seeds, observations and compass actions, and the
baselines' reward. `ProtocolEnv` is that protocol as one environment; training stops when
its episodes are spent. DQN's ε follows the tabular learners' schedule, by episode. The
discount is [baselines] `gamma`, the networks two ReLU layers of `rl_hidden` units, Adam's
step `rl_learning_rate` (each method may set its own: [baselines.dqn], [baselines.ppo]); the
rest are Stable-Baselines3's defaults.

A model is Stable-Baselines3's own file (`<method>_<single|multi>.zip`, its format); the
frozen agent acts on the network's greedy (deterministic) choice. A training run stopped
halfway starts again from its first episode (Stable-Baselines3 keeps no checkpoint of its
replay buffer here), so it loses the run, not rows: the same seed gives the same rows.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np

from aif_sumo import interrupts, observation, seeds, store, training
from aif_sumo.agents import compass
from aif_sumo.agents.base import LastDelivered
from aif_sumo.agents.baselines import qlearning
from aif_sumo.config import DEEP_RL, Config
from aif_sumo.errors import InputError
from aif_sumo.gym import OvertakeEnv
from aif_sumo.rollout import Episode
from aif_sumo.scenario import find_scenario
from aif_sumo.sensing import episode_sensor

# what the network's input means (`observation.vector`), kept in the model file: 2, the
# room to each edge in place of the distances to them; 3, the room of the lanes a pass takes
# and, on a two-way road, the oncoming car and how far the opposite lane is seen
OBSERVATION_VERSION = 3


def _algorithm(method: str):
    import stable_baselines3

    return {"dqn": stable_baselines3.DQN, "ppo": stable_baselines3.PPO}[method]


class ProtocolEnv(gymnasium.Env):
    """Training run `k`'s episodes with `n_objects` objects, in protocol order: each reset
    is the next one, each ended episode goes to `on_episode(training episode, outcome,
    the rollout's Episode)`. Once they are spent, `spent` is True (a reset then replays the last
    start, which the training's callback never lets run)."""

    def __init__(self, config: Config, n_objects: int, k: int, on_episode):
        scenarios = [find_scenario(config.run.scenarios_dir, s) for s in config.protocol.scenarios]
        run_seed = seeds.training_seed(config.run.seed, k)
        attempts = config.protocol.attempts
        self.plan = [
            (
                training.TrainingEpisode(position * attempts + a, position, a, scenario, seed, k),
                start,
            )
            for position, scenario, seed, start in training.start_positions(
                config, scenarios, run_seed
            )
            if len(scenario.objects) == n_objects
            for a in range(attempts)
        ]
        self.config, self.on_episode = config, on_episode
        self.done = 0  # episodes ended
        self.env = OvertakeEnv(self.plan[0][0].scenario.name, config)
        self.observation_space = self.env.observation_space
        self.action_space = self.env.action_space

    @property
    def spent(self) -> bool:
        return self.done >= len(self.plan)

    @property
    def current(self) -> training.TrainingEpisode:
        return self.plan[min(self.done, len(self.plan) - 1)][0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        episode, start = self.plan[min(self.done, len(self.plan) - 1)]
        if episode.scenario.name != self.env.scenario.name:  # one libsumo SUMO a process
            self.env.close()
            self.env = OvertakeEnv(episode.scenario.name, self.config)
        run_seed = seeds.training_seed(self.config.run.seed, episode.training_seed)
        sensor = episode_sensor(
            self.config, episode.scenario, False, run_seed, episode.seed, episode.attempt
        )
        return self.env.reset(options={"start": start, "sensor": sensor})

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.on_episode(self.current, info["outcome"], self.env.rollout.episode())
            self.done += 1
        return obs, reward, terminated, truncated, info

    def close(self):
        self.env.close()


def train(
    config: Config, method: str, n_objects: int, k: int, parts, schema, name: str, path
) -> None:
    """Training run `k` of DQN or PPO for `n_objects` objects (the agent `name`d), each
    episode's row journaled in `parts` as it ends (`schema`: the baselines stage's); saves
    the model at `path`."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)  # one worker, one core: the stage runs several side by side
    b = config.baselines
    with store.Journal(parts, f"{k:03d}-{name}", schema) as journal:
        epsilon = [1.0]

        def on_episode(ep: training.TrainingEpisode, outcome: str, result: Episode):
            journal.append(
                [
                    {
                        # as the other learners count them: every observation, one action fewer
                        "method": method,
                        **ep.key(agent=name),
                        "outcome": outcome,
                        "steps": len(result.steps),
                        "actions": len(result.steps) - 1,
                        # Stable-Baselines3 keeps no record of which steps explored: null
                        "exploration_share": None,
                        "epsilon": epsilon[0] if method == "dqn" else None,
                        "duration_s": result.duration_s,
                    }
                ]
            )

        env = ProtocolEnv(config, n_objects, k, on_episode)

        class Budget(BaseCallback):  # stop when the protocol's episodes are spent, or Ctrl-C
            def _on_step(self) -> bool:
                return not env.spent and not interrupts.requested()

        protocol = config.protocol.start_positions * config.protocol.attempts

        def schedule(_progress):  # DQN's ε by the protocol's episode, as the tabular learners'
            epsilon[0] = qlearning.epsilon(
                env.current.episode, protocol, b.explore_share, b.epsilon_min
            )
            return epsilon[0]

        seed = int(
            seeds.derive_rng(seeds.training_seed(config.run.seed, k), method, n_objects).integers(
                2**31
            )
        )
        if config.run.continue_from:  # the weights that run learned, learning on here
            source = config.continued.models_dir / Path(path).relative_to(config.models_dir)
            model = _load(
                method,
                source,
                env=env,
                custom_objects={"learning_rate": b.rl_learning_rate, "gamma": b.gamma},
            )
            model.set_random_seed(seed)
        else:
            model = _algorithm(method)(
                "MlpPolicy",
                env,
                learning_rate=b.rl_learning_rate,
                gamma=b.gamma,
                policy_kwargs={"net_arch": [b.rl_hidden] * 2},
                seed=seed,
                device="cpu",
                verbose=0,
            )
        if method == "dqn":
            model.exploration_schedule = schedule
        model.learn(total_timesteps=10**12, callback=Budget())  # Budget ends it
        env.close()
    interrupts.check()  # stopped halfway: the run is lost, not saved (it starts again)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.stem}.partial.zip")  # written whole, then renamed
    model.aif_observation = OBSERVATION_VERSION
    # not DQN's ε schedule: pickled, it is the closure above and the whole ProtocolEnv with
    # it, and loading puts SB3's own schedule in its place anyway (`train` then sets ours).
    # The optimizer's state stays: a run with continue_from learns on with it
    model.save(partial, include=["aif_observation"], exclude=["exploration_schedule"])
    partial.replace(path)


def _load(method: str, path, **kwargs):
    """The model file at `path` (a missing one, or one of another observation: an
    InputError naming it), loaded by Stable-Baselines3 with `kwargs`."""
    if not Path(path).is_file():
        raise InputError(f"{path}: model file not found; run `aif-sumo baselines` first")
    model = _algorithm(method).load(path, device="cpu", **kwargs)
    seen = getattr(model, "aif_observation", None)
    if seen != OBSERVATION_VERSION:
        raise InputError(
            f"{path}: a {method} model of observation version {seen!r}, "
            f"expected {OBSERVATION_VERSION}; rerun `aif-sumo baselines`"
        )
    return model


class DeepRLAgent(LastDelivered):
    """A trained DQN or PPO model, frozen: the greedy choice on the environment's view.
    SB3's own loop trains it (`train`), not the protocol's, and learns on from a saved
    model there too ([run] continue_from: the weights and what SB3 keeps with them; a DQN's
    replay buffer starts empty, as SB3 does not keep it in the model file)."""

    method = ""  # the algorithm's name in DEEP_RL: each has its class (`AGENTS`)
    learns_on = True

    @classmethod
    def load(cls, path, config: Config, n_objects: int | None = None) -> DeepRLAgent:
        return cls(path, config)

    def __init__(self, path, config: Config):
        self.model = _load(self.method, path)
        self.speed_step_mps = config.protocol.speed_step_mps
        self.lateral_mps = config.protocol.lateral_mps
        self.model.policy.set_training_mode(False)
        space = self.model.observation_space
        self.low, self.high = space.low, space.high

    def decide(self) -> tuple[float, float]:
        states = self.seen
        me = states[self.learner]
        seen = observation.view(states, self.learner, self.objects)
        return compass.velocity(
            self.choice(np.clip(seen, self.low, self.high)),
            me.speed_s,
            self.speed_step_mps,
            self.lateral_mps,
        )

    def choice(self, seen: np.ndarray) -> int:
        """The greedy action: `predict(seen, deterministic=True)`'s own computation (its
        tensor, the policy's `_predict`), without what predict does around it each call (the
        training mode set again, checks, copies), which cost more than SUMO's step."""
        import torch

        with torch.no_grad():
            obs = torch.as_tensor(seen.reshape(1, -1)).float()  # as obs_to_tensor + preprocess
            return int(self.model.policy._predict(obs, deterministic=True)[0])


# the frozen agent of each algorithm, by name
AGENTS = {m: type(f"{m.upper()}Agent", (DeepRLAgent,), {"method": m}) for m in DEEP_RL}
