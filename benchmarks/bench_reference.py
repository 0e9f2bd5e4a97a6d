"""Reference-configuration benchmark (issue 7, item 2): 3 h in <= 1.2 s wall (>= 9,000x).

Run: .venv/bin/python benchmarks/bench_reference.py [--repeats 5] [--hours 3] [--ladder]
     [--profile]

The configuration (benchmarks/reference_v1.toml, benchmarks/reference.py): 0.1 s RK4 on the
scenario-built plant with gravity, J2 and gravity gradient in the compiled passive callback;
WMM2025 truth field at 1 s with linear interpolation; three reaction wheels under quaternion
PD to LVLH on the true attitude at 1 Hz, the wheel torque held in between; a sample every
10 s. Prints medians over the repeats of the wall time, the real-time factor, the per-step
cost against a bare `mj_step` of the same model (no callback, no control) and against the
plant alone (callback, no control), and a sanity check of the result; the four runs of a
repeat go in a rotating order, so the shared machine's drift hits all alike. ``--ladder``
also times the plain-Python versions of the same run (`reference.run_python`), one design
change per rung: what each change bought. ``--profile`` prints a cProfile of one run.
"""

import argparse
import contextlib
import cProfile
import math
import pstats
import statistics
import time

import mujoco
import numpy as np

from bench.sim import gravity_kernel as gk
from bench.sim.build import build_plant
from benchmarks.reference import ReferenceRun, load_reference, run_python

TARGET_WALL_S = 1.2  # for 3 h (issue 7)


@contextlib.contextmanager
def _mujoco_timers(on: bool):
    """MuJoCo's default profiler clock on (no timer callback) or off (the plant's stub)."""
    no_clock = mujoco.get_mjcb_time()
    if on:
        mujoco.set_mjcb_time(None)
    try:
        yield
    finally:
        mujoco.set_mjcb_time(no_clock)


def _bare(s, n_steps: int, timers: bool) -> float:
    """The same model stepped by MuJoCo alone: no passive callback, ctrl held at zero; with
    `timers`, MuJoCo's own profiler clock on (its default), else off (as the plant runs)."""
    plant, _, _ = build_plant(s)
    mujoco.set_mjcb_passive(None)
    try:
        with _mujoco_timers(timers):
            t0 = time.perf_counter()
            mujoco.mj_step(plant.model, plant.data, nstep=n_steps)
            wall = time.perf_counter() - t0
    finally:
        mujoco.set_mjcb_passive(gk.CALLBACK.ctypes)
    plant.close()
    return wall


def _plant_only(s, n_steps: int, steps_per_call: int) -> float:
    """The plant (callback, co-moving frame) with a fixed wheel torque, stepped in the same
    calls as the reference run, no control and no field."""
    plant, _, _ = build_plant(s)
    plant.set_wheel_torque([1e-4, -1e-4, 2e-4])
    t0 = time.perf_counter()
    for _ in range(n_steps // steps_per_call):
        plant.step(steps_per_call)
    wall = time.perf_counter() - t0
    plant.close()
    return wall


def _reference(s):
    run = ReferenceRun(s)
    res = run.run()
    run.plant.close()
    return res


def _sanity(res, s) -> None:
    err = np.degrees(np.abs(res.att_err_321_rad()))
    late = res.t_s >= min(600.0, res.t_s[-1])
    h_w = res.wheel_momentum_Nms
    print(f"sanity: initial per-axis error to LVLH {np.array2string(err[0], precision=2)} deg; "
          f"after 10 min max {err[late].max():.4f} deg; final "
          f"{np.array2string(err[-1], precision=4)} deg")
    print(f"        wheel momentum final {np.array2string(h_w[-1], precision=5)} N m s "
          f"(|h_w| max {np.linalg.norm(h_w, axis=1).max():.5f}, capacity 0.1); "
          f"|H_total| final {np.linalg.norm(res.h_total_eci_Nms):.5f} N m s; "
          f"|B| at the end {1e9 * np.linalg.norm(res.b_eci_T[-1]):,.0f} nT; "
          f"{len(res.t_s)} samples")
    verdict = "holds" if err[late].max() < 0.1 else "DOES NOT hold"
    print(f"        the loop {verdict} LVLH within 0.1 deg after 10 min ({s.scenario.name})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ladder", action="store_true",
                        help="also time the plain-Python versions once each")
    parser.add_argument("--profile", action="store_true", help="cProfile one reference run")
    args = parser.parse_args()
    s = load_reference(duration_s=3600.0 * args.hours)
    k = round(s.rates.fsw_period_s / s.time.physics_step_s)
    n_steps = round(s.time.duration_s / s.time.physics_step_s)
    _reference(load_reference(duration_s=60.0))  # warm up: numba cache load, first calls

    walls, walls_t, bares, bares_t, plants = [], [], [], [], []
    results = []

    def reference_timers_on():
        run = ReferenceRun(s)  # building a Plant installs the no-clock timer: switch it after
        with _mujoco_timers(True):
            walls_t.append(run.run().wall_s)
        run.plant.close()

    jobs = [lambda: results.append(_reference(s)) or walls.append(results[-1].wall_s),
            reference_timers_on,
            lambda: bares.append(_bare(s, n_steps, timers=False)),
            lambda: bares_t.append(_bare(s, n_steps, timers=True)),
            lambda: plants.append(_plant_only(s, n_steps, k))]
    for i in range(args.repeats):  # the order rotates: the machine's drift hits all alike
        for j in range(len(jobs)):
            jobs[(i + j) % len(jobs)]()
    res = results[-1]
    sim_s = s.time.duration_s
    w, wt, b, bt, p = (statistics.median(x) for x in (walls, walls_t, bares, bares_t, plants))
    r_timers = [a / c for a, c in zip(walls, walls_t, strict=True)]
    r_timers_bare = [a / c for a, c in zip(bares, bares_t, strict=True)]
    r_bare = [a / c for a, c in zip(walls, bares, strict=True)]
    r_bare_t = [a / c for a, c in zip(walls, bares_t, strict=True)]
    r_plant = [a / c for a, c in zip(walls, plants, strict=True)]
    us = 1e6 / n_steps
    print(f"reference configuration: {sim_s / 3600:g} h at {s.time.physics_step_s:g} s RK4 "
          f"({n_steps} steps, FSW {s.rates.fsw_period_s:g} s, record "
          f"{s.rates.record_period_s:g} s), median of {args.repeats}")
    print(f"reference run:     wall {w:.3f} s (min {min(walls):.3f}, max {max(walls):.3f}), "
          f"{sim_s / w:,.0f}x real time, {w * us:.2f} us/step")
    print("  per repeat: " + ", ".join(f"{x:.3f}" for x in walls) + " s")
    print(f"  with MuJoCo's default profiler timers on: wall {wt:.3f} s; timers off / on, per "
          f"repeat: median {statistics.median(r_timers):.2f} (min {min(r_timers):.2f}, max "
          f"{max(r_timers):.2f}); bare mj_step {statistics.median(r_timers_bare):.2f}")
    print(f"plant only:        wall {p:.3f} s, {p * us:.2f} us/step (callback, no control)")
    print(f"bare mj_step:      wall {b:.3f} s, {b * us:.2f} us/step (no callback, MuJoCo "
          f"timers off as in the plant)")
    print(f"bare mj_step:      wall {bt:.3f} s, {bt * us:.2f} us/step (no callback, MuJoCo's "
          f"default profiler timers on)")
    print(f"ratio reference / bare mj_step: median {statistics.median(r_bare):.2f} "
          f"(min {min(r_bare):.2f}, max {max(r_bare):.2f}); vs the default bare mj_step "
          f"{statistics.median(r_bare_t):.2f} (min {min(r_bare_t):.2f}, max "
          f"{max(r_bare_t):.2f}); reference / plant only {statistics.median(r_plant):.2f}")
    target = TARGET_WALL_S * sim_s / 10800.0
    print(f"target <= {target:.2f} s for {sim_s / 3600:g} h (>= 9,000x): "
          f"{'met' if w <= target else 'NOT met'} (median {w:.3f} s); at the bare "
          f"mj_step's median cost the floor is {b:.3f} s")
    _sanity(res, s)

    if args.ladder:
        print(f"ladder (same configuration, median of {args.repeats} each, interleaved; each "
              f"rung adds one change; MuJoCo timers off in all, their share is above):")
        rungs = (("plain Python (reference.run_python), one mj_step per physics step with the "
                  "wheel torque at each step (bench.sim.loop's way)",
                  lambda: run_python(s, per_step_wheels=True)),
                 ("+ 10 steps per mj_step call, wheel torque held over the second",
                  lambda: run_python(s, per_step_wheels=False)),
                 ("+ the 1 Hz cycle compiled (field, LVLH, PD, wheels: one numba call)",
                  lambda: _reference(s)))
        ws = [[] for _ in rungs]
        for i in range(args.repeats):  # rotating order, as above
            for j in range(len(rungs)):
                r = (i + j) % len(rungs)
                ws[r].append(rungs[r][1]().wall_s)
        for (label, _), w_rung in zip(rungs, ws, strict=True):
            m = statistics.median(w_rung)
            print(f"  {label}: {m:.2f} s, {sim_s / m:,.0f}x (min {min(w_rung):.2f})")
    if args.profile:
        run = ReferenceRun(s)
        prof = cProfile.Profile()
        prof.runcall(run.run)
        pstats.Stats(prof).sort_stats("tottime").print_stats(8)
    if not math.isfinite(w):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
