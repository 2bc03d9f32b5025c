"""``python -m dde.bench``: the integration and cold-run benchmarks."""

from dde.bench.main import main

if __name__ == "__main__":
    raise SystemExit(main())
