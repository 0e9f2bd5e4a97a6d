"""A campaign's outputs: per-run table (CSV), statistics per check and per requirement
(success rate with a Wilson 95 % interval, percentiles), histograms/CDFs (PNG), the worst
runs with the command that replays each, `campaign.md` and `summary.json` (written last)."""

import csv
import json
import math
from pathlib import Path

import numpy as np

from bench.intervals import wilson_interval
from bench.montecarlo.runner import RunRecord
from bench.verify.campaign import natural_key, requirement_verdict, status_for_verification


def _flat(value) -> str:
    if isinstance(value, list):
        return ";".join(f"{v:.9g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, float):
        return f"{value:.9g}"
    return "" if value is None else str(value)


def _check_id(c: dict) -> str:
    return f"{c['requirement']} {c['metric']}"


def write_runs_csv(records: list[RunRecord], path: Path) -> None:
    keys = sorted({k for r in records for k in r.sampled})
    checks = sorted({_check_id(c) for r in records for c in r.checks})
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["run", "seed", "status", "error", "wall_s", "sim_s", "audit_mismatch"]
                   + [f"sampled:{k}" for k in keys] + [f"applied:{k}" for k in keys]
                   + [f"{c}:value" for c in checks] + [f"{c}:status" for c in checks])
        for r in records:
            by = {_check_id(c): c for c in r.checks}
            w.writerow([r.index, r.seed, r.status, r.error or "", f"{r.wall_s:.3f}",
                        f"{r.sim_s:.1f}", ";".join(r.audit_mismatch)]
                       + [_flat(r.sampled.get(k)) for k in keys]
                       + [_flat(r.applied.get(k)) for k in keys]
                       + [_flat(by[c]["value"]) if c in by else "" for c in checks]
                       + [by[c]["status"] if c in by else "" for c in checks])


def statistics(records: list[RunRecord]) -> dict:
    """Per check and per requirement: the runs that verified it (passed or failed), their
    success rate with a Wilson 95 % interval, and the runs that did not (``not_verified``);
    per check also p50/p95/p99/min/max of its finite values.

    The rules of `bench check`'s matrix (bench.verify.campaign), run by run: a check of a
    run that raised or aborted verifies nothing it did not fail; a run passes a requirement
    when every check of it passed and fails it when one failed; a run whose checks of it
    were not all evaluated (a window the run did not reach: ``--duration`` shorter than the
    requirement's) does not verify it, and is left out of the rate rather than counted as
    a failure. A run that raised fails every requirement."""
    per_check: dict[str, dict] = {}
    for r in records:
        for c in r.checks:
            d = per_check.setdefault(_check_id(c), {"requirement": c["requirement"],
                                                    "metric": c["metric"], "unit": c["unit"],
                                                    "comparator": c["comparator"],
                                                    "threshold": c["threshold"], "values": [],
                                                    "statuses": [], "runs": []})
            status = status_for_verification(r.status == "error", c["status"])
            d["statuses"].append(status)
            v = c["value"]
            if status != "not evaluated":
                if isinstance(v, (int, float)) and math.isfinite(v):
                    d["values"].append(float(v))
                d["runs"].append((r.index, c.get("margin")))
    out_checks = {}
    for cid, d in per_check.items():
        vals = np.array(d["values"])
        pct = {f"p{q}": float(np.percentile(vals, q)) for q in (50, 95, 99)} if len(vals) else {}
        worst = sorted((m, i) for i, m in d["runs"] if isinstance(m, (int, float))
                       and math.isfinite(m))[:5]
        out_checks[cid] = {k: d[k] for k in ("requirement", "metric", "unit", "comparator",
                                             "threshold")} | _rate(d["statuses"]) | {
            "min": float(vals.min()) if len(vals) else None,
            "max": float(vals.max()) if len(vals) else None, **pct,
            "worst_runs": [{"run": i, "margin": m} for m, i in worst]}
    out_reqs = {}
    for req in sorted({c["requirement"] for c in out_checks.values()}, key=natural_key):
        verdicts = []
        for r in records:  # a run that raised fails it, whatever its checks said
            statuses = [c["status"] for c in r.checks if c["requirement"] == req]
            verdicts.append("failed" if r.status == "error" else
                            requirement_verdict(statuses) if statuses else "not evaluated")
        out_reqs[req] = _rate(verdicts) | {
            "checks": [cid for cid, c in out_checks.items() if c["requirement"] == req]}
    return {"checks": out_checks, "requirements": out_reqs}


def _rate(verdicts: list[str]) -> dict:
    """n (runs), passed, failed, not_verified (not evaluated or incomplete), the success rate
    over the verified runs and its Wilson 95 % interval (the whole [0, 1] when none was)."""
    n_pass, n_fail = verdicts.count("passed"), verdicts.count("failed")
    verified = n_pass + n_fail
    lo, hi = wilson_interval(n_pass, verified)
    return {"n": len(verdicts), "passed": n_pass, "failed": n_fail,
            "not_verified": len(verdicts) - verified,
            "rate": n_pass / verified if verified else math.nan, "ci95": [lo, hi]}


def write_plots(records: list[RunRecord], stats: dict, plot_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for cid, c in stats["checks"].items():
        vals = np.array([ch["value"] for r in records for ch in r.checks
                         if _check_id(ch) == cid and isinstance(ch["value"], (int, float))
                         and math.isfinite(ch["value"])])
        if len(vals) == 0:
            continue
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
        ax1.hist(vals, bins=min(30, max(5, len(vals) // 3)), color="tab:blue")
        ax1.set_xlabel(f"{c['metric']} ({c['unit']})")
        ax1.set_ylabel("runs")
        xs = np.sort(vals)
        ax2.step(xs, np.arange(1, len(xs) + 1) / len(xs), where="post")
        ax2.set_xlabel(f"{c['metric']} ({c['unit']})")
        ax2.set_ylabel("CDF")
        for ax in (ax1, ax2):
            ax.axvline(c["threshold"], color="r", linestyle="--", label="threshold")
            ax.grid(alpha=0.3)
        ax2.legend(loc="lower right", fontsize=8)
        fig.suptitle(f"{cid}: {c['passed']}/{c['n']} passed")
        fig.tight_layout()
        path = plot_dir / (cid.replace(" ", "_").replace("/", "_") + ".png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


def _finite(x):
    """Standard JSON: non-finite numbers become null."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _rate_text(rate: float) -> str:
    return f"{rate:.3f}" if math.isfinite(rate) else "—"


def _fmt(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def write_campaign(out: Path, scenario: str, scenario_file: str, campaign_seed: int,
                   records: list[RunRecord], interrupted: bool, n_requested: int,
                   wall_s: float, workers: str, overrides: list[str] = (),
                   duration_s: float | None = None) -> dict:
    """runs.csv, plots/, campaign.md, then summary.json (last: marks a finished campaign)."""
    out.mkdir(parents=True, exist_ok=True)
    write_runs_csv(records, out / "runs.csv")
    stats = statistics(records)
    plots = write_plots(records, stats, out / "plots")
    extra = "".join(f" --set '{o}'" for o in overrides) + \
        (f" --duration {duration_s:g}" if duration_s is not None else "")
    replay = f"bench run {scenario_file} --mc-run {{i}} --seed {campaign_seed}{extra}"
    errors = [r for r in records if r.status == "error"]
    audit_bad = [r for r in records if r.audit_mismatch]
    lines = [f"# Monte Carlo campaign: {scenario}", "",
             f"Seed {campaign_seed}; {len(records)} of {n_requested} runs finished"
             f"{' (interrupted)' if interrupted else ''}; {len(errors)} raised; "
             f"{wall_s:.1f} s wall on {workers}.", "",
             "Replay any run with its full log: `" + replay.format(i="I") + "`.", "",
             "## Requirements verification matrix", "",
             "Success rates are over the runs that verified the requirement (passed or "
             "failed); a run that did not reach a check's window (not evaluated, or only "
             "some of the requirement's checks evaluated) is counted under *not verified*, "
             "not as a failure; a run that raised fails every requirement.", "",
             "| requirement | passed | failed | not verified | success rate | "
             "95 % interval (Wilson) |",
             "|---|---|---|---|---|---|"]
    for req, r in stats["requirements"].items():
        lines.append(f"| {req} | {r['passed']} | {r['failed']} | {r['not_verified']} | "
                     f"{_rate_text(r['rate'])} | [{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] |")
    lines += ["", "## Checks", "",
              "| check | threshold | passed | failed | not evaluated | p50 | p95 | p99 | worst |",
              "|---|---|---|---|---|---|---|---|---|"]
    for cid, c in stats["checks"].items():
        worst = c["max"] if c["comparator"] in ("<", "<=") else c["min"]
        lines.append(f"| {cid} | {c['comparator']} {c['threshold']:g} {c['unit']} | "
                     f"{c['passed']} | {c['failed']} | {c['not_verified']} | "
                     f"{_fmt(c.get('p50'))} | {_fmt(c.get('p95'))} | "
                     f"{_fmt(c.get('p99'))} | {_fmt(worst)} |")
    lines += ["", "## Worst runs", ""]
    for cid, c in stats["checks"].items():
        for w in c["worst_runs"][:3]:
            lines.append(f"- {cid}: run {w['run']}, margin {w['margin']:.4g} {c['unit']}: "
                         f"`{replay.format(i=w['run'])}`")
    if errors:
        lines += ["", "## Runs that raised", ""]
        lines += [f"- run {r.index}: {r.error}" for r in errors]
    lines += ["", "## Dispersion audit", "",
              "Values read back from each running simulation are in `runs.csv` "
              "(`applied:` columns) beside the drawn ones (`sampled:`). "
              + (f"**{len(audit_bad)} runs differ**: "
                 + ", ".join(str(r.index) for r in audit_bad) if audit_bad
                 else "All runs match.")]
    if plots:
        lines += ["", "## Distributions", ""] + [f"![{p.stem}](plots/{p.name})" for p in plots]
    (out / "campaign.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    summary = {"scenario": scenario, "scenario_file": scenario_file,
               "campaign_seed": campaign_seed, "overrides": list(overrides),
               "duration_s": duration_s, "replay": replay.format(i="I"),
               "runs_requested": n_requested,
               "runs_finished": len(records), "interrupted": interrupted,
               "runs_raised": len(errors), "audit_mismatches": len(audit_bad),
               "wall_s": wall_s, "workers": workers,
               "requirements": stats["requirements"],
               "checks": stats["checks"]}
    (out / "summary.json").write_text(json.dumps(_finite(summary), indent=2, allow_nan=False,
                                                 default=str), encoding="utf-8")
    return summary
