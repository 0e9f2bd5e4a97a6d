"""Run reports (summary.json, report.md, plots) and `bench check` outputs (JUnit XML, RVM).

Synthetic RunResults with hand-built CheckResults cover the failed / not evaluated / aborted
cases; one real 600 s run of scenarios/gg_tumble_v1.toml covers the path the CLI takes.
"""

from __future__ import annotations

import doctest
import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation
from bench.verify import campaign, report
from bench.verify.campaign import build_rvm, natural_key, write_check_outputs
from bench.verify.checks import CheckResult
from bench.verify.history import History
from bench.verify.report import Window, format_verdict_table, write_run_outputs
from bench.verify.results import RunResult

ROOT = Path(__file__).resolve().parents[1]
GG_TUMBLE = ROOT / "scenarios" / "gg_tumble_v1.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def check(requirement="ADC-2", metric="max_rate_norm", value=0.3, threshold=0.5,
          comparator="<", unit="deg/s", status=None, window="[10800 s, end]") -> CheckResult:
    """A CheckResult by hand: margin and status follow from value (None: not evaluated)."""
    if value is None:
        margin, status = None, status or "not evaluated"
    else:
        margin = threshold - value if comparator in ("<", "<=") else value - threshold
        status = status or ("passed" if margin >= 0 else "failed")
    return CheckResult(requirement=requirement, metric=metric, description=f"{requirement} test",
                       comparator=comparator, threshold=threshold, unit=unit, window=window,
                       value=value, margin=margin, status=status)


def history(n=721, period_s=30.0, full=True) -> History:
    """A 6 h detumble-like history; `full` adds the columns later issues add."""
    h = History()
    rng = np.random.default_rng(7)
    for k in range(n):
        t = k * period_s
        decay = math.exp(-t / 4000.0)
        w = np.radians(5.0) * decay * np.array([math.cos(t / 300), math.sin(t / 300), 0.3])
        sample = {
            "t_s": t,
            "q_eci_body": np.array([1.0, 0.0, 0.0, 0.0]),
            "w_body_radps": w,
            "wheel_speed_radps": np.array([100.0, -50.0, 20.0]) * (1 - decay),
            "h_total_eci_Nms": np.array([0.1, 0.2, 0.05]) * decay,
            "tau_gravity_body_Nm": 4e-7 * np.array([math.sin(t / 900), math.cos(t / 900), 0.0]),
            "tau_rods_body_Nm": 1e-5 * decay * np.array([1.0, -1.0, 0.5]),
            "tau_wheels_body_Nm": np.zeros(3),
            "dipole_cmd_body_Am2": 10.0 * decay * np.array([math.sin(t / 60), 0.0, -1.0]),
            "wheel_torque_cmd_Nm": np.zeros(3),
            "mode": "DETUMBLE" if t < 10800 else ("COARSE" if t < 16000 else "FINE"),
        }
        if full:
            err = np.radians(30.0) * decay + np.radians(0.5) * rng.standard_normal(3)
            sample |= {
                "att_err_321_rad": err,
                "est_err_321_rad": np.radians(0.1) * rng.standard_normal(3),
                "est_sigma_321_rad": np.radians(0.12) * np.ones(3),
                "sun_angle_rad": math.radians(90.0 + 70.0 * math.sin(t / 2800.0)),
                "h_wheels_body_Nms": np.array([0.02, -0.01, 0.005]) * (1 - decay),
            }
        h.append(sample)
    return h


def run_result(name="detumble_v1", status="passed", checks=(), hist=None, reason=None,
               seed=1, sim_s=21600.0) -> RunResult:
    checks = list(checks)
    if status == "passed" and any(c.status == "failed" for c in checks):
        status = "failed"
    return RunResult(
        scenario=name, scenario_file=f"scenarios/{name}.toml", description=f"{name}: test run",
        seed=seed, status=status, abort_reason=reason, sim_s=sim_s, duration_s=21600.0,
        wall_s=2.0, checks=checks, history=History() if hist is None else hist,
        events=[(0.0, "mode", "None -> DETUMBLE"), (10800.0, "mode", "DETUMBLE -> COARSE")],
        out_dir=None, metadata={"epoch_utc": "2026-03-20T12:00:00Z", "git_revision": "abc1234"})


@pytest.fixture(scope="module")
def gg_run() -> RunResult:
    s = load_scenario(GG_TUMBLE, duration_s=600)
    return Simulation(s, str(GG_TUMBLE)).run()


def _linked_files(md: str) -> list[str]:
    return re.findall(r"\]\(([^)]+)\)", md)


def _strict_json(path: Path):
    def no_constant(name):
        raise AssertionError(f"non-standard JSON constant {name} in {path}")
    return json.loads(path.read_text(encoding="utf-8"), parse_constant=no_constant)


# -- one run ----------------------------------------------------------------------------------
def test_run_outputs_of_a_real_run(gg_run, tmp_path):
    paths = write_run_outputs(gg_run, tmp_path)
    assert paths[-1] == tmp_path / "summary.json"  # written last: it marks a finished run
    assert all(p.exists() for p in paths)
    assert not list(tmp_path.rglob("*.tmp"))
    names = {p.name for p in (tmp_path / "plots").iterdir()}
    assert {"rates.png", "wheels.png", "momentum.png", "torques.png", "dipole.png",
            "modes.png"} <= names
    assert {"attitude_error.png", "sun_angle.png"} <= names  # recorded for every run
    # columns this run does not record (no estimator) get no plot
    assert "estimation_error.png" not in names

    summary = _strict_json(tmp_path / "summary.json")
    assert summary["scenario"] == "gg_tumble_v1" and summary["status"] == gg_run.status
    assert len(summary["checks"]) == len(gg_run.checks) == 2
    for c in summary["checks"]:
        assert {"requirement", "value", "threshold", "unit", "passed", "margin"} <= set(c)
        assert isinstance(c["value"], float) and isinstance(c["passed"], bool)

    for png in (tmp_path / "plots").glob("*.png"):
        assert png.read_bytes()[:8] == PNG_MAGIC
        img = imread(png)
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 600
        assert img.std() > 0.01  # not a blank canvas

    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    links = _linked_files(md)
    assert len(links) == len(names)
    for link in links:
        assert not Path(link).is_absolute() and (tmp_path / link).is_file(), link
    # 600 s is too short for the momentum_change check: the 600 s run fails it
    assert f"**{gg_run.status.upper()}**" in md and "2026-03-20T12:00:00Z" in md
    assert "SIM-1" in md and "momentum_change" in md
    assert "× real time" in md


def test_optional_columns_get_their_plots_and_threshold_windows(tmp_path, monkeypatch):
    monkeypatch.setitem(report.METRIC_PLOTS, "max_att_err_per_axis", "attitude_error")
    checks = [check("ADC-2", "max_rate_norm", 0.2, 0.5),
              check("ADC-3", "max_att_err_per_axis", 12.0, 40.0, unit="deg",
                    window="[10800 s, end] in mode COARSE")]
    r = run_result(checks=checks, hist=history(full=True))
    write_run_outputs(r, tmp_path)
    names = {p.stem for p in (tmp_path / "plots").iterdir()}
    assert {"attitude_error", "estimation_error", "sun_angle", "wheels"} <= names
    for png in (tmp_path / "plots").glob("*.png"):
        assert imread(png).shape[2] in (3, 4)
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    for link in _linked_files(md):
        assert (tmp_path / link).is_file()
    assert "| COARSE | 10800 s | 16020 s |" in md  # mode segment table


def test_summary_json_has_null_for_nan_and_inf(tmp_path):
    bad = CheckResult("ADC-2", "max_rate_norm", "nan value", "<", 0.5, "deg/s", "[0 s, end]",
                      float("nan"), float("nan"), "failed")
    r = run_result(status="failed", checks=[bad], hist=history(n=5, full=False))
    r.metadata["note"] = float("inf")
    write_run_outputs(r, tmp_path)
    s = _strict_json(tmp_path / "summary.json")
    assert s["checks"][0]["value"] is None and s["checks"][0]["margin"] is None
    assert s["metadata"]["note"] is None
    text = (tmp_path / "summary.json").read_text()
    assert text.startswith("{\n  \"abort_reason\"")  # indent 2, keys sorted


def test_no_summary_when_the_outputs_do_not_finish(tmp_path, monkeypatch):
    r = run_result(checks=[check()], hist=history(n=5, full=False))
    write_run_outputs(r, tmp_path)
    assert (tmp_path / "summary.json").exists()

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(report, "write_plots", broken)
    with pytest.raises(RuntimeError):
        write_run_outputs(r, tmp_path)
    assert not (tmp_path / "summary.json").exists()  # the stale one is gone: unfinished run


def test_aborted_run_report(tmp_path):
    r = run_result(status="aborted", reason="non-finite state at t = 12 s", sim_s=12.0)
    paths = write_run_outputs(r, tmp_path)
    assert [p.name for p in paths] == ["report.md", "summary.json"]  # no samples, no plots
    md = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "**ABORTED** — non-finite state at t = 12 s" in md
    assert _linked_files(md) == []
    assert _strict_json(tmp_path / "summary.json")["status"] == "aborted"


def test_window_parse_and_mode_spans():
    assert Window.parse("[10800 s, end]") == Window(10800.0, None, None)
    assert Window.parse("something else") is None
    t = np.arange(10.0)
    mode = np.array(["A"] * 3 + ["B"] * 4 + ["A"] * 3, dtype=object)
    assert Window(0.0, None, "B").spans(t, mode) == [(3.0, 7.0)]
    assert Window(1.0, None, "A").spans(t, mode) == [(1.0, 3.0), (7.0, 9.0)]
    assert Window(2.0, 5.0, None).spans(t, mode) == [(2.0, 5.0)]


def test_decimation_keeps_the_peaks():
    t = np.arange(100_000, dtype=float)
    y = np.zeros_like(t)
    y[54_321] = 7.0
    y[12_345] = -3.0
    td, yd = report.decimate(t, y, max_points=1000)
    assert td.size <= 1100 and yd.max() == 7.0 and yd.min() == -3.0
    assert np.all(np.diff(td) >= 0)


# -- terminal table --------------------------------------------------------------------------
def _campaign_results() -> list[RunResult]:
    a = run_result("detumble_v1", checks=[
        check("ADC-2", "max_rate_norm", 0.3, 0.5),
        check("ADC-10", "made_up", 2.0, 1.0, unit="1"),  # failed
        check("FR-1", "mag_samples_with_rods_on", None, 0.0, comparator="<=", unit="1")])
    b = run_result("coarse_v1", status="aborted", reason="non-finite state at t = 5 s",
                   checks=[check("ADC-3", "max_att_err_per_axis", 10.0, 40.0, unit="deg")])
    c = run_result("fine_v1", checks=[check("ADC-4", "max_att_err_per_axis", 1.0, 3.0,
                                            unit="deg")])
    return [a, b, c]


def test_verdict_table_lists_every_requirement_and_aborted_runs():
    results = _campaign_results()
    table = format_verdict_table(results)
    for r in results:
        for c in r.checks:
            assert c.requirement in table
    assert "ABORTED: non-finite state at t = 5 s" in table
    assert "FAILED" in table and "not evaluated" in table
    assert "\033[" not in table
    lines = table.splitlines()
    assert len(lines) == 2 + 5 + 1  # header, rule, 5 checks, 1 aborted run
    col = lines[0].index("verdict")
    assert all(line[col - 2:col] == "  " for line in lines[2:])  # columns line up
    coloured = format_verdict_table(results, color=True)
    assert "\033[1;31m" in coloured and "\033[0m" in coloured


# -- campaign: RVM -------------------------------------------------------------------------------
def test_natural_sort_order():
    ids = ["SIM-1", "ADC-10", "MD-3", "ADC-3.2.2", "ADC-2", "FR-1", "ADC-3.2", "ADC-1",
           "ADC-3", "ADC-4.2", "FR-2", "ADC-3.2.3"]
    assert sorted(ids, key=natural_key) == [
        "ADC-1", "ADC-2", "ADC-3", "ADC-3.2", "ADC-3.2.2", "ADC-3.2.3", "ADC-4.2", "ADC-10",
        "FR-1", "FR-2", "MD-3", "SIM-1"]


def test_rvm_worst_margin_and_verdicts():
    results = [
        run_result("detumble_v1", checks=[
            check("ADC-2", "max_rate_norm", 0.3, 0.5),       # margin 0.2 deg/s
            check("ADC-4.2", "max_est_err", 0.01, 0.5, unit="deg"),  # 36 arcsec margin
            check("ADC-3", "max_att_err_per_axis", 20.0, 40.0, unit="deg"),
            check("ADC-5", "min_sun_angle", None, 15.0, comparator=">", unit="deg")]),
        run_result("detumble_v1", seed=2, checks=[
            check("ADC-2", "max_rate_norm", 0.45, 0.5),      # margin 0.05: the worst
            check("ADC-4.2", "max_est_err", 1780.0, 1800.0, unit="arcsec"),  # 20 arcsec: worse
            check("ADC-3", "max_att_err_per_axis", None, 40.0, unit="deg")]),
        run_result("fine_v1", checks=[
            check("ADC-4", "max_att_err_per_axis", 1.0, 3.0, unit="deg"),
            check("ADC-4", "max_att_err_per_axis", 3.5, 3.0, unit="deg")]),  # failed
        run_result("coarse_v1", status="aborted", reason="boom",
                   checks=[check("ADC-1", "max_att_err_per_axis", 1.0, 40.0, unit="deg")]),
    ]
    rows = {row.requirement: row for row in build_rvm(results)}
    assert list(rows) == ["ADC-1", "ADC-2", "ADC-3", "ADC-4", "ADC-4.2", "ADC-5"]

    adc2 = rows["ADC-2"]
    assert adc2.verdict == "passed" and adc2.n_checks == 2 and adc2.n_passed == 2
    assert adc2.value == pytest.approx(0.45) and adc2.margin == pytest.approx(0.05)
    assert adc2.threshold == 0.5 and adc2.unit == "deg/s" and adc2.scenarios == ["detumble_v1"]
    assert "0.5 deg/s" in adc2.text

    assert rows["ADC-4.2"].unit == "arcsec" and rows["ADC-4.2"].margin == pytest.approx(20.0)
    assert rows["ADC-4"].verdict == "failed" and rows["ADC-4"].value == pytest.approx(3.5)
    assert rows["ADC-3"].verdict == "incomplete"  # one passed, one not evaluated
    assert rows["ADC-5"].verdict == "not evaluated" and rows["ADC-5"].value is None
    # a check that "passed" in an aborted run verifies nothing
    assert rows["ADC-1"].verdict == "not evaluated" and rows["ADC-1"].n_not_evaluated == 1
    assert rows["ADC-1"].value is None and rows["ADC-1"].scenarios == ["coarse_v1"]


def test_rvm_nan_margin_is_the_worst():
    nan = CheckResult("ADC-2", "max_rate_norm", "", "<", 0.5, "deg/s", "[0 s, end]",
                      float("nan"), float("nan"), "failed")
    rows = build_rvm([run_result(checks=[check("ADC-2", value=0.7), nan])])
    assert rows[0].verdict == "failed" and math.isnan(rows[0].value)


def test_requirement_texts_cover_the_design_ids():
    for rid in ("ADC-1", "ADC-2", "ADC-3", "ADC-3.2", "ADC-3.2.2", "ADC-3.2.3", "ADC-4",
                "ADC-4.2", "ADC-4.3", "ADC-5", "FR-1", "FR-2", "MD-3", "SIM-1"):
        assert campaign.REQUIREMENTS[rid]


# -- campaign: files -----------------------------------------------------------------------------
def test_check_outputs_junit_counts_and_rvm(tmp_path):
    results = _campaign_results()
    paths = write_check_outputs(results, tmp_path)
    assert [p.name for p in paths] == ["junit.xml", "rvm.md", "summary.json"]

    root = ET.parse(tmp_path / "junit.xml").getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert [s.get("name") for s in suites] == ["detumble_v1", "coarse_v1", "fine_v1"]
    cases = list(root.iter("testcase"))
    # 3 + (1 check + 1 run error) + 1
    assert len(cases) == int(root.get("tests")) == 6
    assert len(root.findall(".//failure")) == int(root.get("failures")) == 1
    assert len(root.findall(".//skipped")) == int(root.get("skipped")) == 2
    assert len(root.findall(".//error")) == int(root.get("errors")) == 1
    for s in suites:
        assert int(s.get("tests")) == len(s.findall("testcase"))
        assert float(s.get("time")) == pytest.approx(2.0)
        assert all(float(c.get("time")) >= 0 for c in s.findall("testcase"))
    failed = next(c for c in cases if c.find("failure") is not None)
    assert failed.get("name") == "ADC-10 made_up" and failed.get("classname") == "detumble_v1"
    assert "margin -1" in failed.find("failure").get("message")
    error = next(c for c in cases if c.find("error") is not None)
    assert error.get("classname") == "coarse_v1"
    assert "non-finite state" in error.find("error").get("message")

    s = _strict_json(tmp_path / "summary.json")
    assert len(s["runs"]) == 3 and s["totals"]["runs_aborted"] == 1
    assert s["totals"]["status"] == "aborted" and s["totals"]["checks_failed"] == 1
    assert [row["requirement"] for row in s["rvm"]] == ["ADC-2", "ADC-3", "ADC-4", "ADC-10",
                                                        "FR-1"]
    assert {row["requirement"]: row["verdict"] for row in s["rvm"]} == {
        "ADC-2": "passed", "ADC-3": "not evaluated", "ADC-4": "passed", "ADC-10": "failed",
        "FR-1": "not evaluated"}

    rvm = (tmp_path / "rvm.md").read_text(encoding="utf-8")
    body = [line for line in rvm.splitlines() if line.startswith("| ADC-") or
            line.startswith("| FR-")]
    assert [line.split(" | ")[0][2:] for line in body] == ["ADC-2", "ADC-3", "ADC-4", "ADC-10",
                                                           "FR-1"]
    assert "**FAILED**" in rvm and "three-axis" not in rvm  # ADC-1 was not run


def test_check_outputs_of_real_runs_link_reports(gg_run, tmp_path):
    run_dir = tmp_path / "gg_tumble_v1" / "run"
    write_run_outputs(gg_run, run_dir)
    gg_run.out_dir = run_dir
    try:
        write_check_outputs([gg_run], tmp_path / "check")
    finally:
        gg_run.out_dir = None
    rvm = (tmp_path / "check" / "rvm.md").read_text(encoding="utf-8")
    assert "| SIM-1 |" in rvm and "angular momentum change" in rvm
    for link in _linked_files(rvm):
        assert (tmp_path / "check" / link).resolve().is_file(), link
    root = ET.parse(tmp_path / "check" / "junit.xml").getroot()
    n_failed = sum(c.status == "failed" for c in gg_run.checks)
    assert int(root.get("tests")) == 2 and int(root.get("failures")) == n_failed


@pytest.mark.parametrize("module", [report, campaign])
def test_doctests(module):
    assert doctest.testmod(module).failed == 0
