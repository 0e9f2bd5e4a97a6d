"""Monte Carlo throughput and parallel efficiency.

Run: .venv/bin/python benchmarks/bench_montecarlo.py [--runs 4] [--hours 3] [--repeats 3]

Prints (1) the machine's own ceiling: wall time of one bare `mj_step` loop of the Prox-1 model
alone vs two of them side by side in two processes (ideal: equal); (2) the same for a plain
Python loop reading a working set of `--working-set-mb` (default 8 MB, beyond one core's L2),
the ceiling for code whose data and code do not stay in a core's own caches; (3) runs per minute
of `scenarios/mc_detumble_v1.toml` (coarse detumble, flight software in the loop, no telemetry)
with 1 and 2 local workers, and the parallel efficiency (2-worker speed-up / 2) against both
ceilings. Each figure is the median of `--repeats` rounds (the machine is shared).
"""

import argparse
import multiprocessing as mp
import statistics
import time
from pathlib import Path

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "mc_detumble_v1.toml"


def _bare_loop(n_steps: int) -> float:
    import mujoco

    from bench.sim.plant import GravityConfig, Plant

    plant = Plant(gravity=GravityConfig())
    plant.reset_keyframe()
    mujoco.set_mjcb_passive(None)
    t0 = time.perf_counter()
    mujoco.mj_step(plant.model, plant.data, nstep=n_steps)
    return time.perf_counter() - t0


def _python_loop(working_set_mb: float) -> float:
    """Random reads over a list of ints of about `working_set_mb` (a Python int and its list
    slot take ~36 bytes): a pure-interpreter load whose data outgrow a core's L2."""
    import random

    n = int(working_set_mb * 1e6 / 36)
    data = list(range(n))
    rng = random.Random(1)
    order = [rng.randrange(n) for _ in range(1 << 16)]
    t0 = time.perf_counter()
    total = 0
    for _ in range(400):  # ~2 s
        for i in order:
            total += data[i] & 1
    return time.perf_counter() - t0


def _after(barrier, work, arg) -> float:
    barrier.wait()  # both processes start their timed loops together
    return work(arg)


def ceiling(work, arg) -> tuple[float, float]:
    """Wall of `work(arg)` alone and the slower of two side by side (started together), each
    in a fresh process."""
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        with ctx.Pool(1) as pool:
            one = pool.apply(_after, (manager.Barrier(1), work, arg))
        barrier = manager.Barrier(2)
        with ctx.Pool(2) as pool:
            two = max(pool.starmap(_after, [(barrier, work, arg)] * 2))
    return one, two


def campaign(runs: int, workers: int, duration_s: float) -> float:
    from bench.montecarlo.runner import run_campaign

    t0 = time.perf_counter()
    records, _ = run_campaign(str(SCENARIO), runs, 0, workers=workers, duration_s=duration_s)
    wall = time.perf_counter() - t0
    bad = [r for r in records if r.status == "error"]
    if bad:
        raise SystemExit(f"run {bad[0].index} raised: {bad[0].error}")
    return wall


def medians(measure, repeats: int) -> tuple[float, float]:
    """Median of each of the two walls `measure()` returns, over `repeats` rounds (alone and
    side by side alternate, so both see the same machine)."""
    rounds = [measure() for _ in range(repeats)]
    return tuple(statistics.median(x) for x in zip(*rounds, strict=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="runs per campaign (even)")
    parser.add_argument("--hours", type=float, default=3.0, help="simulated hours per run")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of each measurement")
    parser.add_argument("--working-set-mb", type=float, default=8.0,
                        help="working set of the plain Python ceiling loop")
    args = parser.parse_args()
    one, two = medians(lambda: ceiling(_bare_loop, 200_000), args.repeats)
    ceiling_eff = one / two
    print(f"bare mj_step, 200,000 steps: 1 process {one:.2f} s, 2 side by side {two:.2f} s "
          f"-> machine ceiling {ceiling_eff:.1%} parallel efficiency")
    p_one, p_two = medians(lambda: ceiling(_python_loop, args.working_set_mb), args.repeats)
    python_eff = p_one / p_two
    print(f"Python loop over {args.working_set_mb:g} MB: 1 process {p_one:.2f} s, 2 side by side "
          f"{p_two:.2f} s -> {python_eff:.1%}")
    duration = args.hours * 3600.0
    w1, w2 = medians(lambda: (campaign(args.runs, 1, duration), campaign(args.runs, 2, duration)),
                     args.repeats)
    eff = w1 / w2 / 2.0
    print(f"{args.runs} runs of {args.hours:g} h ({SCENARIO.name}), medians of {args.repeats}: "
          f"1 worker {w1:.1f} s ({60 * args.runs / w1:.1f} runs/min), 2 workers {w2:.1f} s "
          f"({60 * args.runs / w2:.1f} runs/min)")
    print(f"parallel efficiency {eff:.1%}; against the machine's ceiling {eff / ceiling_eff:.1%} "
          f"(against the Python loop's {eff / python_eff:.1%})")


if __name__ == "__main__":
    main()
