"""Outputs of `bench check` over many runs: the requirements verification matrix (RVM),
``junit.xml`` for CI, and one ``summary.json``.

RVM rules (one row per requirement id, ids sorted naturally: ADC-1, ADC-2, ..., ADC-10,
then the other ids):

- the *worst* check of a requirement is the evaluated check with the smallest margin (margins
  compared in SI when all the requirement's checks share a dimension, else relative to the
  threshold; a NaN margin is the worst); the row reports its value, threshold, margin and
  unit;
- verdict ``passed`` only if every check of the requirement passed; ``failed`` if any check
  failed; ``not evaluated`` if none was evaluated; ``incomplete`` otherwise (some passed, some
  were not evaluated: the requirement is not verified yet);
- a check of an aborted run does not verify anything: it counts as failed if it failed before
  the abort and as not evaluated otherwise (and then is not a candidate for the worst check).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from pathlib import Path

from bench.scenario.units import UNITS
from bench.verify.checks import CheckResult
from bench.verify.report import dumps_json, fmt, md_cell, with_unit, write_atomic
from bench.verify.results import RunResult

# Requirement text: paper Table I as read in DESIGN.md §2 (bracketed values are the paper's
# to-be-reviewed numbers; scenarios carry the thresholds actually checked).
REQUIREMENTS: dict[str, str] = {
    "ADC-1": "The Prox-1 satellite shall be three-axis stabilized.",
    "ADC-2": "Damp body rates to < [0.5] deg/s within 3 h of separation (worst case 5 deg/s "
             "tip-off): max |ω| over [3 h, end] < 0.5 deg/s.",
    "ADC-3": "Coarse attitude control within [40] deg per axis, using torque rods (ADC-3.1).",
    "ADC-3.2": "Coarse attitude determination within [20] deg per axis, using a magnetometer "
               "(ADC-3.2.1).",
    "ADC-3.2.2": "Orbit position knowledge 15 m at 0.5 Hz, from GPS: 95th percentile of the "
                 "onboard navigation position error, at >= 0.5 Hz.",
    "ADC-3.2.3": "Orbit velocity knowledge 0.25 m/s at 0.5 Hz, from GPS: 95th percentile of the "
                 "onboard navigation velocity error, at >= 0.5 Hz.",
    "ADC-4": "Fine attitude control within [3.0] deg per axis, using reaction wheels (ADC-4.1).",
    "ADC-4.2": "Fine attitude determination within [0.5] deg per axis, using a star tracker "
               "(ADC-4.2.1): estimated vs true inertial attitude.",
    "ADC-4.3": "Unit vector from Prox-1 to the CubeSat from the thermal and visible imagers.",
    "ADC-5": "Sun exclusion zone of [15] deg for the imagers, monitored by one sun sensor "
             "(ADC-5.1): the true sun angle to the boresight never below 15 deg.",
    "FR-1": "Flight rule 1: magnetometer readings are not taken while the torque rods are "
            "energised (time sharing).",
    "FR-2": "Flight rule 2: reaction wheels are desaturated with the torque rods.",
    "MD-3": "Proximity operations at 50-200 m from the CubeSat.",
    "SIM-1": "The bench's own physics self-check: angular momentum change equals the integrated "
             "external torque.",
}

VERDICTS = ("passed", "failed", "not evaluated", "incomplete")


def natural_key(requirement: str) -> tuple:
    """Sort key: ADC-* ids first, then the others; numbers compared as numbers.

    >>> sorted(["ADC-10", "SIM-1", "ADC-3.2", "FR-2", "ADC-2", "ADC-3", "adc-1"], key=natural_key)
    ['adc-1', 'ADC-2', 'ADC-3', 'ADC-3.2', 'ADC-10', 'FR-2', 'SIM-1']
    """
    parts = re.split(r"(\d+)", requirement.strip().lower())
    key = tuple(int(p) if i % 2 else p for i, p in enumerate(parts))
    return (0 if key[0].startswith("adc") else 1, key)


def effective_status(run: RunResult, check: CheckResult) -> str:
    """A check's status for verification: a run that aborted verifies nothing it did not fail."""
    return status_for_verification(run.status == "aborted", check.status)


def status_for_verification(run_aborted: bool, check_status: str) -> str:
    """`effective_status` on the bare statuses (for records that are not `RunResult`s)."""
    if run_aborted and check_status != "failed":
        return "not evaluated"
    return check_status


def requirement_verdict(statuses: list[str]) -> str:
    """The verdict of a requirement from its checks' (effective) statuses (module docstring):
    failed if one failed, passed if all passed, not evaluated if none was, else incomplete."""
    n_pass = statuses.count("passed")
    if "failed" in statuses:
        return "failed"
    if n_pass == len(statuses):
        return "passed"
    return "not evaluated" if n_pass == 0 else "incomplete"


@dataclass(frozen=True)
class RvmRow:
    requirement: str
    text: str
    scenarios: list[str]  # scenario names whose checks cover the requirement, sorted
    n_checks: int
    n_passed: int
    n_failed: int
    n_not_evaluated: int
    verdict: str  # one of VERDICTS
    # the worst (smallest-margin) evaluated check; None when none was evaluated
    worst_scenario: str | None
    metric: str | None
    value: float | None
    comparator: str | None
    threshold: float | None
    margin: float | None
    unit: str | None

    def to_dict(self) -> dict:
        return asdict(self)


def _margin_key(c: CheckResult, same_dimension: bool) -> float:
    if math.isnan(c.margin):  # a non-finite measurement is the worst case there is
        return -math.inf
    unit = UNITS.get(c.unit)
    if same_dimension and unit is not None:
        return c.margin * unit[1]
    return c.margin / abs(c.threshold) if c.threshold else c.margin


def build_rvm(results: list[RunResult]) -> list[RvmRow]:
    """The requirements verification matrix of a set of runs (rules in the module docstring)."""
    by_req: dict[str, list[tuple[RunResult, CheckResult, str]]] = {}
    for r in results:
        for c in r.checks:
            by_req.setdefault(c.requirement, []).append((r, c, effective_status(r, c)))
    rows = []
    for req in sorted(by_req, key=natural_key):
        entries = by_req[req]
        statuses = [s for _, _, s in entries]
        n_pass, n_fail = statuses.count("passed"), statuses.count("failed")
        n_ne = len(statuses) - n_pass - n_fail
        verdict = requirement_verdict(statuses)
        evaluated = [(r, c) for r, c, s in entries
                     if s != "not evaluated" and c.margin is not None and c.value is not None]
        dims = {UNITS.get(c.unit, (c.unit, 1.0))[0] for _, c in evaluated}
        worst = min(evaluated, key=lambda rc: _margin_key(rc[1], len(dims) == 1), default=None)
        wr, wc = worst if worst else (None, None)
        rows.append(RvmRow(
            requirement=req, text=REQUIREMENTS.get(req, ""),
            scenarios=sorted({r.scenario for r, _, _ in entries}), n_checks=len(entries),
            n_passed=n_pass, n_failed=n_fail, n_not_evaluated=n_ne, verdict=verdict,
            worst_scenario=wr.scenario if wr else None, metric=wc.metric if wc else None,
            value=wc.value if wc else None, comparator=wc.comparator if wc else None,
            threshold=wc.threshold if wc else None, margin=wc.margin if wc else None,
            unit=wc.unit if wc else None))
    return rows


def totals(results: list[RunResult], rvm: list[RvmRow]) -> dict:
    """Counts of runs, checks and requirements by outcome, and the campaign status."""
    statuses = [r.status for r in results]
    checks = [c.status for r in results for c in r.checks]
    status = "aborted" if "aborted" in statuses else "failed" if "failed" in statuses else "passed"
    return {
        "status": status,
        "runs": len(results),
        "runs_passed": statuses.count("passed"),
        "runs_failed": statuses.count("failed"),
        "runs_aborted": statuses.count("aborted"),
        "checks": len(checks),
        "checks_passed": checks.count("passed"),
        "checks_failed": checks.count("failed"),
        "checks_not_evaluated": checks.count("not evaluated"),
        "requirements": len(rvm),
        **{f"requirements_{v.replace(' ', '_')}": sum(row.verdict == v for row in rvm)
           for v in VERDICTS},
    }


# -- JUnit XML ---------------------------------------------------------------------------------
def _suite_names(results: list[RunResult]) -> list[str]:
    """Scenario names, with the seed added where one scenario ran more than once."""
    counts: dict[str, int] = {}
    for r in results:
        counts[r.scenario] = counts.get(r.scenario, 0) + 1
    names, seen = [], {}
    for r in results:
        name = r.scenario if counts[r.scenario] == 1 else f"{r.scenario} (seed {r.seed})"
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name} #{seen[name]}")
    return names


def _check_line(c: CheckResult) -> str:
    return (f"{c.requirement} {c.metric} = {with_unit(fmt(c.value), c.unit)}, required "
            f"{with_unit(f'{c.comparator} {fmt(c.threshold)}', c.unit)} "
            f"(margin {fmt(c.margin)}) over {c.window}")


def build_junit(results: list[RunResult]) -> ET.ElementTree:
    """One <testsuite> per run (named by scenario), one <testcase> per check.

    A failed check gets <failure>, a not-evaluated one <skipped>, an aborted run an extra
    testcase "run" with <error> (its checks that did not fail are skipped: they verify
    nothing). A suite's time is the run's wall time, split evenly over its testcases.
    """
    root = ET.Element("testsuites", name="bench check")
    n_tests = n_fail = n_err = n_skip = 0
    wall = 0.0
    for r, suite_name in zip(results, _suite_names(results), strict=True):
        n_cases = len(r.checks) + (r.status == "aborted")
        case_time = r.wall_s / n_cases if n_cases else 0.0
        suite = ET.SubElement(root, "testsuite", name=suite_name)
        props = ET.SubElement(suite, "properties")
        for k, v in (("scenario_file", r.scenario_file), ("seed", r.seed), ("status", r.status),
                     ("sim_s", f"{r.sim_s:g}"), ("duration_s", f"{r.duration_s:g}"),
                     *sorted((str(k), v) for k, v in r.metadata.items())):
            ET.SubElement(props, "property", name=str(k), value=str(v))
        fails = errs = skips = 0
        for c in r.checks:
            case = ET.SubElement(suite, "testcase", name=f"{c.requirement} {c.metric}",
                                 classname=r.scenario, time=f"{case_time:.3f}")
            status = effective_status(r, c)
            if status == "failed":
                fails += 1
                el = ET.SubElement(case, "failure", message=_check_line(c), type="failed")
                el.text = f"{c.description}\n{_check_line(c)}"
            elif status == "not evaluated":
                skips += 1
                why = "run aborted" if r.status == "aborted" and c.status != "not evaluated" \
                    else f"no samples in the window {c.window}"
                ET.SubElement(case, "skipped", message=f"not evaluated: {why}")
        if r.status == "aborted":
            errs += 1
            case = ET.SubElement(suite, "testcase", name="run", classname=r.scenario,
                                 time=f"{case_time:.3f}")
            reason = r.abort_reason or "no reason given"
            el = ET.SubElement(case, "error", message=f"aborted: {reason}", type="aborted")
            el.text = (f"run aborted after {r.sim_s:g} s of {r.duration_s:g} s simulated: "
                       f"{reason}")
        if r.out_dir is not None:
            ET.SubElement(suite, "system-out").text = f"outputs: {r.out_dir}"
        suite.set("tests", str(n_cases))
        suite.set("failures", str(fails))
        suite.set("errors", str(errs))
        suite.set("skipped", str(skips))
        suite.set("time", f"{r.wall_s:.3f}")
        n_tests += n_cases
        n_fail += fails
        n_err += errs
        n_skip += skips
        wall += r.wall_s
    for k, v in (("tests", n_tests), ("failures", n_fail), ("errors", n_err),
                 ("skipped", n_skip), ("time", f"{wall:.3f}")):
        root.set(k, str(v))
    ET.indent(root)
    return ET.ElementTree(root)


# -- rvm.md --------------------------------------------------------------------------------------
_CMP = {"<": "<", "<=": "≤", ">": ">", ">=": "≥"}
_VERDICT_MD = {"passed": "passed", "failed": "**FAILED**", "not evaluated": "*not evaluated*",
               "incomplete": "*incomplete*"}


def _run_link(r: RunResult, base: Path) -> str:
    if r.out_dir is None:
        return md_cell(r.scenario)
    report = Path(r.out_dir) / "report.md"
    try:
        rel = Path(os.path.relpath(report, base)).as_posix()
    except ValueError:  # another drive (Windows)
        return md_cell(r.scenario)
    return f"[{md_cell(r.scenario)}]({rel})"


def render_rvm(results: list[RunResult], rvm: list[RvmRow], out_dir: Path) -> str:
    t = totals(results, rvm)
    lines = ["# Requirements verification matrix", "",
             f"> **{t['status'].upper()}** — {t['runs']} runs ({t['runs_passed']} passed, "
             f"{t['runs_failed']} failed, {t['runs_aborted']} aborted); {t['requirements']} "
             f"requirements ({t['requirements_passed']} passed, {t['requirements_failed']} "
             f"failed, {t['requirements_not_evaluated']} not evaluated, "
             f"{t['requirements_incomplete']} incomplete).", "",
             "| requirement | text | verified by | worst check | value | threshold | margin | "
             "unit | checks passed | verdict |",
             "|---|---|---|---|---:|---|---:|---|---:|---|"]
    for row in rvm:
        thr = "—" if row.threshold is None else \
            f"{_CMP.get(row.comparator, row.comparator)} {fmt(row.threshold)}"
        worst = "—" if row.metric is None else f"{row.worst_scenario}: `{row.metric}`"
        lines.append("| " + " | ".join(md_cell(x) for x in (
            row.requirement, row.text or "—", ", ".join(row.scenarios), worst, fmt(row.value),
            thr, fmt(row.margin), row.unit or "—", f"{row.n_passed}/{row.n_checks}",
            _VERDICT_MD[row.verdict])) + " |")
    if not rvm:
        lines.append("| — | no checks ran | | | | | | | | |")
    lines += ["", "Worst check: the smallest margin among the requirement's evaluated checks "
              "(positive margin: requirement met). A requirement passes only if every check of "
              "it passed; checks of aborted runs verify nothing.", "", "## Runs", "",
              "| scenario | seed | status | simulated | wall | checks (passed/total) | note |",
              "|---|---:|---|---:|---:|---:|---|"]
    for r in results:
        n_ok = sum(c.status == "passed" for c in r.checks)
        note = (r.abort_reason or "") if r.status == "aborted" else ""
        status = _VERDICT_MD.get(r.status, f"**{r.status.upper()}**")
        lines.append("| " + " | ".join((
            _run_link(r, out_dir), str(r.seed), status, f"{r.sim_s:g} s", f"{r.wall_s:.3g} s",
            f"{n_ok}/{len(r.checks)}", md_cell(note))) + " |")
    return "\n".join(lines) + "\n"


def write_check_outputs(results: list[RunResult], out_dir: Path) -> list[Path]:
    """Write junit.xml, rvm.md, then summary.json (last, atomically); return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = out_dir / "summary.json"
    summary.unlink(missing_ok=True)
    rvm = build_rvm(results)
    junit = out_dir / "junit.xml"
    tmp = junit.with_name(f".{junit.name}.tmp")
    build_junit(results).write(tmp, encoding="utf-8", xml_declaration=True)
    os.replace(tmp, junit)
    rvm_md = write_atomic(out_dir / "rvm.md", render_rvm(results, rvm, out_dir))
    runs = [r.summary() | {"out_dir": None if r.out_dir is None else str(r.out_dir)}
            for r in results]
    write_atomic(summary, dumps_json({"runs": runs, "rvm": [row.to_dict() for row in rvm],
                                      "totals": totals(results, rvm)}))
    return [junit, rvm_md, summary]
