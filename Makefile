# Two commands do all set-up on a fresh machine with Python 3.11 and pip:
#   make demo   create/reuse .venv, install the pinned dependencies, run the main job
#   make test   create/reuse .venv, install the pinned dependencies, run the whole test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test test-fast urdf models clean

$(STAMP): requirements.txt requirements-colcon.txt setup.py setup.cfg
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt -r requirements-colcon.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/hp launch --walk 4 --output walk_output

test: $(STAMP)
	$(BIN)/python -m pytest

test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow"

urdf: $(STAMP)
	$(BIN)/hp urdf

models: $(STAMP)
	$(BIN)/hp train leg_bending --dataset data/leg_bending
	$(BIN)/hp train leg_stretching
	$(BIN)/hp train inclination
	$(BIN)/hp train support_stretching

clean:
	rm -rf $(VENV) build install log *.egg-info .pytest_cache
