"""Running a campaign: one function per run (picklable, for a process pool or Dask workers),
and the loop that farms the runs out and collects results as they finish."""

import os
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context


@dataclass
class RunRecord:
    """One run's outcome: status passed / failed / error, its checks and its audit."""

    index: int
    seed: int | None = None
    status: str = "error"
    error: str | None = None
    traceback: str | None = None
    wall_s: float = 0.0
    sim_s: float = 0.0
    sampled: dict = field(default_factory=dict)
    applied: dict = field(default_factory=dict)
    audit_mismatch: list = field(default_factory=list)
    checks: list = field(default_factory=list)  # dicts: requirement, metric, value, ...


def run_case(path: str, campaign_seed: int, index: int, overrides: tuple[str, ...] = (),
             duration_s: float | None = None) -> RunRecord:
    """Fly run `index` of the campaign headless (no telemetry); never raises."""
    from bench.montecarlo.audit import audit, mismatches
    from bench.montecarlo.dispersions import run_scenario, run_spec
    from bench.scenario.loader import load_scenario
    from bench.sim.build import inertia_matrix
    from bench.sim.loop import Simulation

    rec = RunRecord(index=index)
    t0 = time.perf_counter()
    try:
        base = load_scenario(path, list(overrides), duration_s)
        spec = run_spec(path, base, campaign_seed, index, list(overrides))
        rec.seed, rec.sampled = spec.seed, spec.sampled  # kept if the drawn values are refused
        s = run_scenario(path, spec, list(overrides), duration_s)
        sim = Simulation(s, path, fsw_inertia_kgm2=inertia_matrix(spec.design_inertia_kgm2))
        rec.applied = audit(sim, spec.sampled)
        rec.audit_mismatch = mismatches(spec.sampled, rec.applied)
        result = sim.run()
        rec.sim_s = result.sim_s
        rec.checks = [{"requirement": c.requirement, "metric": c.metric, "value": c.value,
                       "threshold": c.threshold, "unit": c.unit, "comparator": c.comparator,
                       "margin": c.margin, "status": c.status} for c in result.checks]
        rec.status = "passed" if result.status == "passed" else \
            "failed" if result.status == "failed" else "error"
        if result.status == "aborted":
            rec.error = result.abort_reason
    except Exception as exc:  # recorded as a failed run; the campaign goes on
        rec.status = "error"
        rec.error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        rec.traceback = traceback.format_exc(limit=6)
    rec.wall_s = time.perf_counter() - t0
    return rec


def run_campaign(path: str, n_runs: int, campaign_seed: int, *, workers: int | None = None,
                 dask_address: str | None = None, overrides: tuple[str, ...] = (),
                 duration_s: float | None = None,
                 on_result: Callable[[RunRecord], None] | None = None
                 ) -> tuple[list[RunRecord], bool]:
    """Run indices 0..n_runs-1; return (records sorted by index, interrupted).

    Local: a process pool of `workers` (default: the cores) started with ``spawn``. With
    `dask_address` (``tcp://host:port``), the same function runs on a Dask cluster. Ctrl-C
    cancels what has not started and keeps the finished runs.
    """
    records: list[RunRecord] = []
    args = [(path, campaign_seed, i, tuple(overrides), duration_s) for i in range(n_runs)]
    interrupted = False

    def collect(rec):
        records.append(rec)
        if on_result is not None:
            on_result(rec)

    def failed(fut, index, exc):
        return RunRecord(index=index, status="error",
                         error=f"worker failed: {type(exc).__name__}: {exc}".splitlines()[0])

    if dask_address is not None:
        from distributed import Client
        from distributed import as_completed as dask_completed

        client = Client(dask_address, timeout="10s")
        futures = [client.submit(run_case, *a, pure=False) for a in args]
        index_of = {f.key: a[2] for f, a in zip(futures, args, strict=True)}
        try:
            for fut in dask_completed(futures):
                try:
                    collect(fut.result())
                except Exception as exc:  # a lost worker: that run failed, the rest go on
                    collect(failed(fut, index_of[fut.key], exc))
        except KeyboardInterrupt:
            interrupted = True
            client.cancel(futures)
        finally:
            client.close()
    else:
        workers = workers or os.cpu_count() or 1
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
        futures = [pool.submit(run_case, *a) for a in args]
        index_of = {id(f): a[2] for f, a in zip(futures, args, strict=True)}
        try:
            for fut in as_completed(futures):
                try:
                    collect(fut.result())
                except Exception as exc:  # e.g. a worker killed (BrokenProcessPool)
                    collect(failed(fut, index_of[id(fut)], exc))
        except KeyboardInterrupt:
            interrupted = True
        finally:
            pool.shutdown(wait=not interrupted, cancel_futures=True)
    return sorted(records, key=lambda r: r.index), interrupted
