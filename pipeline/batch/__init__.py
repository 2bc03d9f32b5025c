"""Many runs of any kind: sweeps, where they execute (the crash-tolerant local pool,
Dask), the outputs Dask workers return, and the sweep's results store. Nothing here asks
what a run is: every point goes through :func:`dde.run.job.run_one`."""
