"""Errors a user can fix: each becomes one line on stderr and exit status 2."""


class InputError(Exception):
    """Bad input (scenario, config, result file): the message names it and what was expected."""


class SimulationError(Exception):
    """SUMO could not do what was asked (start, step, a vanished vehicle)."""


class WorkerError(Exception):
    """Worker processes kept dying (killed, out of memory): the stage cannot finish."""
