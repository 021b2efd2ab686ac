# The only set-up a fresh machine with Python 3.11 needs: `make demo` or `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test lint clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# drake-sdre kernels compiles the controller's numba kernels once (cached on disk), so
# that the first run computes on them (docs/method.md §12).
$(VENV)/.installed: $(BIN)/activate pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/drake-sdre kernels
	touch $@

# The main job: the source's regulation scenario (30 trials), its plots and its Meshcat
# animation (animation.html), written to results/regulation.
demo: $(VENV)/.installed
	$(BIN)/drake-sdre run regulation --out results/regulation --html

# pytest exits 5 when it collects no tests; like any non-zero exit it fails the target.
# The tests paced to the wall clock (the wire's two processes) run first, alone on the
# machine; then the rest, two at a time (pytest-xdist).
test: $(VENV)/.installed
	$(BIN)/ruff check drake_sdre tests
	$(BIN)/python -m pytest -m realtime --durations=10
	$(BIN)/python -m pytest -n 2 -m "not realtime" --durations=30

clean:
	rm -rf $(VENV) build *.egg-info results
