# The two quick-start commands are `make dry-run` and `make test`; everything else is a helper.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install test check lint types imports pytest dry-run bench mutation clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# PyTorch for the [dqn] extra (training a Deep Q-learning network; its tests skip without it).
# torch==2.13.0 is the CPU build this machine kind keeps on disk (pip takes it from there; PyPI's
# default Linux torch is a ~3 GB CUDA build). Elsewhere set TORCH to a CPU wheel or index;
# `make install TORCH=` leaves PyTorch out.
TORCH ?= torch==2.13.0

# A failed PyTorch install is reported and the rest goes on: only DQN training needs it.
$(STAMP): $(BIN)/python pyproject.toml
	$(if $(TORCH),$(BIN)/python -m pip install --quiet '$(TORCH)' || echo "make install: PyTorch ($(TORCH)) not installed; the DQN training tests will skip")
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

lint: install
	$(BIN)/ruff check spacetime gcs sitl tests bench
	$(BIN)/ruff format --check spacetime gcs sitl tests bench

types: install
	$(BIN)/mypy

# The layer contracts of pyproject.toml ([tool.importlinter]; docs/architecture.md).
imports: install
	$(BIN)/lint-imports

check: lint types imports

pytest: install
	MAVLINK20=1 $(BIN)/python -m pytest

test: check pytest

dry-run: install
	MAVLINK20=1 $(BIN)/gcs dry-run mission_configs/missions/indoor-px4.yaml --speed 4

bench: install
	@for b in bench/bench_*.py; do echo "== $$b"; MAVLINK20=1 $(BIN)/python $$b || exit 1; done

# Slow (minutes per module on two cores), so not part of `make test`; MODULES=safety rules ... picks some.
mutation: install
	MAVLINK20=1 nice -n 5 $(BIN)/python tests/mutation/run.py $(MODULES)

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
