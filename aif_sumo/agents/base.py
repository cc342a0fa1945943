"""The contract every method's agent keeps, as Stable-Baselines3's algorithms share
`predict`/`save`/`load` and pymdp's agent names each step of its loop.

An episode is `begin`, then per step `observe(states)` (perceive and infer) and `decide()`
(the learner's target velocity), then `finish(outcome)`. Learning is the training loop's
business, not the agent's: between `observe` and `decide` the loop calls `learn()` (as pymdp's
loop calls `infer_parameters` between `infer_states` and `infer_policies`), and after
`finish` it calls `learn(outcome)`. A frozen agent is one nobody calls `learn` on; `load`
gives one, and `act(states)` (observe, then decide) is how it drives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aif_sumo.sim import VehicleState

States = dict[str, VehicleState] | None  # as the sensors delivered them; None: lost


class Agent:
    """What a method's agent does; subclasses give `observe`, `decide` and the files."""

    frozen = True  # a loaded agent is; a learner's own constructor makes one that is not
    # its training may go on from a saved model ([run] continue_from, `continued`)
    learns_on = False

    def begin(self, learner: str, objects: list[str], rng: np.random.Generator) -> None:
        """Start an episode driving `learner` among `objects`; `rng` is the episode's."""
        self.learner, self.objects, self.rng = learner, list(objects), rng

    def observe(self, states: States) -> None:
        """Perceive this step's states (None: the sensors delivered nothing) and infer."""
        raise NotImplementedError

    def learn(self, outcome: str | None = None) -> None:
        """Learn from the step just observed, or (`outcome`) from the episode just finished:
        the training loop's call. Nothing for a method fitted or trained outside the loop."""

    def decide(self) -> tuple[float, float]:
        """The target velocity (speed_s, speed_d) [m/s] for the step just observed."""
        raise NotImplementedError

    def act(self, states: States) -> tuple[float, float]:
        """Observe, then decide: one step of a frozen agent (`rollout.Driver`)."""
        self.observe(states)
        return self.decide()

    def finish(self, outcome: str) -> None:
        """End the episode with its outcome (`rollout.OUTCOMES`)."""

    def save(self, path: Path) -> None:
        raise NotImplementedError

    @classmethod
    def load(cls, path: Path | None, config, n_objects: int) -> Agent:
        """The frozen agent of model file `path` (a missing or foreign one: an InputError
        naming it and the stage to run), set as `config` says for `n_objects` objects."""
        raise NotImplementedError

    @classmethod
    def continued(cls, path: Path, config, n_objects: int) -> Agent:
        """A learner set as `config` says, starting from what model file `path` learned (an
        agent that `learns_on` and is trained by the stage's loop; a method with a trainer
        of its own, `Method.trainer`, learns on there)."""
        raise NotImplementedError


def learning(agent: Agent):
    """The training loop's driver for `agent` (`rollout.Driver`): observe, learn, decide."""
    if agent.frozen:
        raise ValueError(f"a frozen {type(agent).__name__} learns nothing: train a new one")

    def drive(states: States) -> tuple[float, float]:
        agent.observe(states)
        agent.learn()
        return agent.decide()

    return drive


class LastDelivered(Agent):
    """An agent that meets a lost step with the states its sensors delivered last: what a
    driver without a model to predict with can do. `decide` reads them as `self.seen`."""

    def observe(self, states: States) -> None:
        if states is not None:
            self.seen = states
