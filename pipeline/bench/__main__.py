"""``python -m pipeline.bench``: the integration and cold-run benchmarks."""

from pipeline.bench.main import main

if __name__ == "__main__":
    raise SystemExit(main())
