"""Monte Carlo campaigns: dispersions declared in the scenario, reproducible runs, audited
parameters, a local process pool or a Dask cluster, and a statistical report
(docs/montecarlo.md)."""
