"""Closed-loop speed: 3 h of each flight software in the loop, every sensor and disturbance of
the scenario on, records at the scenario's rate, telemetry at the default decimation.

Run: .venv/bin/python benchmarks/bench_closed_loop.py [--hours 3] [--repeats 3] [--profile]

Scenarios (issue 7 items 3 and 4): `fine_nadir_v1` (star tracker 5 Hz, MEKF, GPS navigation,
guidance, wheels, rods), `coarse_detumble_v1` (B-dot, rods, magnetometer), `coarse_pointing_v1`
(magnetometer MEKF, rod PD). Prints the median wall time and real-time factor of each, and
with --profile the top of a cProfile of the fine run. The machine is shared: quote medians.
"""

import argparse
import cProfile
import pstats
import statistics
import tempfile
import time
from pathlib import Path

from bench.scenario.loader import load_scenario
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    duration = a.hours * 3600.0
    print(f"{'scenario':20s} {'median wall':>12s} {'real time x':>12s}  repeats")
    for name in NAMES:
        walls = [one_run(name, duration) for _ in range(a.repeats)]
        med = statistics.median(walls)
        print(f"{name:20s} {med:10.1f} s {duration / med:12.0f}  "
              + ", ".join(f"{w:.1f}" for w in walls))
    if a.profile:
        prof = cProfile.Profile()
        prof.runcall(one_run, NAMES[0], min(duration, 1800.0))
        pstats.Stats(prof).sort_stats("cumulative").print_stats(25)


if __name__ == "__main__":
    main()
