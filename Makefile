# Two commands on a fresh machine: `make demo` (set up + run the main job) and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.toolmacgyver-installed

# Single-threaded BLAS (threaded BLAS made small fits 13x slower on 2 cores); headless rendering.
export OPENBLAS_NUM_THREADS ?= 1
export MUJOCO_GL ?= egl

.PHONY: install demo test test-fast test-long lint format bench doctor clean-venv examples-images

$(STAMP): setup.cfg setup.py pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/toolmacgyver demo

doctor: $(STAMP)
	$(BIN)/toolmacgyver doctor

# pytest exits 5 when it collects nothing; that is not a failure of the code.
test: $(STAMP)
	@$(BIN)/python -m pytest -q $(PYTEST_ARGS); status=$$?; \
	if [ $$status -eq 5 ]; then echo "no tests collected"; status=0; fi; exit $$status

test-fast: PYTEST_ARGS = -m "not slow"
test-fast: test

# The builds of minutes that `make test` leaves out (pyproject's addopts); the sweeps measure them too.
test-long: PYTEST_ARGS = -m long
test-long: test

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

bench: $(STAMP)
	@for script in benchmarks/*.py; do echo "== $$script"; $(BIN)/python $$script --quick || exit 1; done

clean-venv:
	rm -rf $(VENV)

# Re-make the walkthrough's pictures from the scripts themselves (examples/README.md shows them).
examples-images: $(STAMP)
	@for script in examples/01_*.py examples/02_*.py examples/03_*.py examples/04_*.py; do \
		$(BIN)/python $$script || exit 1; done
	$(BIN)/python examples/05_build.py --max-attempts 2
	cp logs/examples/0*.png examples/images/
