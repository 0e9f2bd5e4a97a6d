"""A campaign's outputs: per-run table (CSV), statistics per check and per requirement
(success rate with a Wilson 95 % interval, percentiles), histograms/CDFs (PNG), the worst
runs with the command that replays each, `campaign.md` and `summary.json` (written last)."""

import csv
import json
import math
from pathlib import Path

import numpy as np

from bench.montecarlo.runner import RunRecord

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927; Agresti & Coull 1998).

    >>> [round(x, 4) for x in wilson_interval(10, 10)]
    [0.7225, 1.0]
    """
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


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
    """Per check: n, passed, rate, Wilson 95 % CI, p50/p95/p99/min/max; per requirement: a run
    passes the requirement when every check of that requirement passed (errors count as
    failures)."""
    per_check: dict[str, dict] = {}
    for r in records:
        for c in r.checks:
            d = per_check.setdefault(_check_id(c), {"requirement": c["requirement"],
                                                    "metric": c["metric"], "unit": c["unit"],
                                                    "comparator": c["comparator"],
                                                    "threshold": c["threshold"], "values": [],
                                                    "passed": 0, "n": 0, "runs": []})
            d["n"] += 1
            d["passed"] += c["status"] == "passed"
            v = c["value"]
            if isinstance(v, (int, float)) and math.isfinite(v):
                d["values"].append(float(v))
            d["runs"].append((r.index, c.get("margin")))
    out_checks = {}
    for cid, d in per_check.items():
        vals = np.array(d["values"])
        lo, hi = wilson_interval(d["passed"], d["n"])
        pct = {f"p{q}": float(np.percentile(vals, q)) for q in (50, 95, 99)} if len(vals) else {}
        worst = sorted((m, i) for i, m in d["runs"] if isinstance(m, (int, float))
                       and math.isfinite(m))[:5]
        out_checks[cid] = {k: d[k] for k in ("requirement", "metric", "unit", "comparator",
                                             "threshold", "n", "passed")} | {
            "rate": d["passed"] / d["n"] if d["n"] else math.nan, "ci95": [lo, hi],
            "min": float(vals.min()) if len(vals) else None,
            "max": float(vals.max()) if len(vals) else None, **pct,
            "worst_runs": [{"run": i, "margin": m} for m, i in worst]}
    reqs = sorted({c["requirement"] for c in out_checks.values()})
    out_reqs = {}
    for req in reqs:
        n = len(records)
        ok = sum(1 for r in records if r.status != "error" and r.checks and all(
            c["status"] == "passed" for c in r.checks if c["requirement"] == req))
        lo, hi = wilson_interval(ok, n)
        out_reqs[req] = {"n": n, "passed": ok, "rate": ok / n if n else math.nan,
                         "ci95": [lo, hi],
                         "checks": [cid for cid, c in out_checks.items()
                                    if c["requirement"] == req]}
    return {"checks": out_checks, "requirements": out_reqs}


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
             "| requirement | runs passed | success rate | 95 % interval (Wilson) |",
             "|---|---|---|---|"]
    for req, r in stats["requirements"].items():
        lines.append(f"| {req} | {r['passed']}/{r['n']} | {r['rate']:.3f} | "
                     f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] |")
    lines += ["", "## Checks", "",
              "| check | threshold | passed | p50 | p95 | p99 | worst |",
              "|---|---|---|---|---|---|---|"]
    for cid, c in stats["checks"].items():
        worst = c["max"] if c["comparator"] in ("<", "<=") else c["min"]
        lines.append(f"| {cid} | {c['comparator']} {c['threshold']:g} {c['unit']} | "
                     f"{c['passed']}/{c['n']} | {_fmt(c.get('p50'))} | {_fmt(c.get('p95'))} | "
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
