"""Closed-loop speed: 3 h of each flight software in the loop, every sensor and disturbance of
the scenario on, records at the scenario's rate, telemetry at the default decimation.

Run: .venv/bin/python benchmarks/bench_closed_loop.py [--hours 3] [--repeats 3] [--stages]
                                                      [--profile]

Scenarios (issue 7 items 3 and 4): `fine_nadir_v1` (star tracker 5 Hz, MEKF, GPS navigation,
guidance, wheels, rods), `coarse_detumble_v1` (B-dot, rods, magnetometer), `coarse_pointing_v1`
(magnetometer MEKF, rod PD). Prints the median wall time and real-time factor of each and,
as a figure of the run against the host's speed at that moment, its wall time per simulated
second in bare `mj_step`s of the same model (`bench_plant.bare_run`, timed after each
repeat): the run's cost in the cheapest physics step the host can take, which moves far
less between hosts and hours than the real-time factor. With --stages where each run's
wall time goes (timers around the loop's stages, no profiler: one more run per scenario),
with --profile the top of a cProfile of the fine run. The machine is shared: quote medians.
"""

import argparse
import collections
import cProfile
import pstats
import statistics
import tempfile
import time
from pathlib import Path

from bench_plant import bare_run

from bench.scenario.loader import load_scenario
from bench.sim import actuation, loop
from bench.sim.loop import Simulation
from bench.telemetry.channels import CHANNELS
from bench.telemetry.mcap_log import McapLog

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NAMES = ("fine_nadir_v1", "coarse_detumble_v1", "coarse_pointing_v1")


def one_run(name: str, duration_s: float) -> float:
    path = SCENARIOS / f"{name}.toml"
    sim = Simulation(load_scenario(path, duration_s=duration_s), str(path))
    with tempfile.TemporaryDirectory() as d:
        log = McapLog(Path(d) / "telemetry.mcap", CHANNELS, {"scenario": name})
        t0 = time.perf_counter()
        sim.run(telemetry=log)
        wall = time.perf_counter() - t0
        log.close()
    return wall


STAGES = [(loop.Simulation, "_update_environment", "environment"),
          (loop.Simulation, "_sample_sensors", "sensors (with their telemetry)"),
          (loop.Simulation, "_sample_between", "sensors (with their telemetry)"),
          (loop.Simulation, "_write_sensor", "  of which sensor telemetry"),
          (loop.Simulation, "_run_fsw", "flight software"),
          (actuation.Actuation, "advance", "physics steps (compiled)"),
          (loop.Simulation, "_sample", "record samples"),
          (loop.Simulation, "_write_telemetry", "telemetry")]
LABELS = list(dict.fromkeys(label for _, _, label in STAGES))


def stage_split(name: str, duration_s: float) -> None:
    """One run with a timer around each stage (a few us of overhead per call); the sensors at
    the loop's stops and between them (`_sample_between`) count as one stage."""
    spent = collections.defaultdict(float)
    saved = [(cls, attr, getattr(cls, attr)) for cls, attr, _ in STAGES]

    def timed(f, label):
        def g(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - t0
        return g

    for (cls, attr, f), (_, _, label) in zip(saved, STAGES, strict=True):
        setattr(cls, attr, timed(f, label))
    try:
        wall = one_run(name, duration_s)
    finally:
        for cls, attr, f in saved:
            setattr(cls, attr, f)
    print(f"{name}: {wall:.2f} s wall, {wall / duration_s * 1e6:.0f} us per simulated second")
    rest = wall - sum(v for label, v in spent.items() if not label.startswith(" "))
    for label, v in [(label, spent[label]) for label in LABELS] + [
            ("rest (the loop itself)", rest)]:
        print(f"  {label:36s} {v / duration_s * 1e6:6.0f} us/s  {100 * v / wall:5.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--stages", action="store_true")
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    duration = a.hours * 3600.0
    print(f"{'scenario':20s} {'median wall':>12s} {'real time x':>12s} "
          f"{'bare steps/s':>13s}  repeats")
    bare_hours = 0.5  # 18,000 steps, ~0.15 s
    for name in NAMES:
        walls, step_s = [], []
        for _ in range(a.repeats):
            walls.append(one_run(name, duration))
            wall, steps = bare_run(bare_hours)
            step_s.append(wall / steps)
        med, step = statistics.median(walls), statistics.median(step_s)
        print(f"{name:20s} {med:10.1f} s {duration / med:12.0f} {med / duration / step:13.0f}  "
              + ", ".join(f"{w:.1f}" for w in walls)
              + f"  (bare mj_step {step * 1e6:.2f} us)")
    if a.stages:
        for name in NAMES:
            stage_split(name, duration)
    if a.profile:
        prof = cProfile.Profile()
        prof.runcall(one_run, NAMES[0], min(duration, 1800.0))
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)


if __name__ == "__main__":
    main()
