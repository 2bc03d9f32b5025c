"""``make bench``: dde against plain numpy/scipy right-hand sides, sweep throughput."""
