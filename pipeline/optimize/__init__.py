"""The optimization kind: ``dde optimize`` (and a spec with an ``optimize:`` section run
by any command) — the optimal-control problem on the model, its solve by collocation, the
replay by ``dde run`` and the correction by the replay (docs/optimize.md)."""
