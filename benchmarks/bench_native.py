"""Where a closed-loop run's CPU time goes below Python: the main thread's samples by library.

Run: .venv/bin/python benchmarks/bench_native.py [NAME ...] [--hours 3] [--rate-hz 1000]

For each scenario (default: the three of `bench_closed_loop.py`) a fresh process flies a
600 s warm-up, then Linux `perf` (Debian's `linux-perf`; user space only, no privileges
needed at the default `perf_event_paranoid` of 2) samples it over one run of `--hours`. The
main thread's samples are grouped by the shared object they fell in: the interpreter itself,
numpy's C code (its small-array paths: allocation, dispatch, the ufunc loops), libc (malloc,
free, memcpy), numba's boundary (the dispatcher's type checks, the boxing of returned
arrays), the compiled kernels (numba's JIT code), MuJoCo, BLAS/LAPACK, libm, protobuf and
the rest. What cProfile and the stage timers cannot say: how much of the run is Python's own
work, whatever function it is in, against compiled work.
"""

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NAMES = ("fine_nadir_v1", "coarse_detumble_v1", "coarse_pointing_v1")
WARM_UP_S = 600.0

# (group, pattern on perf's shared-object name), first match wins
GROUPS = [
    ("Python interpreter", r"^python3|^libpython"),
    ("numpy (C)", r"^_multiarray_umath|^_umath_linalg|^_pocketfft|^_generator|^_bounded"),
    ("libc (malloc, free, memcpy)", r"^libc\.so|^ld-linux"),
    ("numba boundary (dispatch, boxing)", r"^_dispatcher|^_nrt_python|^_helperlib|^_typeof"),
    ("compiled kernels (numba JIT)", r"^\[JIT\]"),
    ("MuJoCo", r"^libmujoco"),
    ("BLAS/LAPACK (OpenBLAS)", r"openblas|^cython_blas|^cython_lapack"),
    ("libm", r"^libm\.so"),
    ("protobuf, struct, zstd (telemetry)", r"^_message|^_structs|^_struct|zstd|^backend_c"),
]


def _child(name: str, hours: float, rate_hz: int, out: str) -> None:
    """Warm up, then sample this process with perf over one run; prints the run's wall."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_closed_loop import one_run

    one_run(name, WARM_UP_S)
    perf = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock:u", "-F", str(rate_hz),
                             "-p", str(os.getpid()), "-o", out],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)  # perf attached
    wall = one_run(name, hours * 3600.0)
    perf.send_signal(signal.SIGINT)
    perf.wait()
    print(f"wall {wall:.3f}")


def _shares(data: Path, tid: int) -> list[tuple[float, str]]:
    """(percent, shared object) of thread `tid`'s samples in a perf.data file."""
    rep = subprocess.run(["perf", "report", "-i", str(data), "--tid", str(tid), "--sort",
                          "dso", "--stdio"], capture_output=True, text=True, check=True).stdout
    rows = []
    for line in rep.splitlines():
        m = re.match(r"^\s*([\d.]+)%\s+(\S.*?)\s*$", line)
        if m and not line.lstrip().startswith("#"):
            rows.append((float(m.group(1)), m.group(2)))
    return rows


def _group(dso: str) -> str:
    for label, pattern in GROUPS:
        if re.search(pattern, dso):
            return label
    return "other"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(NAMES))
    ap.add_argument("--hours", type=float, default=3.0)
    ap.add_argument("--rate-hz", type=int, default=1000)
    ap.add_argument("--child", nargs=2, metavar=("NAME", "OUT"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        _child(a.child[0], a.hours, a.rate_hz, a.child[1])
        return
    if shutil.which("perf") is None:
        sys.exit("bench_native.py needs Linux perf on the PATH (Debian: apt install linux-perf)")
    for name in a.names:
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "perf.data"
            child = subprocess.Popen([sys.executable, __file__, "--hours", str(a.hours),
                                      "--rate-hz", str(a.rate_hz), "--child", name, str(out)],
                                     stdout=subprocess.PIPE, text=True)
            stdout, _ = child.communicate()
            if child.returncode:
                sys.exit(f"{name}: the run failed (exit {child.returncode})")
            if not out.exists():
                sys.exit(f"{name}: perf recorded nothing (is kernel.perf_event_paranoid > 2?)")
            wall = float(stdout.split()[-1])
            rows = _shares(out, child.pid)
        groups: dict[str, float] = {}
        for pct, dso in rows:
            label = _group(dso)
            groups[label] = groups.get(label, 0.0) + pct
        print(f"{name}: {a.hours:g} h in {wall:.2f} s, {wall / a.hours / 3.6e3 * 1e6:.0f} us "
              f"per simulated second; the main thread's samples:")
        for label, pct in sorted(groups.items(), key=lambda kv: -kv[1]):
            print(f"  {label:38s} {pct:5.1f} %")


if __name__ == "__main__":
    main()
