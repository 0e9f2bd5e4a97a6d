"""Physics-only benchmark: the plant (MuJoCo RK4 + compiled gravity callback) vs bare mj_step.

Run: .venv/bin/python benchmarks/bench_plant.py [--hours 3] [--repeats 5]

Prints, as medians over the repeats: wall time of a simulated run of bus + 3 wheels + CubeSat
with central gravity, J2 and gravity gradient at the model's 0.1 s step, simulated seconds per
wall second, per-step cost, and the ratio to a bare `mj_step` of the same model (no callback).
"""

import argparse
import statistics
import time

import mujoco
import numpy as np

from bench.sim import gravity_kernel as gk
from bench.sim.plant import GravityConfig, Plant


def _plant_run(hours: float) -> float:
    plant = Plant(gravity=GravityConfig())
    plant.reset_keyframe()
    plant.set_wheel_speed([100.0, -200.0, 50.0])
    plant.set_wheel_torque([1e-4, -1e-4, 2e-4])
    n = int(hours * 3600 / plant.model.opt.timestep)
    t0 = time.perf_counter()
    plant.step(n)
    wall = time.perf_counter() - t0
    assert np.all(np.isfinite(plant.data.qpos))
    plant.close()
    return wall


def bare_run(hours: float) -> tuple[float, int]:
    """Wall time (s) and number of steps of `hours` of bare `mj_step` on the Prox-1 model
    (no callback)."""
    plant = Plant(gravity=GravityConfig())
    plant.reset_keyframe()
    m, d = plant.model, plant.data
    n = int(hours * 3600 / m.opt.timestep)
    mujoco.set_mjcb_passive(None)
    try:
        t0 = time.perf_counter()
        mujoco.mj_step(m, d, nstep=n)
        wall = time.perf_counter() - t0
    finally:
        mujoco.set_mjcb_passive(gk.CALLBACK.ctypes)
    plant.close()
    return wall, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    _plant_run(0.01)  # warm up (numba load, caches)
    plant_walls, bare_walls = [], []
    for _ in range(args.repeats):
        plant_walls.append(_plant_run(args.hours))
        wall, steps = bare_run(args.hours)  # the same model and hours as the plant's
        bare_walls.append(wall)
    wp, wb = statistics.median(plant_walls), statistics.median(bare_walls)
    ratios = [p / b for p, b in zip(plant_walls, bare_walls, strict=True)]
    print(f"simulated: {args.hours:g} h at 0.1 s RK4 ({steps:.0f} steps), "
          f"median of {args.repeats}")
    print(f"plant (gravity+J2+GG callback): wall {wp:.3f} s, "
          f"{args.hours * 3600 / wp:,.0f} sim s per wall s, {wp / steps * 1e6:.2f} us/step")
    print(f"bare mj_step (no callback):     wall {wb:.3f} s, {wb / steps * 1e6:.2f} us/step")
    print(f"ratio plant / bare: median {statistics.median(ratios):.2f} "
          f"(min {min(ratios):.2f}, max {max(ratios):.2f})")


if __name__ == "__main__":
    main()
