# Set-up and pipeline stages. `make run` and `make test` are all a fresh machine needs.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CONFIG ?= pipelines/paper.toml
STAMP  := $(VENV)/.installed
RL     := $(VENV)/.installed-rl
RAY    := $(VENV)/.installed-ray

GENERALIZE := pipelines/generalize.toml
VALIDATE   := pipelines/validate.toml
VALIDATE_SENSING := pipelines/validate_sensing.toml
ADAPT      := pipelines/adapt.toml
ONCOMING   := pipelines/oncoming.toml
ONCOMING_VALIDATE := pipelines/oncoming_validate.toml
ONCOMING_HELD_OUT := pipelines/oncoming_held_out.toml
ONCOMING_ADAPT := pipelines/oncoming_adapt.toml

.PHONY: run test test-all bench lint networks demos offline online baselines eval report \
	generalize validate adapt oncoming oncoming-adapt docs status clean

# The virtual environment is rebuilt whenever pyproject.toml changes.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $@

# The protocol's DQN and PPO baselines need the rl extra (torch); the fast tests do not.
$(RL): $(STAMP)
	$(BIN)/pip install --quiet -e '.[dev,rl]'
	touch $@

# The slow tests need both extras: they train DQN and PPO (rl) and run the stages on Ray,
# locally and on a two-node cluster (ray).
$(RAY): $(RL)
	$(BIN)/pip install --quiet -e '.[dev,rl,ray]'
	touch $@

# The whole protocol, stage by stage; the report prints Table 1 at the end.
run: $(RL)
	$(BIN)/aif-sumo demos --config $(CONFIG)
	$(BIN)/aif-sumo offline --config $(CONFIG)
	$(BIN)/aif-sumo online --config $(CONFIG)
	$(BIN)/aif-sumo baselines --config $(CONFIG)
	$(BIN)/aif-sumo eval --config $(CONFIG)
	$(BIN)/aif-sumo report --config $(CONFIG)
	$(MAKE) generalize

# The models `make run` trained, as they are, on the held-out suite (sumo_scenarios/held_out).
generalize: $(RL)
	$(BIN)/aif-sumo eval --config $(GENERALIZE)
	$(BIN)/aif-sumo report --config $(GENERALIZE)

# The models `make run` trained, each training run learning on, separately, on held-out
# families, beside learners from scratch: how fast they adapt and what they forget.
adapt: $(RL)
	$(BIN)/aif-sumo adapt --config $(ADAPT)
	$(BIN)/aif-sumo report --config $(ADAPT)

# The oncoming tier (sumo_scenarios/oncoming): every learner trained on it, then its
# validation table, where the tier and the rule were set, then the test seeds' report, then
# its held-out variants'.
oncoming: $(RL)
	$(BIN)/aif-sumo demos --config $(ONCOMING)
	$(BIN)/aif-sumo offline --config $(ONCOMING)
	$(BIN)/aif-sumo online --config $(ONCOMING)
	$(BIN)/aif-sumo baselines --config $(ONCOMING)
	$(BIN)/aif-sumo eval --config $(ONCOMING_VALIDATE)
	$(BIN)/aif-sumo report --config $(ONCOMING_VALIDATE)
	$(BIN)/aif-sumo eval --config $(ONCOMING)
	$(BIN)/aif-sumo report --config $(ONCOMING)
	$(BIN)/aif-sumo eval --config $(ONCOMING_HELD_OUT)
	$(BIN)/aif-sumo report --config $(ONCOMING_HELD_OUT)

# The models `make run` trained learning on, each training run separately, against oncoming
# traffic behind the truck, beside AFP from their offline model: what carries over.
oncoming-adapt: $(RL)
	$(BIN)/aif-sumo adapt --config $(ONCOMING_ADAPT)
	$(BIN)/aif-sumo report --config $(ONCOMING_ADAPT)

# README's and docs/'s results tables, written from results/, and docs/configuration.md from
# the config's fields (`make test` fails when a committed page disagrees with them).
docs: $(STAMP)
	$(BIN)/python -m aif_sumo.docs

# The code's validation table before any test row is made: AFP trained where it is out of
# date (into the paper run, which `make run` then finds up to date), played on validation seeds,
# with the training sensor and with a worse one.
validate: $(STAMP)
	$(BIN)/aif-sumo demos --config $(CONFIG)
	$(BIN)/aif-sumo offline --config $(CONFIG)
	$(BIN)/aif-sumo online --config $(CONFIG)
	$(BIN)/aif-sumo eval --config $(VALIDATE)
	$(BIN)/aif-sumo report --config $(VALIDATE)
	$(BIN)/aif-sumo eval --config $(VALIDATE_SENSING)
	$(BIN)/aif-sumo report --config $(VALIDATE_SENSING)

# What `make run` would run, task by task, and why (it runs nothing).
status: $(STAMP)
	$(BIN)/aif-sumo status --config $(CONFIG)
	$(BIN)/aif-sumo status --config $(GENERALIZE)

test: $(STAMP)
	$(BIN)/ruff check aif_sumo tests bench
	$(BIN)/ruff format --check aif_sumo tests bench
	$(BIN)/python -m pytest -q --durations=15

# Every test: `make test`, then the slow ones (pyproject's default deselects them) with the
# extras they need. CI runs this.
test-all: test $(RAY)
	$(BIN)/python -m pytest -q -m slow --durations=20

bench: $(STAMP)  # with the Ray extra, for the cluster run
	$(BIN)/pip install --quiet -e '.[dev,ray]'
	$(BIN)/python -m bench

lint: $(STAMP)
	$(BIN)/ruff check aif_sumo tests bench
	$(BIN)/ruff format --check aif_sumo tests bench

# Rebuild the bundled and the held-out networks from their plain node and edge files.
networks: $(STAMP)
	cd sumo_scenarios/paper/networks && for c in *.netccfg; do ../../../$(BIN)/netconvert -c $$c; done
	cd sumo_scenarios/held_out/networks && for c in *.netccfg; do ../../../$(BIN)/netconvert -c $$c; done
	cd sumo_scenarios/oncoming/networks && for c in *.netccfg; do ../../../$(BIN)/netconvert -c $$c; done

demos offline online baselines eval report: $(RL)
	$(BIN)/aif-sumo $@ --config $(CONFIG)

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
