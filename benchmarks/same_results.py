"""Bit-identity of a change: fly every scenario in scenarios/ to its end and save each run's
record history, events and check results, then compare two such sets.

Run:  .venv/bin/python benchmarks/same_results.py save DIR        (in the tree to test)
      .venv/bin/python benchmarks/same_results.py compare DIR_A DIR_B

To check a commit against an earlier one, save from a `git worktree` of the earlier commit
(with that tree on PYTHONPATH) and from this tree, then compare. Prints, per scenario, the
columns that differ (bitwise, NaN equal to NaN) and whether the event logs are equal; where
they differ (a change of rounding), each check's value and status in both sets.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def save(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for path in sorted(SCENARIOS.glob("*.toml")):
        t0 = time.perf_counter()
        r = Simulation(load_scenario(path), str(path)).run()
        cols = {k: np.asarray(v) for k, v in r.history.columns.items()}
        cols = {k: a if a.dtype.kind in "fiub" else a.astype(str) for k, a in cols.items()}
        np.savez(out / f"{path.stem}.npz", **cols)
        (out / f"{path.stem}.json").write_text(json.dumps(
            {"status": r.status, "events": [[str(x) for x in e] for e in r.events],
             "checks": [[c.requirement, c.metric, c.value, c.unit, c.status]
                        for c in r.checks]}))
        print(f"{path.stem:32s} {r.status:8s} {time.perf_counter() - t0:6.1f} s", flush=True)


def compare(a_dir: Path, b_dir: Path) -> bool:
    same = True
    for fa in sorted(a_dir.glob("*.npz")):
        fb = b_dir / fa.name
        if not fb.exists():
            print(f"{fa.stem:32s} missing in {b_dir}")
            same = False
            continue
        a, b = np.load(fa), np.load(fb)
        diff = sorted(set(a.files) ^ set(b.files)) + [
            k for k in sorted(set(a.files) & set(b.files))
            if not np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f")]
        ja, jb = (json.loads(f.with_suffix(".json").read_text()) for f in (fa, fb))
        events = ja["events"] == jb["events"]
        same &= not diff and events
        print(f"{fa.stem:32s} rows {a['t_s'].size:6d}  differing columns "
              f"{len(diff) if len(diff) > 8 else diff or 'none'}  "
              f"events {'equal' if events else 'DIFFER'}  status {ja['status']} {jb['status']}")
        if diff or not events:
            for ca, cb in zip(ja.get("checks", []), jb.get("checks", []), strict=False):
                print(f"    {ca[0]:10s} {ca[1]:28s} {ca[2]!s:>24s} {cb[2]!s:>24s} {ca[3]:6s} "
                      f"{ca[4]} {cb[4]}")
    return same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("save").add_argument("dir", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args()
    if args.cmd == "save":
        save(args.dir)
    else:
        sys.exit(0 if compare(args.a, args.b) else 1)


if __name__ == "__main__":
    main()
