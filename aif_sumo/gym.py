"""`OvertakeEnv`: a scenario as a Gymnasium environment, for any RL library.

The same scenarios, the same 8 compass actions (A^+) and the same outcomes as the pipeline's
learners. An observation is the learner's own view in the road frame (`observation`): per
object its position and velocity relative to the learner (Δs, Δd, Δspeed_s, Δspeed_d), then
the learner's speed along and across the road and its room to the edges of the lanes a pass
takes (`observation.passing_room`); on a two-way road, the nearest oncoming car it sees and
how far it sees. The reward
is the baselines' (`rollout.TERMINAL_REWARD`): +1 for an overtake, −1 for a near miss, a
collision or leaving the road, 0 for running out of time, minus [baselines] `step_cost` every
step. An overtake, a near miss, a collision or leaving the road terminates the episode; the
scenario's time limit truncates it. SUMO failing inside the episode terminates it with
`info["error"]`.

The settings are a pipeline config's (`config`: a `Config` or a TOML file; the defaults
without one): the compass actions as [protocol] sets them, the step cost as [baselines] does,
the scenario from [run] scenarios_dir (the bundled scenarios unless it names a folder).

Starts come from the scenario's `aif.start.*` ranges, drawn with the environment's
generator, so `reset(seed=k)` gives the same episode every time. libsumo runs one SUMO per
process: run several environments in subprocesses, `gymnasium.vector.AsyncVectorEnv(...,
context="spawn")`. `gymnasium.make(ENV_ID)` finds it from any process: the id names this
module, which registers it when imported.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from aif_sumo import observation
from aif_sumo.agents import compass
from aif_sumo.config import Config, load_config
from aif_sumo.rollout import TERMINAL_REWARD, Rollout
from aif_sumo.scenario import find_scenario
from aif_sumo.sensing import Sensing
from aif_sumo.sim import Simulation

ENV_ID = "aif_sumo.gym:aif_sumo/Overtake-v0"  # module:id, so a fresh process imports us


POSITION_M, SPEED_MPS = 1e4, 100.0


class OvertakeEnv(gymnasium.Env):
    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: str = "single_left",
        config: Config | str | None = None,
        backend: str = "libsumo",
    ):
        config = Config() if config is None else config
        config = load_config(config) if isinstance(config, str) else config
        self.scenario = find_scenario(config.run.scenarios_dir, scenario)
        self.speed_step_mps = config.protocol.speed_step_mps
        self.lateral_mps = config.protocol.lateral_mps
        self.step_cost, self.backend = config.baselines.step_cost, backend
        self._sensing = Sensing.of(config, self.scenario, testing=False)
        n = len(self.scenario.objects)
        self.action_space = spaces.Discrete(len(compass.COMPASS))
        # physical limits, not the scenario's: positions within 10 km, speeds within 100 m/s
        per_object = [POSITION_M, POSITION_M, SPEED_MPS, SPEED_MPS]
        oncoming = [*per_object, POSITION_M] if self.scenario.two_way else []
        high = np.array(per_object * n + [SPEED_MPS, SPEED_MPS, POSITION_M, POSITION_M] + oncoming)
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self._sim: Simulation | None = None  # opened at the first reset
        self._rollout: Rollout | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode from a start drawn with the environment's generator, or from
        `options["start"]` (a list of `VehicleStart`: a protocol's own); its sensor is
        `options["sensor"]` (a protocol's own, `sensing.episode_sensor`), else the training
        world's drawing from the same generator."""
        super().reset(seed=seed)
        if self._sim is None:
            self._sim = Simulation(self.scenario, backend=self.backend)
        start = (options or {}).get("start") or self.scenario.sample_start(self.np_random)
        self._rollout = Rollout(self._sim, start)
        self._sensor = (options or {}).get("sensor") or self._sensing.sensor(
            np.random.default_rng(self.np_random.integers(2**63))
        )
        return self._observation(), {}

    def step(self, action):
        if self._rollout is None or self._rollout.outcome is not None:
            raise RuntimeError("step() after the episode ended: call reset() first")
        me = self._rollout.states[self.scenario.learner.id]
        self._rollout.advance(
            compass.velocity(int(action), me.speed_s, self.speed_step_mps, self.lateral_mps)
        )
        outcome = self._rollout.outcome
        reward = -self.step_cost
        info = {}
        if outcome is not None:
            info["outcome"] = outcome
            if outcome == "error":
                info["error"] = self._rollout.error
            else:
                reward += TERMINAL_REWARD[outcome]
        terminated = outcome in ("overtake", "near_miss", "collision", "off_road", "error")
        truncated = outcome == "timeout"
        return self._observation(), reward, terminated, truncated, info

    def _observation(self) -> np.ndarray:
        """What the sensors deliver, as `observation.vector` (a lost step: the last again)."""
        states = self._sensor(self._rollout.states)
        if states is None:
            return self._seen
        me = states.get(self.scenario.learner.id)
        if me is None:  # the learner is gone (its route ended, or SUMO lost it)
            return np.zeros(self.observation_space.shape)
        seen = observation.view(states, me.id, [o.id for o in self.scenario.objects])
        self._seen = np.clip(seen, -self.observation_space.high, self.observation_space.high)
        return self._seen

    @property
    def rollout(self) -> Rollout | None:
        """The episode under way (or just ended): its steps and outcome."""
        return self._rollout

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None


gymnasium.register(ENV_ID.split(":")[1], entry_point=OvertakeEnv)
