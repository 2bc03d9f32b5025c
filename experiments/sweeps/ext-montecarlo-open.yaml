# Beyond the thesis (issue 19 part 3, docs/extensions.md "Monte Carlo"): the closed-loop
# Monte-Carlo study as make reproduce runs it: the distribution, seed and fields of the
# full study full/ext-montecarlo-open.yaml (100 problems x 3 fields; its comments give
# every assumption), with 3 draws instead of 100 (same distribution and seed; not the
# full study's first 3 problems: the generator fills the draws column by column) x the
# same 3 fields = 9 runs.
# The full study costs ~300 runs x 1 min CPU: too long for make reproduce on 2 cores.
# Figure/table: fig-ext-montecarlo, ext-montecarlo (pipeline/figures/ext_montecarlo.py).
#
#   dde sweep experiments/sweeps/ext-montecarlo-open.yaml    # -> results/ext-montecarlo-open/
name: ext-montecarlo-open-point
extends: full/ext-montecarlo-open.yaml
sweep:
  name: ext-montecarlo-open
  count: 3
