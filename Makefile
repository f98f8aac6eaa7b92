# One command to set up and run an episode, one to set up and run the tests.
#   make run    -> sets up .venv and runs `runtime run robot.yaml` on the sim
#   make test   -> sets up .venv and runs the test suite
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run test bench emulators clean checkpoint

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	PYTHON=$(PYTHON) bash scripts/setup.sh
	touch $(STAMP)

run: setup
	$(BIN)/runtime run robot.yaml

# Two worker processes, each running whole test modules (the module- and session-wide fixtures stay shared).
test: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadfile tests

# The learned policy from scratch: objects -> disassembly pairs -> collected episodes -> both networks -> models/weights.
# The defaults are the recipe of the shipped checkpoint (README, "The shipped checkpoint").
# make checkpoint COLLECT=14000 COLLECT_ARGS='--ray auto' DEVICE=cuda: the paper's scale on a cluster (README).
COLLECT          ?= 126
SHAPE_STEPS      ?= 1500
AFFORDANCE_STEPS ?= 1000
DEVICE           ?= cpu
CKPT             ?= runs/checkpoint
checkpoint: setup
	$(BIN)/runtime build-pairs --out $(CKPT)/data/pairs.npz --instances 8
	$(BIN)/runtime collect robot.yaml --episodes $(COLLECT) --out $(CKPT)/data/episodes $(COLLECT_ARGS)
	$(BIN)/runtime train disassembly --data $(CKPT)/data/pairs.npz --out $(CKPT) --steps $(SHAPE_STEPS) \
		--threads 1 --device $(DEVICE)
	$(BIN)/runtime train affordance --data $(CKPT)/data/episodes --out $(CKPT) --steps $(AFFORDANCE_STEPS) \
		--device $(DEVICE)
	$(BIN)/runtime ship-checkpoint --from $(CKPT) --to models/weights

emulators: setup   # the FCI emulators' own venvs (.cache/emulators/); the tests build them on first use too
	$(BIN)/python -m tests.hw.franka.emulators

bench: setup
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) runs .cache
