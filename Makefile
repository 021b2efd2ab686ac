# The only set-up a fresh machine with Python 3.11 needs: `make demo` or `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
# franka-sim, the Franka robot the tests drive through libfranka, in an environment of its
# own (it pins numpy 1.26 and mujoco < 3.3), as a robot is its own machine.
FRANKA_SIM := .venv-franka-sim

.PHONY: demo test docs lint clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# drake-sdre kernels compiles the controller's numba kernels once (cached on disk), so
# that the first run computes on them (docs/method.md §12).
$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/drake-sdre kernels
	touch $@

$(FRANKA_SIM)/.installed:
	$(PYTHON) -m venv $(FRANKA_SIM)
	$(FRANKA_SIM)/bin/python -m pip install --quiet --upgrade pip
	$(FRANKA_SIM)/bin/python -m pip install --quiet franka-sim==1.1.7
	touch $@

# The main job: the source's regulation scenario (30 trials), its plots and its Meshcat
# animation (animation.html), written to results/regulation.
demo: $(VENV)/.installed
	$(BIN)/drake-sdre run regulation --out results/regulation --html

# pytest exits 5 when it collects no tests; like any non-zero exit it fails the target.
# The tests paced to the wall clock (the wire's two processes) run first, alone on the
# machine; then the rest, two at a time (pytest-xdist).
test: $(VENV)/.installed $(FRANKA_SIM)/.installed
	$(BIN)/ruff check drake_sdre tests docs/conf.py
	$(BIN)/python -m pytest -m realtime --durations=10
	$(BIN)/python -m pytest -n 2 -m "not realtime" --durations=30

clean:
	rm -rf $(VENV) $(FRANKA_SIM) build *.egg-info results

# The documentation site (the guide, docs/method.md and the API reference of the public
# face, from the docstrings), offline into docs/_build/html; every warning is an error.
docs: $(VENV)/.installed
	rm -rf docs/_build docs/generated
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html
