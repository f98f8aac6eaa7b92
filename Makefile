# One command to set up and run an episode, one to set up and run the tests.
#   make run    -> sets up .venv and runs `runtime run robot.yaml` on the sim
#   make test   -> sets up .venv and runs the test suite
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run test bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	PYTHON=$(PYTHON) bash scripts/setup.sh
	touch $(STAMP)

run: setup
	$(BIN)/runtime run robot.yaml

test: setup
	$(BIN)/python -m pytest -q tests

bench: setup
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) runs .cache
