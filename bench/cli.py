"""The `bench` command line: run, check, list, replay, export (also `python -m bench`)."""

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from bench import __version__
from bench.scenario.errors import ScenarioError
from bench.scenario.loader import load_scenario
from bench.verify.results import EXIT_ABORTED, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_PASSED

REPO = Path(__file__).resolve().parents[1]
SCENARIO_DIR = REPO / "scenarios"
LOG_ROOT = Path("logs")


def _git_revision() -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=5, check=True)
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


class Progress:
    """One-line progress bar on stderr: sim time, fraction, speed-up. Throttled to 5 Hz."""

    def __init__(self, name: str, enabled: bool):
        self.name, self.enabled = name, enabled
        self.t0 = time.perf_counter()
        self.last = 0.0

    def __call__(self, sim_s: float, total_s: float) -> None:
        now = time.perf_counter()
        if not self.enabled or (now - self.last < 0.2 and sim_s < total_s):
            return
        self.last = now
        frac = min(1.0, sim_s / total_s) if total_s > 0 else 1.0
        bar = "=" * int(30 * frac) + ">" + " " * (30 - int(30 * frac))
        speed = sim_s / max(now - self.t0, 1e-9)
        sys.stderr.write(f"\r{self.name} [{bar[:31]}] {100 * frac:5.1f}%  "
                         f"t = {sim_s / 3600:.2f}/{total_s / 3600:.2f} h  {speed:,.0f}x")
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def run_one(path: Path, out_dir: Path | None, overrides: list[str], duration: float | None,
            seed: int | None, rerun: bool, show_progress: bool, mc_run: int | None = None):
    """Load, fly and report one scenario. Raises ScenarioError before creating anything.

    With `mc_run`, fly run `mc_run` of the Monte Carlo campaign whose seed is `seed`: the
    same dispersions and noise seed as in `bench montecarlo`, with the full outputs."""
    from dataclasses import replace

    from bench.sim.loop import Simulation, output_dir
    from bench.telemetry.channels import CHANNELS
    from bench.telemetry.mcap_log import McapLog
    from bench.verify.report import write_run_outputs

    fsw_inertia = None
    if mc_run is not None:
        from bench.montecarlo.dispersions import load_run
        from bench.sim.build import inertia_matrix

        s, spec = load_run(path, seed or 0, mc_run, overrides, duration)
        fsw_inertia = inertia_matrix(spec.design_inertia_kgm2)
    else:
        s = load_scenario(path, overrides, duration)
        if seed is not None:
            s = replace(s, scenario=replace(s.scenario, seed=seed))
    sim = Simulation(s, str(path), fsw_inertia_kgm2=fsw_inertia)
    out = out_dir if out_dir is not None else output_dir(LOG_ROOT, s.scenario.name)
    out.mkdir(parents=True, exist_ok=True)
    revision = _git_revision()
    metadata = {"scenario": s.scenario.name, "scenario_file": str(path),
                "seed": str(s.scenario.seed), "bench_version": __version__,
                "git_revision": revision or "unknown", "epoch_utc": s.time.epoch_utc,
                "scenario_toml": Path(path).read_text(encoding="utf-8")}
    attachments = {"prox1.xml": sim.model_xml().encode()}
    progress = Progress(s.scenario.name, show_progress)
    log = McapLog(out / "telemetry.mcap", CHANNELS, metadata, attachments)
    try:
        result = sim.run(progress, telemetry=log)
    finally:
        log.close()
        progress.done()
    result.out_dir = out
    result.metadata.update({"git_revision": revision, "bench_version": __version__})
    if rerun:
        from bench.telemetry.reader import read_mcap
        from bench.telemetry.rerun_view import build_recording

        build_recording(read_mcap(out / "telemetry.mcap"), out / "recording.rrd")
    write_run_outputs(result, out)
    return result


def _cmd_run(args) -> int:
    from bench.verify.report import format_verdict_table

    if args.mc_run is not None and (args.mc_run < 0 or (args.seed or 0) < 0):
        print("error: --mc-run/--seed: expected integers >= 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        result = run_one(Path(args.scenario), args.out, args.set or [], args.duration,
                         args.seed, args.rerun, not args.quiet and sys.stderr.isatty(),
                         args.mc_run)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(format_verdict_table([result]))
    unevaluated = sum(c.status == "not evaluated" for c in result.checks)
    caveat = f" ({unevaluated} of {len(result.checks)} checks not evaluated)" \
        if unevaluated else ""
    print(f"{result.scenario}: {result.status.upper()}{caveat} in {result.wall_s:.1f} s wall "
          f"({result.speedup:,.0f}x real time); outputs in {result.out_dir}/")
    return result.exit_code


def _cmd_montecarlo(args) -> int:
    from bench.montecarlo.report import write_campaign
    from bench.montecarlo.runner import run_campaign
    from bench.sim.loop import output_dir

    path = Path(args.scenario)
    for name, value, low in (("-n", args.runs, 1), ("--seed", args.seed, 0),
                             ("--workers", args.workers, 1)):
        if value is not None and value < low:
            print(f"error: {name}: expected an integer >= {low}, got {value}", file=sys.stderr)
            return EXIT_BAD_INPUT
    try:
        s = load_scenario(path, args.set or [], args.duration)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not s.dispersions:
        print(f"warning: {path} declares no [[dispersions]]: runs differ by noise seed only",
              file=sys.stderr)
    workers = f"Dask cluster {args.dask}" if args.dask else \
        f"{args.workers or os.cpu_count()} local worker(s)"
    done = [0]

    def on_result(rec):
        done[0] += 1
        if not args.quiet:
            print(f"[{done[0]}/{args.runs}] run {rec.index}: {rec.status}"
                  + (f" ({rec.error})" if rec.error else "") + f" {rec.wall_s:.1f} s",
                  file=sys.stderr)

    t0 = time.perf_counter()
    try:
        records, interrupted = run_campaign(
            str(path), args.runs, args.seed, workers=args.workers, dask_address=args.dask,
            overrides=tuple(args.set or ()), duration_s=args.duration, on_result=on_result)
    except (OSError, TimeoutError) as exc:  # e.g. no Dask scheduler at that address
        print(f"error: --dask {args.dask}: cannot reach the scheduler ({exc})", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = args.out or output_dir(LOG_ROOT, f"{s.scenario.name}-mc")
    summary = write_campaign(out, s.scenario.name, str(path), args.seed, records, interrupted,
                             args.runs, time.perf_counter() - t0, workers,
                             overrides=list(args.set or ()), duration_s=args.duration)
    for req, r in summary["requirements"].items():
        unverified = f"; {r['not_verified']} not verified" if r["not_verified"] else ""
        print(f"{req}: {r['passed']}/{r['passed'] + r['failed']} runs passed (95 % interval "
              f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}]){unverified}")
    print(f"{s.scenario.name}: {len(records)}/{args.runs} runs in {summary['wall_s']:.1f} s "
          f"on {workers}; outputs in {out}/")
    if interrupted:
        return EXIT_ABORTED
    return EXIT_PASSED if all(r.status == "passed" for r in records) else EXIT_FAILED


def _scenario_files(paths: list[str]) -> list[Path]:
    if not paths:
        return sorted(SCENARIO_DIR.glob("*.toml"))
    files = []
    for p in map(Path, paths):
        files.extend(sorted(p.glob("*.toml")) if p.is_dir() else [p])
    return files


def _cmd_check(args) -> int:
    from bench.verify.campaign import write_check_outputs
    from bench.verify.report import format_verdict_table

    out = args.out or (LOG_ROOT / "check" / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()))
    results, bad = [], []
    for path in _scenario_files(args.scenarios):
        try:
            results.append(run_one(path, out / path.stem, args.set or [], args.duration,
                                   None, False, not args.quiet and sys.stderr.isatty()))
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad.append(str(exc))
    out.mkdir(parents=True, exist_ok=True)
    write_check_outputs(results, out)
    print(format_verdict_table(results))
    print(f"{len(results)} scenario(s) run, {len(bad)} rejected; summary.json, junit.xml and "
          f"rvm.md in {out}/")
    if bad:
        return EXIT_BAD_INPUT
    if any(r.status == "aborted" for r in results):
        return EXIT_ABORTED
    return EXIT_FAILED if any(r.status == "failed" for r in results) else EXIT_PASSED


def _cmd_list(args) -> int:
    rows = []
    for path in _scenario_files(args.scenarios):
        try:
            s = load_scenario(path)
        except ScenarioError as exc:
            rows.append((path.stem, "-", f"INVALID: {exc.message}"))
            continue
        reqs = ", ".join(dict.fromkeys(c.requirement for c in s.checks))
        rows.append((s.scenario.name, reqs, s.scenario.description))
    w0 = max([len(r[0]) for r in rows] + [8])
    w1 = max([len(r[1]) for r in rows] + [12])
    print(f"{'scenario':<{w0}}  {'requirements':<{w1}}  description")
    for name, reqs, desc in rows:
        print(f"{name:<{w0}}  {reqs:<{w1}}  {desc}")
    return EXIT_PASSED


def _mcap_path(target: Path) -> Path:
    path = target / "telemetry.mcap" if target.is_dir() else target
    if not path.is_file():
        raise ScenarioError(str(target), "", "expected a run directory or an .mcap file")
    return path


def _cmd_replay(args) -> int:
    from bench.telemetry.reader import read_mcap
    from bench.telemetry.rerun_view import build_recording

    try:
        mcap = _mcap_path(Path(args.target))
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    rrd = None if args.spawn else (args.out or mcap.with_name("recording.rrd"))
    build_recording(read_mcap(mcap), rrd, spawn=args.spawn)
    print(f"Rerun viewer started for {mcap}" if args.spawn else f"wrote {rrd} "
          f"(open with: rerun {rrd})")
    return EXIT_PASSED


def _cmd_export(args) -> int:
    from bench.telemetry.reader import export_csv

    try:
        mcap = _mcap_path(Path(args.target))
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = args.out or mcap.parent / "csv"
    out.mkdir(parents=True, exist_ok=True)
    for f in export_csv(mcap, out):
        print(f)
    return EXIT_PASSED


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bench", description="Prox-1 ADCS integrated test bench: fly scenarios headless, "
        "get requirement verdicts, MCAP logs and Rerun recordings.",
        epilog="Exit codes: 0 all checks passed, 1 a requirement check failed, 2 bad input, "
               "3 a run aborted (non-finite state, interrupted).")
    parser.add_argument("--version", action="version", version=f"bench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p):
        p.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                       help="override a scenario key (TOML value), e.g. orbit.altitude_km=600")
        p.add_argument("--duration", type=float, metavar="S",
                       help="simulate S seconds instead of the scenario's duration")
        p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = sub.add_parser("run", help="run one scenario", description="Run one scenario headless: "
                       "progress, verdict table, telemetry.mcap, summary.json, report.md.")
    p.add_argument("scenario", help="scenario file (scenarios/*.toml)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="run directory (default logs/<scenario>/<UTC timestamp>/)")
    p.add_argument("--seed", type=int, help="override the scenario's random seed (with "
                                            "--mc-run: the campaign seed)")
    p.add_argument("--mc-run", type=int, metavar="I",
                   help="fly run I of the Monte Carlo campaign of seed --seed (default 0)")
    p.add_argument("--rerun", action="store_true", help="also write recording.rrd (Rerun)")
    common(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("check", help="run many scenarios; summary.json, junit.xml, rvm.md",
                       description="Run scenarios (default: all in scenarios/) and write one "
                       "summary.json, junit.xml and the requirements verification matrix.")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO|DIR")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output directory (default logs/check/<UTC timestamp>/)")
    common(p)
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("montecarlo", help="Monte Carlo campaign over the scenario's "
                       "[[dispersions]]", description="Fly N dispersed runs of a scenario on a "
                       "local process pool or a Dask cluster; runs.csv, campaign.md with "
                       "success rates (Wilson 95 % intervals), percentiles, histograms, the "
                       "worst runs and how to replay each, summary.json.")
    p.add_argument("scenario", help="scenario file with [[dispersions]]")
    p.add_argument("-n", "--runs", type=int, required=True, metavar="N", help="number of runs")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--workers", type=int, metavar="K", help="local processes (default: cores)")
    p.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS "
                                                     "(tcp://host:port) instead")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="campaign directory (default logs/<scenario>-mc/<UTC timestamp>/)")
    common(p)
    p.set_defaults(func=_cmd_montecarlo)

    from bench.fsw.control.acquisition_study import add_acquisition_parser
    from bench.fsw.control.gains_cli import add_gains_parser
    from bench.geomag.cli import add_field_parser

    add_field_parser(sub)
    add_gains_parser(sub)
    add_acquisition_parser(sub)

    p = sub.add_parser("list", help="list scenarios and the requirements they verify")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO|DIR")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("replay", help="build the Rerun view of a run from its MCAP log")
    p.add_argument("target", metavar="RUN_DIR_OR_MCAP")
    p.add_argument("--out", type=Path, metavar="RRD", help="output .rrd (default: beside the "
                                                           "log, recording.rrd)")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer instead")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("export", help="export a run's telemetry to CSV (one file per channel)")
    p.add_argument("target", metavar="RUN_DIR_OR_MCAP")
    p.add_argument("--format", choices=["csv"], default="csv")
    p.add_argument("--out", type=Path, metavar="DIR", help="default: <run dir>/csv/")
    p.set_defaults(func=_cmd_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
