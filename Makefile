# dde — make targets. Every target creates .venv and installs the project first.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
QUICK   ?=
JOBS    ?= 2
# vector copies of every figure beside its PNG: make reproduce FIGURES=svg (or pdf, svg,pdf)
FIGURES ?=
# pytest-xdist workers of `make test` (2: the 2-core CI machine; 0: serial, in-process)
TEST_JOBS ?= 2
export MPLCONFIGDIR := $(CURDIR)/.mplconfig
export MPLBACKEND := Agg

.PHONY: install test lint bench reproduce reproduce-thesis montecarlo docs clean

# the install prints where it is: pip's lines of what it collects and builds (about 2 min
# the first time on the 2-core machine, mostly downloading casadi, rerun-sdk and scipy)
$(STAMP): pyproject.toml
	@echo "[install 1/3] creating $(VENV) ($(PY) -m venv)"
	@$(PY) -m venv $(VENV)
	@echo "[install 2/3] installing dde and its dependencies into $(VENV) (about 2 min the first time) ..."
	@$(BIN)/pip install --quiet --upgrade pip
	@{ $(BIN)/pip install --progress-bar off -e '.[dev]' 2>&1; echo $$? > $(VENV)/.pip-exit; } \
		| grep --line-buffered -E '^(Collecting|Building|Installing|Successfully|ERROR|error:)' \
		| sed -u -e 's/^/  /' -e 's/ (from .*//' ; exit $$(cat $(VENV)/.pip-exit)
	-@$(BIN)/rerun analytics disable >/dev/null 2>&1
	@mkdir -p $(MPLCONFIGDIR)
	@touch $(STAMP)
	@echo "[install 3/3] done: $(BIN)/dde $$($(BIN)/dde --version | cut -d' ' -f2)"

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
	$(BIN)/dde reproduce --jobs $(JOBS) $(if $(QUICK),--quick,) $(if $(FIGURES),--figures $(FIGURES),)

# the thesis' own figures and tables only, without the ext-* studies beyond it
reproduce-thesis: $(STAMP)
	$(BIN)/dde reproduce --jobs $(JOBS) --thesis-only $(if $(QUICK),--quick,) $(if $(FIGURES),--figures $(FIGURES),)

# the API reference (docs/api.md's pages, generated from the docstrings by mkdocs and
# mkdocstrings) into site/: --strict, so a broken reference fails the build
docs: $(STAMP)
	$(BIN)/python -m mkdocs build --strict --site-dir site  # -m: griffe finds the package dde, not the dde script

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
