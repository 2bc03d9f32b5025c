# dde — make targets. Every target creates .venv and installs the project first.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
QUICK   ?=
JOBS    ?= 2
# pytest-xdist workers of `make test` (2: the 2-core CI machine; 0: serial, in-process)
TEST_JOBS ?= 2
export MPLCONFIGDIR := $(CURDIR)/.mplconfig
export MPLBACKEND := Agg

.PHONY: install test lint bench reproduce reproduce-thesis montecarlo clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	-$(BIN)/rerun analytics disable >/dev/null 2>&1
	@mkdir -p $(MPLCONFIGDIR)
	@touch $(STAMP)

install: $(STAMP)

# the suite on TEST_JOBS pytest-xdist workers: single tests are dealt out one by one,
# an xdist_group (a module whose fixture installs a package, the tests that start
# process pools or clusters) stays on one worker (docs/testing.md)
test: $(STAMP)
	$(BIN)/ruff check pipeline tests
	$(BIN)/pytest -p no:cacheprovider -n $(TEST_JOBS) --dist loadgroup tests

lint: $(STAMP)
	$(BIN)/ruff check pipeline tests

bench: $(STAMP)
	$(BIN)/python -m dde.bench
	$(BIN)/python -m dde.bench.sweep
	$(BIN)/python -m dde.bench.experiments
	$(BIN)/python -m dde.bench.optimize
	$(BIN)/python -m dde.bench.models
	$(BIN)/python -m dde.bench.long
	$(BIN)/python -m dde.bench.runs

reproduce: $(STAMP)
	$(BIN)/dde reproduce --jobs $(JOBS) $(if $(QUICK),--quick,)

# the thesis' own figures and tables only, without the ext-* studies beyond it
reproduce-thesis: $(STAMP)
	$(BIN)/dde reproduce --jobs $(JOBS) --thesis-only $(if $(QUICK),--quick,)

# the full Monte-Carlo study of issue 19 (docs/extensions.md): 300 closed-loop + 300
# open-loop runs, about an hour of CPU; afterwards reproduce draws table ext-montecarlo
# and fig-ext-montecarlo from it instead of from the 3 x 3 reproduce sweeps
montecarlo: $(STAMP)
	$(BIN)/dde sweep experiments/sweeps/full/ext-montecarlo-lqr.yaml --jobs $(JOBS)
	$(BIN)/dde sweep experiments/sweeps/full/ext-montecarlo-open.yaml --jobs $(JOBS)
	$(BIN)/dde reproduce --jobs $(JOBS)

clean:
	rm -rf results/*/ results/figures results/tables results/REPRODUCTION.md .mplconfig
	find . -name __pycache__ -prune -exec rm -rf {} +
