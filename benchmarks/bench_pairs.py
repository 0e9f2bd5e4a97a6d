"""Paired runs: is B faster than A? Two trees (a `git worktree` of another commit) or two
interpreters (venvs), one closed-loop scenario flown alternately in each, a fresh process per
run, so that the host's slow and fast spells fall on both sides.

Run: .venv/bin/python benchmarks/bench_pairs.py SCENARIO --a PYTHON[:TREE] --b PYTHON[:TREE]
                                                [--hours 1] [--pairs 8] [--cpu N]

PYTHON is an interpreter with the bench's dependencies installed; TREE (default: this one) is
put first on its PYTHONPATH, so `--a .venv/bin/python:/tmp/base --b .venv/bin/python` compares
the commit checked out in /tmp/base with this tree, `--a /tmp/pvenv/bin/python --b
.venv/bin/python` two interpreters on this tree. Each run flies 600 s first (numba's cache,
the imports, the lost-in-space bank's first minutes) and then times `bench_closed_loop.one_run`
over --hours. The pairs alternate which side goes first. --cpu pins both sides to one core
(`taskset`-like, `os.sched_setaffinity`), which steadies them on a shared host. Prints each
pair, both sides' medians and best runs, and the median of the per-pair ratios B / A: below 1
means B is faster. This host's runs move by 1.7x and more from hour to hour; a ratio inside
the spread of the per-pair ratios is not a result.
"""

import argparse
import json
import os
import statistics
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
TREE = HERE.parent
CHILD = """
import json, sys
from bench_closed_loop import one_run
one_run(sys.argv[1], 600.0)
print(json.dumps(one_run(sys.argv[1], float(sys.argv[2]))))
"""


def side(spec: str) -> tuple[str, Path]:
    """`PYTHON[:TREE]` -> (interpreter, tree); a relative interpreter path is taken from the
    directory this script runs in (the runs start in their tree), its symlinks kept (a
    venv's python is one)."""
    python, _, tree = spec.partition(":")
    if os.sep in python:
        python = os.path.abspath(python)
    tree_path = Path(tree).resolve() if tree else TREE
    if not (tree_path / "bench").is_dir():
        raise SystemExit(f"bench_pairs: {spec!r}: {tree_path} holds no bench/ package")
    return python, tree_path


def timed_run(python: str, tree: Path, scenario: str, hours: float, cpu: int | None) -> float:
    """Wall seconds of `hours` of `scenario` in a fresh `python` on `tree`."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), str(tree / "benchmarks")]))
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    out = subprocess.run([python, "-c", CHILD, scenario, str(hours * 3600.0)], env=env,
                         cwd=tree, capture_output=True, text=True, preexec_fn=pin)
    if out.returncode != 0:
        raise SystemExit(f"bench_pairs: {python} on {tree} failed:\n{out.stderr}")
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="a scenario name in scenarios/, e.g. fine_nadir_v1")
    ap.add_argument("--a", required=True, help="PYTHON[:TREE], the baseline")
    ap.add_argument("--b", required=True, help="PYTHON[:TREE], the candidate")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--pairs", type=int, default=8)
    ap.add_argument("--cpu", type=int, default=None, help="pin every run to this core")
    args = ap.parse_args()
    a, b = side(args.a), side(args.b)
    walls_a, walls_b, ratios = [], [], []
    for i in range(args.pairs):
        order = [("a", a), ("b", b)] if i % 2 == 0 else [("b", b), ("a", a)]
        got = {k: timed_run(*s, args.scenario, args.hours, args.cpu) for k, s in order}
        walls_a.append(got["a"])
        walls_b.append(got["b"])
        ratios.append(got["b"] / got["a"])
        print(f"pair {i + 1}: A {got['a']:.2f} s  B {got['b']:.2f} s  B/A {ratios[-1]:.3f}",
              flush=True)
    print(f"{args.scenario}, {args.hours:g} h, {args.pairs} pairs"
          + (f", pinned to core {args.cpu}" if args.cpu is not None else ""))
    print(f"A {args.a}: median {statistics.median(walls_a):.2f} s, best {min(walls_a):.2f} s")
    print(f"B {args.b}: median {statistics.median(walls_b):.2f} s, best {min(walls_b):.2f} s")
    print(f"median pair ratio B/A {statistics.median(ratios):.3f} "
          f"(pairs {min(ratios):.3f}-{max(ratios):.3f})")


if __name__ == "__main__":
    main()
