"""Loop and telemetry benchmark: a whole scenario with telemetry off vs on.

Run: .venv/bin/python benchmarks/bench_loop.py [SCENARIO] [--repeats 5]

Prints medians over the repeats: wall time and simulated seconds per wall second of the
scenario (default scenarios/gg_tumble_v1.toml, 3 h) with MCAP telemetry off and on at the
scenario's telemetry decimation, the overhead of logging, and the MCAP size per simulated hour.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation
from bench.telemetry.channels import CHANNELS
from bench.telemetry.mcap_log import McapLog

REPO = Path(__file__).resolve().parents[1]


def _once(path: Path, log_dir: Path | None) -> tuple[float, float, int]:
    s = load_scenario(path)
    sim = Simulation(s, str(path))
    t0 = time.perf_counter()
    if log_dir is None:
        result = sim.run()
        size = 0
    else:
        mcap = log_dir / "t.mcap"
        with McapLog(mcap, CHANNELS, {"scenario": s.scenario.name}) as log:
            result = sim.run(telemetry=log)
        size = mcap.stat().st_size
    wall = time.perf_counter() - t0
    assert result.status == "passed", result.status
    return wall, result.sim_s, size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(REPO / "scenarios" /
                                                           "gg_tumble_v1.toml"))
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    path = Path(args.scenario)
    off, on, sizes = [], [], []
    sim_s = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            wall, sim_s, _ = _once(path, None)
            off.append(wall)
            wall, sim_s, size = _once(path, Path(tmp))
            on.append(wall)
            sizes.append(size)
    w_off, w_on = statistics.median(off), statistics.median(on)
    print(f"{path.name}: {sim_s / 3600:g} h simulated, median of {args.repeats}")
    print(f"telemetry off: wall {w_off:.2f} s, {sim_s / w_off:,.0f}x real time")
    print(f"telemetry on:  wall {w_on:.2f} s, {sim_s / w_on:,.0f}x real time")
    per_repeat = ", ".join(f"{100 * (a / b - 1):.0f}%" for a, b in zip(on, off, strict=True))
    print(f"logging overhead: {100 * (w_on / w_off - 1):.1f} % (per repeat: {per_repeat})")
    print(f"MCAP size: {statistics.median(sizes) / 1e6 / (sim_s / 3600):.2f} MB per simulated h")


if __name__ == "__main__":
    main()
