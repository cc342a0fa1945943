"""The pipeline's work, task by task, and what each task reads: its key.

A task (a learner's training run, a method's test episodes in one scenario, ...) is up to
date on its own. What it reads is named and hashed input by input: the config keys it uses,
the scenario files it plays, the code it runs (the package modules it imports, followed
through the imports, each read as its syntax tree: a comment, a docstring or a change of
layout moves no key, any change of what it does does) and the keys of the tasks whose outputs
it reads. Its key is the hash
of those. Keys chain, as a build system keys its actions: a key never depends on the bytes
another task wrote, so results made on another machine, whose floating-point last bits may
differ, are up to date here all the same.

The methods registry (`aif_sumo.methods`) imports every agent; its own bytes count, its
imports do not: each method declares the modules it runs (`Method.code`) and the
[baselines] keys it reads (`Method.settings`). The config module (`aif_sumo.config`) is
read through what it gives, the values of the tables a task reads (defaults included),
not through its bytes: a key added for one learner moves no other learner's tasks.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from aif_sumo import methods, scenario
from aif_sumo.config import FROZEN_AFP_KEYS, Config, load_config
from aif_sumo.errors import InputError
from aif_sumo.seeds import episode_seeds

_ROOT = Path(__file__).resolve().parent.parent  # the folder holding the package
REGISTRY = "aif_sumo.methods"
CONFIG = "aif_sumo.config"  # its values are inputs of their own (`config_input`)


@dataclass(frozen=True)
class Task:
    stage: str
    name: str
    inputs: dict[str, str]  # what it reads → its digest
    # what it alone writes, under results/<run>/ (a learner's model file; the rows it
    # journals go to the stage's shared files)
    outputs: tuple[str, ...] = ()
    # task-specific parameters, for the stage that runs it
    params: dict = dataclasses.field(default_factory=dict, compare=False, hash=False)

    @property
    def key(self) -> str:
        return _hash(json.dumps(sorted(self.inputs.items())))


def tasks(config: Config, stage: str) -> list[Task]:
    """The tasks of `stage` for `config`, in the order the stage runs them."""
    return Plan(config).tasks(stage)


def stage_key(config: Config, stage: str) -> str:
    """The hash of all the stage's task keys: it names the stage's work folder and stands in
    its files' metadata."""
    return Plan(config).stage_key(stage)


# --- what a task reads ---------------------------------------------------------------------


def config_input(
    config: Config, table: str, keys: tuple[str, ...] | None = None, label: str | None = None
) -> dict[str, str]:
    """A config table, or some of its keys, as one named input."""
    values = dataclasses.asdict(getattr(config, table))
    values.pop("per_method", None)
    if keys is not None:
        values = {k: values[k] for k in keys}
    name = (
        f"config [{label}]"
        if label
        else f"config [{table}]" + (f" {', '.join(keys)}" if keys else "")
    )
    return {name: _hash(json.dumps(values, sort_keys=True))}


def code_input(*modules: str) -> dict[str, str]:
    """The code of `modules` and everything of this package they import, file by file."""
    return {f"code {rel}": _code_digest(_ROOT / rel) for rel in closure(*modules)}


def scenario_input(s: scenario.Scenario) -> dict[str, str]:
    """A scenario's files: those in its folder and its network."""
    files = {p for p in s.sumocfg.parent.rglob("*") if p.is_file()} | {Path(s.net_file)}
    h = hashlib.sha256()
    for p in sorted(files):
        h.update(p.name.encode() + _file_digest(p).encode())
    return {f"scenario {s.name}": h.hexdigest()[:16]}


def training_run(task: Task) -> tuple[int, str]:
    """A training task's rows in its stage's files: (training run, agent)."""
    return task.params["k"], methods.difficulty(task.params["n_objects"])


def combined_key(tasks) -> str:
    """The hash of several tasks' keys (and of how many episodes each plays)."""
    return _hash(json.dumps([(t.name, t.key, len(t.params.get("seeds", ()))) for t in tasks]))


def _adapts(m: methods.Method) -> bool:
    """Whether a method learns on in the training loop from a model it trained (the adapt
    stage's learners): not one playing another's models, nor one with a trainer of its own."""
    return m.trained and m.plays is None and m.agent.learns_on and m.trainer is None


def _merged(inputs: dict[str, dict[str, str]]) -> dict[str, str]:
    return {k: v for named in inputs.values() for k, v in named.items()}


def task_input(task: Task) -> dict[str, str]:
    return {f"task {task.stage}/{task.name}": task.key}


def closure(*modules: str) -> tuple[str, ...]:
    """The package's files that importing `modules` runs (their packages' `__init__` files
    too), as paths from the package's folder; `aif_sumo.methods` is not followed, and
    `aif_sumo.config` counts through its values alone."""
    seen: set[str] = set()
    todo = list(modules)
    while todo:
        module = todo.pop()
        if module in seen or module == CONFIG or _path(module) is None:
            continue
        seen.add(module)
        parts = module.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]
        if module != REGISTRY:
            todo += _imports(module)
    return tuple(sorted(str(_path(m).relative_to(_ROOT)) for m in seen))


@functools.cache
def _path(module: str) -> Path | None:
    """The file of one of this package's modules; None for anything else."""
    if module.split(".")[0] != "aif_sumo":
        return None
    base = _ROOT.joinpath(*module.split("."))
    for p in (base / "__init__.py", base.with_suffix(".py")):
        if p.is_file():
            return p
    return None


def _imports(module: str) -> tuple[str, ...]:
    """What a module imports (`from a import b` as a.b too: b may be a module), functions'
    own imports included."""
    st = _path(module).stat()
    return _imports_of(module, st.st_mtime_ns, st.st_size)


@functools.cache
def _imports_of(module: str, mtime_ns: int, size: int) -> tuple[str, ...]:
    path = _path(module)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package up `level - 1` steps
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            found += [base, *(f"{base}.{a.name}" for a in node.names)]
    return tuple(found)


@functools.cache
def _file_digest_cached(path: Path, mtime_ns: int, size: int) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()[:16]


PACKAGE = Path(__file__).resolve().parent


def package_digest() -> str:
    """The digest of the whole package's behaviour, module by module (`code_digest`): what
    `results/bench.json` records as the code `make bench` timed, so `status` can say when
    the figures describe other code."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(f"{path.relative_to(PACKAGE)} {code_digest(path.read_text())}\n".encode())
    return h.hexdigest()[:16]


def trains(config: Config) -> bool:
    """Whether the run trains anything: it plays no other run's models and evaluates a
    method that learns (a run of the rule and SUMO's driver alone has only eval and report)."""
    return not config.run.models_of and any(methods.get(m).trained for m in config.eval.methods)


def code_digest(source: str) -> str:
    """The digest of a module's behaviour: its syntax tree without docstrings (comments and
    layout are not in the tree). The tree is Python's own, so it may differ between Python
    versions (3.11 is the one `results/` was made with)."""
    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return _hash(ast.dump(tree, include_attributes=False))


@functools.cache
def _code_digest_cached(path: Path, mtime_ns: int, size: int) -> str:
    return code_digest(path.read_text())


def _code_digest(path: Path) -> str:
    st = path.stat()
    return _code_digest_cached(path, st.st_mtime_ns, st.st_size)


def _file_digest(path: Path) -> str:
    st = path.stat()
    return _file_digest_cached(path, st.st_mtime_ns, st.st_size)


def _hash(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# --- the tasks of each stage ---------------------------------------------------------------


class Plan:
    """The tasks of one config's stages, each stage's worked out once (eval's keys hold those
    of the training tasks, which hold demos' and offline's)."""

    def __init__(self, config: Config):
        self.config = config
        self._tasks: dict[str, list[Task]] = {}
        self._scenarios: dict[str, tuple[int, dict[str, str]]] = {}
        self._trained: Plan | None = None
        self._continued: Plan | None = None

    def tasks(self, stage: str) -> list[Task]:
        if stage not in self._tasks:
            self._tasks[stage] = getattr(self, f"_{stage}")()
        return self._tasks[stage]

    def stage_key(self, stage: str) -> str:
        return combined_key(self.tasks(stage))

    def training_task(self, method: str, n_objects: int, k: int) -> Task:
        """The task that trains `method`'s model for `n_objects` objects in training run
        `k`, in the run that trains the models this one plays (its own, or `models_of`'s)."""
        if self._trained is None:
            models_of = self.config.run.models_of
            self._trained = Plan(load_config(models_of)) if models_of else self
        m = methods.get(method)
        name = f"{m.plays or method}-{k:03d}-{methods.difficulty(n_objects)}"
        stage = m.trained_by
        found = [t for t in self._trained.tasks(stage) if t.name == name]
        if not found:
            raise InputError(
                f"{self.config.path}: [eval] methods = {method!r}, which "
                f"{self._trained.config.path} does not train ({stage} stage: "
                f"see its [baselines] methods)"
            )
        return found[0]

    # -- inputs

    def _scenario(self, name: str) -> tuple[int, dict[str, str]]:
        """A scenario's object count and its files as an input."""
        if name not in self._scenarios:
            s = scenario.find_scenario(self.config.run.scenarios_dir, name)
            self._scenarios[name] = len(s.objects), scenario_input(s)
        return self._scenarios[name]

    def _played(self, names) -> dict[str, str]:
        return {k: v for n in names for k, v in self._scenario(n)[1].items()}

    def _seed(self) -> dict[str, str]:
        return config_input(self.config, "run", ("seed",))

    def _protocol(self) -> dict[str, str]:
        """What every learner's training reads alike: the run seed, the protocol, the world's
        sensor and the training scenarios."""
        c = self.config
        return {
            **self._seed(),
            **config_input(c, "protocol"),
            **config_input(c, "sensor"),
            **self._played(c.protocol.scenarios),
        }

    def _counts(self) -> list[int]:
        """The object counts of the training scenarios, the larger first (its runs are
        longer: the last tasks, which may leave a worker idle, are short ones)."""
        c = self.config
        counts = {self._scenario(n)[0] for n in c.protocol.scenarios}
        roads = {
            scenario.find_scenario(c.run.scenarios_dir, n).two_way for n in c.protocol.scenarios
        }
        if len(roads) > 1:  # a learner's view has a part for the oncoming traffic on one only
            raise InputError(
                f"{c.path}: [protocol] scenarios mixes one-way and two-way roads: expected one "
                "kind (train each kind in a run of its own)"
            )
        return sorted(counts, reverse=True)

    def _training(self, method: str, n_objects: int, k: int, inputs: dict) -> Task:
        m = methods.get(method)
        path = m.model_path(self.config, n_objects, k)
        return Task(
            m.trained_by,
            f"{method}-{k:03d}-{methods.difficulty(n_objects)}",
            inputs,
            (str(path.relative_to(self.config.models_dir)),),
            {"method": method, "n_objects": n_objects, "k": k},
        )

    # -- the stages

    def _demos(self) -> list[Task]:
        c = self.config
        inputs = {
            **self._seed(),
            **config_input(c, "sensor"),
            **config_input(c, "demos"),
            **self._played(c.demos.scenarios),
            **code_input("aif_sumo.stages.demos"),
        }
        return [Task("demos", "demos", inputs)]

    def _offline(self) -> list[Task]:
        c = self.config
        inputs = {
            **self._seed(),
            **config_input(c, "sensor"),
            **config_input(c, "offline"),
            **self._played(c.demos.scenarios),
            **task_input(self.tasks("demos")[0]),
            **code_input("aif_sumo.stages.offline"),
        }
        return [Task("offline", "offline", inputs)]

    def _online(self) -> list[Task]:
        c = self.config
        inputs = {
            **self._protocol(),
            **config_input(c, "online"),
            **code_input("aif_sumo.stages.online", *methods.get("afp").code),
        }
        return [
            self._training("afp", n, k, {**inputs, **self._start("afp", n, k)})
            for n in self._counts()
            for k in range(c.run.training_seeds)
        ]

    def _start(self, method: str, n_objects: int, k: int) -> dict[str, str]:
        """What a learner's training run starts from, as an input: the offline model (AFP's),
        or the trained run's task of the same learner, object count and run that this run
        learns on from (`[run] continue_from`); nothing for a fresh baseline."""
        source = self.config.continued
        if source is not None:
            if self._continued is None:
                self._continued = Plan(source)
            try:
                task = self._continued.training_task(method, n_objects, k)
            except InputError:
                raise InputError(
                    f"{self.config.path}: [run] continue_from = {source.path!r} "
                    f"does not train {method} with {n_objects} object(s): "
                    "nothing to learn on from"
                ) from None
            return {f"continues {source.path}: {task.stage}/{task.name}": task.key}
        return task_input(self.tasks("offline")[0]) if method == "afp" else {}

    def _baselines(self) -> list[Task]:
        c = self.config
        chosen = [methods.get(m, f"{c.path}: [baselines] methods") for m in c.baselines.methods]
        out = []
        for in_sumo in (True, False):  # the runs in SUMO first, the quick fits last
            for n in self._counts() if in_sumo else sorted(self._counts()):
                for m in (m for m in chosen if m.in_sumo == in_sumo):
                    own = c.for_method(m.name)
                    inputs = {
                        **self._protocol(),
                        **config_input(own, "baselines", m.settings, f"baselines.{m.name}"),
                        **code_input("aif_sumo.stages.baselines", *m.code),
                        **({} if m.in_sumo else task_input(self.tasks("demos")[0])),
                    }
                    out += [
                        self._training(m.name, n, k, {**inputs, **self._start(m.name, n, k)})
                        for k in range(c.run.training_seeds)
                    ]
        return out

    def _eval(self) -> list[Task]:
        c = self.config
        shared = {
            **self._seed(),
            **config_input(c, "sensor"),
            **config_input(c, "protocol"),
            **config_input(c, "eval", ("sensor_R_m2", "sensor_drop", "split")),
        }
        trained_seeds = tuple(episode_seeds(c.eval.split, c.eval.episodes))
        untrained_seeds = tuple(
            episode_seeds(c.eval.split, c.eval.untrained_episodes or c.eval.episodes)
        )
        out = []
        for name in c.eval.methods:
            m = methods.get(name, f"{c.path}: [eval] methods")
            seeds = trained_seeds if m.trained else untrained_seeds
            afp = (m.plays or name) == "afp"
            own = config_input(c, "eval", FROZEN_AFP_KEYS) if afp else {}
            code = code_input("aif_sumo.stages.evaluate", *m.code)
            for k in m.training_seeds(c):
                for s in c.eval.scenarios:
                    n_objects, played = self._scenario(s)
                    model = task_input(self.training_task(name, n_objects, k)) if m.trained else {}
                    run = "-" if k is None else f"{k:03d}"
                    out.append(
                        Task(
                            "eval",
                            f"{name}-{run}-{s}",
                            {**shared, **own, **code, **model, **played},
                            params={
                                "method": name,
                                "k": k,
                                "scenario": s,
                                "seeds": seeds,
                                "n_objects": n_objects,
                            },
                        )
                    )
        return out

    def _adapt(self) -> list[Task]:
        """Per learner and training run of the run continued from: its models played as they
        are on the rows it was tested on (before any adaptation), and per held-out family an
        adaptation from them and one from scratch, the longest (AFP's) first."""
        c, a = self.config, self.config.adapt
        if not a.families:  # not an adaptation run
            return []
        source = c.continued
        if source is None:
            raise InputError(
                f"{c.path}: [adapt] families is set but [run] continue_from is "
                "not: expected the config of the run whose models adapt"
            )
        rows = {}  # the rows of the run continued from, by object count
        for name in source.eval.scenarios:
            s = scenario.find_scenario(source.run.scenarios_dir, name)
            rows.setdefault(len(s.objects), {})[name] = scenario_input(s)
        if self._continued is None:
            self._continued = Plan(source)
        # the protocol's scenarios are those the models trained on: each adaptation plays its
        # family alone, the protocol's attempts per start position
        shared = {
            **self._seed(),
            **config_input(c, "sensor"),
            **config_input(c, "protocol", ("attempts", "speed_step_mps", "lateral_mps")),
            **config_input(c, "adapt", ("checkpoints", "episodes", "split")),
        }
        forgetting = config_input(c, "adapt", ("forgetting_episodes",))
        out = []
        for name in a.methods:
            m = methods.get(name, f"{c.path}: [adapt] methods")
            if not _adapts(m):
                able = [n for n, x in methods.METHODS.items() if _adapts(x)]
                raise InputError(
                    f"{c.path}: [adapt] methods = {name!r}, which does not learn "
                    f"on in the training loop: expected some of {', '.join(able)}"
                )
            own = (
                config_input(c, "online")
                if m.trained_by == "online"
                else config_input(c.for_method(name), "baselines", m.settings, f"baselines.{name}")
            )
            code = {**own, **code_input("aif_sumo.stages.adapt", *m.code)}
            for k in range(c.run.training_seeds):
                for n_objects, played in sorted(rows.items()):  # before: the models as they are
                    inputs = {
                        **shared,
                        **forgetting,
                        **code,
                        **self._start(name, n_objects, k),
                        **_merged(played),
                    }
                    out.append(
                        Task(
                            "adapt",
                            f"{name}-trained-{k:03d}-{methods.difficulty(n_objects)}",
                            inputs,
                            params={
                                "method": name,
                                "k": k,
                                "start": "trained",
                                "family": "",
                                "n_objects": n_objects,
                            },
                        )
                    )
                for family in a.families:
                    n_objects, played = self._scenario(family)
                    if n_objects not in rows:
                        raise InputError(
                            f"{c.path}: [adapt] families = {family!r} has "
                            f"{n_objects} object(s): {source.path} tests no row "
                            "with that many, so nothing was trained for it"
                        )
                    mine = {**shared, **code, **played}
                    trained = self._start(name, n_objects, k)
                    after = _merged(rows[n_objects])
                    scratch = (
                        task_input(self._continued.tasks("offline")[0])
                        if m.trained_by == "online"
                        else {}
                    )
                    for start, inputs in (
                        ("adapted", {**mine, **forgetting, **trained, **after}),
                        ("scratch", {**mine, **scratch}),
                    ):
                        out.append(
                            Task(
                                "adapt",
                                f"{name}-{start}-{k:03d}-{family}",
                                inputs,
                                params={
                                    "method": name,
                                    "k": k,
                                    "start": start,
                                    "family": family,
                                    "n_objects": n_objects,
                                },
                            )
                        )
        return out

    def _report(self) -> list[Task]:
        c = self.config
        if c.adapt.families:  # an adaptation run's report is of its adaptations
            reads = ["adapt"]
        elif not trains(c):
            reads = ["eval"]
        else:
            reads = ["demos", "offline", "online", "baselines", "eval"]
        # the report prints the whole config
        inputs = {"config": _hash(c.to_toml()), **code_input("aif_sumo.stages.report")}
        for stage in reads:
            inputs[f"stage {stage}"] = self.stage_key(stage)
        return [Task("report", "report", inputs)]
