"""The errors a stage ends with: the CLI (`aif_sumo.cli.main`) prints each as one line on
stderr, no traceback, and exits with a status that says whose move it is:

- 2, `InputError`: the user's input (scenario, config, result file, results folder) is
  wrong; the message names it and what was expected, and running again fails the same way
  until it is fixed.
- 1, `SimulationError` and `WorkerError`: the input was fine, but SUMO or the worker
  processes failed at run time; nothing needs fixing in the input, and running again may
  succeed.
"""


class InputError(Exception):
    """Bad input (scenario, config, result file, results folder): the message names it and
    what was expected. Exit status 2: the user can fix it."""


class SimulationError(Exception):
    """SUMO could not do what was asked (start, step, a vanished vehicle). Exit status 1: the
    input was fine and the failure happened at run time, so running again may succeed."""


class WorkerError(Exception):
    """Worker processes kept dying (killed, out of memory): the stage cannot finish. Exit
    status 1: the input was fine and the failure happened at run time, so running again (with
    fewer workers, or more memory) may succeed."""
