"""The `aif-sumo` command: parse, load the config, run a stage, report in one line.

Whatever ends a command ends it in one line on stderr, never a traceback: bad input (exit 2)
and a failure of SUMO or of the workers (1) in their own words (`aif_sumo.errors`), Ctrl-C,
SIGTERM and SIGHUP as an interruption (128 + the signal), and anything nobody foresaw as
what failed, with its traceback written to a log file under the run (1).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path

from aif_sumo import interrupts, lock, plan, store
from aif_sumo.config import load_config
from aif_sumo.errors import InputError, SimulationError, WorkerError
from aif_sumo.executor import Executor, default_workers
from aif_sumo.stages import STAGES


def _record_time(config, stage: str, seconds: float, executor: Executor) -> None:
    """Each stage's last wall time, in results/<run>/timings.json (read by `make bench`)."""
    path = config.run_dir / "timings.json"
    try:
        timings = json.loads(path.read_text())
    except (OSError, ValueError):
        timings = {}
    timings[stage] = {
        "seconds": round(seconds, 1),
        "workers": executor.workers,
        "executor": executor.kind,
    }
    store.write_text(path, json.dumps(timings, indent=2) + "\n")


def _stage(args) -> int:
    stage = STAGES[args.stage]
    config = load_config(args.config)
    if stage.trains and config.run.models_of:
        raise InputError(
            f"{args.config}: [run] models_of = {config.run.models_of!r}: this run "
            f"plays those models; run `aif-sumo {stage.name}` with that config"
        )
    store.check_writable(config.run_dir)
    executor = Executor(args.executor, args.workers, args.address)
    args.run_dir = config.run_dir
    with lock.held(config.run_dir, stage.name) as gone:
        if gone:
            print(
                f"aif-sumo: {config.run_dir}: took over the lock left by {gone}, whose "
                "process is gone",
                file=sys.stderr,
            )
        return _run_stage(args, stage, config, executor)


def _run_stage(args, stage, config, executor: Executor) -> int:
    stale = stage.status(config)
    if not stale:
        print(f"{stage.name}: up to date ({stage.manifest_path(config)}); nothing to do")
        if stage.name == "report":  # `make run` ends with Table 1 all the same
            from aif_sumo.stages import report

            print("\n".join(report.table1_lines(config)))
        return 0
    tasks = [t for t in stale if t]
    # what the stale tasks read upstream ("task <stage>/<name>", or a whole "stage <name>")
    # must be up to date; a stage without a manifest may be files made by the library (a
    # missing file is an error of its own)
    reads = {
        name
        for t in stage.tasks(config)
        if t.name in tasks
        for name in t.inputs
        if name.startswith(("task ", "stage "))
    }
    # a task of the run learned on from: "continues <config>: <stage>/<task>"
    reads |= {
        "task " + name.split(": ", 1)[1]
        for t in stage.tasks(config)
        if t.name in tasks
        for name in t.inputs
        if name.startswith("continues ")
    }
    for name, upstream, where in _upstream(stage, config):
        if not upstream.manifest(where):
            continue
        mine = {r for r in reads if r.startswith(f"task {name}/")}
        if f"stage {name}" not in reads and not mine:
            continue
        behind = upstream.status(where)
        if behind and (
            f"stage {name}" in reads or "" in behind or {f"task {name}/{t}" for t in behind} & mine
        ):
            raise InputError(
                f"{args.stage} reads what {name} writes, which is not up to date: "
                f"run `aif-sumo {name} --config {where.path}` first"
            )
    if tasks:
        print(f"{stage.name}: {len(tasks)} of {len(stage.tasks(config))} tasks to run")
    keys = {t.name: t.key for t in stage.tasks(config)}
    start = time.perf_counter()
    summary = stage.run(config, executor, set(tasks))
    print("\n".join(summary.lines()))
    if {t.name: t.key for t in stage.tasks(config)} != keys:  # its code, say, edited meanwhile
        raise InputError(
            f"{stage.name}: what it reads changed while it ran; its files are "
            f"written but not recorded: run `aif-sumo {stage.name}` again"
        )
    stage.record(config)
    _record_time(config, stage.name, time.perf_counter() - start, executor)
    return 0


def _upstream(stage, config):
    """(name, stage, the config it runs with) for each stage whose outputs `stage` reads: a
    training stage of a run playing `models_of` runs with that config. One with a manifest
    must be up to date; one without may be files made by the library (a missing file is an
    error of its own)."""
    for name in stage.after:
        # adapt learns on from the models of the run it continues from
        where = (
            (config.continued or config)
            if stage.name == "adapt"
            else _runs_with(STAGES[name], config)
        )
        yield name, STAGES[name], where


def _runs_with(stage, config):
    """The config `stage` runs with: `models_of`'s for a training stage of a run that plays
    another's models, else `config`."""
    return load_config(config.run.models_of) if stage.trains and config.run.models_of else config


def _status(args) -> int:
    """What `make run` would run with this config, stage by stage, and why."""
    config = load_config(args.config)
    if who := lock.holder(config.run_dir):  # read, not taken: status waits for no one
        print(f"{config.run_dir}: in use by {who}")
    for name, stage in STAGES.items():
        if name != "report" and (name == "adapt") != bool(config.adapt.families):
            continue  # an adaptation run has adapt and report; any other run all but adapt
        if stage.trains and not config.run.models_of and not plan.trains(config):
            continue  # nothing to train: eval and report alone
        where = _runs_with(stage, config)
        stale = stage.status(where)
        tasks = stage.tasks(where)
        label = f"{name} ({where.path})" if where is not config else name
        if not stale:
            print(f"{label}: up to date ({len(tasks)} tasks)")
            continue
        print(f"{label}: {len([t for t in stale if t])} of {len(tasks)} tasks to run")
        by_reason: dict[tuple, list[str]] = {}
        for task, why in stale.items():
            by_reason.setdefault(tuple(why), []).append(task or "(the stage's files)")
        for why, names in by_reason.items():
            shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
            reasons = "; ".join(why[:3]) + (f"; and {len(why) - 3} more" if len(why) > 3 else "")
            print(f"  {shown}: {reasons}")
    bench = Path("results/bench.json")
    if bench.is_file() and (timed := json.loads(bench.read_text()).get("code")) != (
        today := plan.package_digest()
    ):
        print(f"bench: {bench} timed code {timed}, today's is {today}: `make bench` times it")
    return 0


def _scenario(args) -> int:
    from aif_sumo.authoring import new_scenario

    route = [e for e in args.route.split(",") if e]
    scenario = new_scenario(Path(args.net), route, args.objects, args.side, Path(args.out))
    side = {"both": "on either side", "opposite": "through the oncoming traffic's lane"}.get(
        args.side, f"on the {args.side}"
    )
    print(
        f"scenario: {scenario.name}: {len(scenario.objects)} object(s) to pass {side} "
        f"along {' '.join(route)}; written to {scenario.sumocfg}"
    )
    return 0


def _replay(args) -> int:
    from aif_sumo import replay

    run = Path(args.run)
    if not run.is_dir() and (Path("results") / run).is_dir():  # a run's name
        run = Path("results") / run
    config = replay.run_config(run)
    args.run_dir = config.run_dir
    row = replay.recorded(config, args.method, args.scenario, args.seed, args.training_seed)
    gif = Path(args.gif) if args.gif else None
    episode = replay.replay(
        config, args.method, args.scenario, args.seed, args.gui, gif, args.training_seed
    )
    print(
        f"replay: {args.method} in {args.scenario}, test seed {args.seed}: {episode.outcome} "
        f"after {episode.duration_s:.1f} s (eval recorded: {row['outcome']}, {row['steps']} "
        f"steps)" + (f"; GIF written to {gif}" if gif else "")
    )
    if (episode.outcome, len(episode.steps)) != (row["outcome"], row["steps"]):
        print("aif-sumo: error: the replay differs from the eval row", file=sys.stderr)
        return 1
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="aif-sumo", description=__doc__)
    sub = parser.add_subparsers(dest="stage", required=True)
    for name, stage in STAGES.items():
        p = sub.add_parser(name, help=stage.summary)
        p.add_argument("--config", required=True, help="pipelines/<name>.toml")
        p.add_argument(
            "--workers",
            type=int,
            default=default_workers(),
            help="worker processes, one SUMO each (default: the machine's cores)",
        )
        p.add_argument("--executor", default="local", help="local (a process pool) or ray")
        p.add_argument("--address", help="with --executor ray: a running Ray cluster to join")
    status = sub.add_parser("status", help="what each stage would run, and why")
    status.add_argument("--config", required=True, help="pipelines/<name>.toml")
    scenario = sub.add_parser("scenario", help="write a scenario on an existing SUMO network")
    new = scenario.add_subparsers(dest="action", required=True).add_parser(
        "new", help="one of the bundled families on your network and route"
    )
    new.add_argument("--net", required=True, help="NET.net.xml")
    new.add_argument("--route", required=True, help="EDGE[,EDGE...], in driving order")
    new.add_argument("--objects", type=int, default=1, help="1 or 2 slower objects")
    new.add_argument(
        "--side", default="left", help="left, right, both, or opposite: on a two-way road"
    )
    new.add_argument("--out", required=True, help="DIR: writes DIR/<DIR's name>.sumocfg")
    replay = sub.add_parser("replay", help="play a test episode of a run again")
    replay.add_argument("--run", required=True, help="results/<run> (or the run's name)")
    replay.add_argument("--method", required=True, help="one of the run's [eval] methods")
    replay.add_argument("--scenario", required=True)
    replay.add_argument("--seed", type=int, required=True, help="the test seed (eval's seed)")
    replay.add_argument(
        "--training-seed",
        type=int,
        default=0,
        help="which training run of a trained method (default 0)",
    )
    replay.add_argument("--gui", action="store_true", help="watch it in sumo-gui")
    replay.add_argument("--gif", help="OUT.gif: sumo-gui's view of every step (needs a display)")
    return parser


COMMANDS = {"status": _status, "scenario": _scenario, "replay": _replay}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    command = COMMANDS.get(args.stage, _stage)
    previous = {s: signal.getsignal(s) for s in interrupts.STOPS}
    interrupts.like_ctrl_c()
    try:
        return command(args)
    except InputError as e:
        print(f"aif-sumo: error: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"aif-sumo: SUMO error: {e}", file=sys.stderr)
        return 1
    except WorkerError as e:
        print(f"aif-sumo: error: {e}; run the stage again to finish it", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        signum = interrupts.received()
        print(
            f"aif-sumo: interrupted ({signal.Signals(signum).name}); finished episodes are "
            "kept: run it again to go on",
            file=sys.stderr,
        )
        return 128 + signum
    except Exception as e:  # nobody foresaw it: one line here, the whole story in the log
        log = _crash_log(getattr(args, "run_dir", None), args.stage)
        what = (str(e).strip().splitlines() or [""])[0][:200]
        print(
            f"aif-sumo: {args.stage} failed: {type(e).__name__}"
            f"{': ' + what if what else ''} (traceback in {log})",
            file=sys.stderr,
        )
        return 1
    finally:  # as they were: main() may be called in a process that goes on
        for s, handler in previous.items():
            signal.signal(s, handler)


def _crash_log(run_dir: Path | None, command: str) -> Path:
    """Write the traceback being handled to `<run>/logs/<command>-<time>-<pid>.log` (the
    temporary folder when there is no run, or it cannot be written)."""
    name = f"{command}-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.log"
    text = f"aif-sumo {' '.join(sys.argv[1:])}\n\n{traceback.format_exc()}"
    for folder in ([Path(run_dir) / "logs"] if run_dir else []) + [Path(tempfile.gettempdir())]:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            (folder / name).write_text(text)
            return folder / name
        except OSError:
            continue
    return Path("(nowhere: no folder could be written)")


if __name__ == "__main__":
    sys.exit(main())
