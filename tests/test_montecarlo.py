"""Monte Carlo campaigns (bench/montecarlo): reproducible draws, dispersions that really reach
the simulation (read back from MuJoCo and the device objects, and visible in the dynamics),
runs that raise recorded without stopping the campaign, the local pool and the Dask path on
a two-worker LocalCluster giving the same results, and the campaign outputs."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from bench.cli import main
from bench.intervals import wilson_interval
from bench.montecarlo.audit import audit, mismatches
from bench.montecarlo.dispersions import load_run, run_spec
from bench.montecarlo.runner import run_campaign, run_case
from bench.scenario.errors import ScenarioError
from bench.scenario.loader import load_raw, load_scenario
from bench.sim.loop import Simulation

REPO = Path(__file__).resolve().parents[1]
GG = REPO / "scenarios" / "gg_tumble_v1.toml"

DISPERSIONS = [
    {"key": "spacecraft.inertia_kgm2", "distribution": "uniform", "low": -0.1, "high": 0.1,
     "apply": "scale"},
    {"key": "attitude.rate_body_deg_s", "distribution": "normal", "sigma": 1.0, "apply": "add"},
    {"key": "environment.residual_dipole_Am2", "distribution": "truncated_normal",
     "sigma": 0.5, "low": -1.0, "high": 1.0},
    {"key": "attitude.euler321_deg", "distribution": "uniform", "low": [-10, -10, -10],
     "high": [10, 10, 10]},
]


def _scenario(tmp_path: Path, dispersions=DISPERSIONS, duration_s=60.0, **extra) -> Path:
    raw = load_raw(GG)
    raw["time"]["duration_s"] = duration_s
    raw["checks"] = [c for c in raw["checks"] if c["metric"] == "momentum_budget_residual"]
    raw["spacecraft"] = {"inertia_kgm2": [3.78, 3.80, 1.21]}
    raw["environment"]["residual_dipole_Am2"] = [0.0, 0.0, 0.0]
    raw["dispersions"] = dispersions
    raw.update(extra)
    path = tmp_path / "mc_test_v1.toml"
    path.write_text(tomli_w.dumps(raw), encoding="utf-8")
    return path


def test_draws_are_reproducible_per_campaign_seed_and_run_index(tmp_path):
    path = _scenario(tmp_path)
    s = load_scenario(path)
    a, b = run_spec(path, s, 7, 3), run_spec(path, s, 7, 3)
    assert a == b
    assert run_spec(path, s, 7, 4).overrides != a.overrides
    assert run_spec(path, s, 8, 3).overrides != a.overrides
    assert run_spec(path, s, 7, 4).seed != a.seed  # sensor noise differs between runs too
    lo, hi = np.array(s.spacecraft.inertia_kgm2) * 0.9, np.array(s.spacecraft.inertia_kgm2) * 1.1
    for i in range(50):
        spec = run_spec(path, s, 1, i)
        J = np.array(spec.sampled["spacecraft.inertia_kgm2"])
        assert np.all((lo <= J) & (J <= hi))
        assert np.all(np.abs(spec.sampled["environment.residual_dipole_Am2"]) <= 1.0)


def test_dispersion_distributions_match_their_moments(tmp_path):
    """2,000 draws: uniform mean/variance (b−a)²/12, normal σ, truncated normal inside its
    bounds with the variance of scipy's truncnorm (Johnson, Kotz & Balakrishnan 1994)."""
    from scipy.stats import truncnorm

    path = _scenario(tmp_path)
    s = load_scenario(path)
    draws = [run_spec(path, s, 2, i).sampled for i in range(2000)]
    J = np.array([d["spacecraft.inertia_kgm2"] for d in draws]) / np.array([3.78, 3.80, 1.21])
    assert abs(J.mean() - 1.0) < 0.005 and abs(J.std() - 0.2 / math.sqrt(12)) < 0.003
    w = np.array([d["attitude.rate_body_deg_s"] for d in draws]) - np.array([3.0, 2.5, -2.9])
    assert abs(w.std() - 1.0) < 0.05
    m = np.array([d["environment.residual_dipole_Am2"] for d in draws])
    assert abs(m.std() - truncnorm.std(-2, 2, scale=0.5)) < 0.02


def test_dispersed_values_reach_the_simulation_and_change_the_dynamics(tmp_path):
    """Read back from MuJoCo (composite inertia), the plant's initial state and the
    environment stage; and two runs that differ only in the dispersed inertia fly
    differently (the rate after 60 s of gravity-gradient torque)."""
    path = _scenario(tmp_path, dispersions=DISPERSIONS[:1])
    rates = []
    for index in (0, 1):
        s, spec = load_run(path, 5, index)
        sim = Simulation(s, str(path))
        applied = audit(sim, spec.sampled)
        assert mismatches(spec.sampled, applied) == []
        J = np.array(applied["spacecraft.inertia_kgm2"])
        assert np.allclose(J, spec.sampled["spacecraft.inertia_kgm2"], rtol=1e-9)
        r = sim.run()
        rates.append(r.history["w_body_radps"][-1])
    assert np.linalg.norm(rates[0] - rates[1]) > 1e-6  # rad/s: the inertia changed the flight
    # the audit is not an echo of the draw: a value that did not land is caught
    spec_bad = dict(spec.sampled)
    spec_bad["spacecraft.inertia_kgm2"] = [4.0, 4.0, 1.0]
    assert mismatches(spec_bad, applied) == ["spacecraft.inertia_kgm2"]


def test_all_dispersed_keys_are_read_back(tmp_path):
    path = _scenario(tmp_path)
    s, spec = load_run(path, 3, 2)
    sim = Simulation(s, str(path))
    applied = audit(sim, spec.sampled)
    assert mismatches(spec.sampled, applied) == [], (spec.sampled, applied)


@pytest.mark.parametrize("bad, where", [
    ({"key": "attitude.no_such_key", "distribution": "uniform", "low": 0, "high": 1},
     "dispersions[0].key"),
    ({"key": "attitude.rate_body_deg_s", "distribution": "uniform", "low": 1, "high": 0},
     "dispersions[0].low"),
    ({"key": "attitude.rate_body_deg_s", "distribution": "normal"}, "dispersions[0].sigma"),
    ({"key": "orbit.inclination_deg", "distribution": "gamma", "low": 0, "high": 1},
     "dispersions[0].distribution"),
    ({"key": "spacecraft.com_offset_m", "distribution": "normal", "sigma": 0.01,
      "apply": "add"}, "dispersions[0].apply"),  # no nominal written in the file
    ({"key": "rates.record_period_s", "distribution": "uniform", "low": 1, "high": 2},
     "dispersions[0].key"),  # a key the bench cannot read back from the simulation
])
def test_bad_dispersions_are_scenario_errors(tmp_path, bad, where):
    path = _scenario(tmp_path, dispersions=[bad])
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.key == where, str(info.value)


def test_a_run_that_raises_is_recorded_and_the_campaign_goes_on(tmp_path):
    """Eccentricity drawn in [0, 0.15) at a 500 km mean altitude: draws above ~0.07 put the
    perigee inside the Earth and the loader rejects them (a recorded error naming the key,
    with the draw kept), the others fly."""
    path = _scenario(tmp_path, dispersions=[{"key": "orbit.eccentricity",
                                             "distribution": "uniform", "low": 0.0,
                                             "high": 0.15}])
    records = [run_case(str(path), 0, i, (), 10.0) for i in range(8)]
    errors = [r for r in records if r.status == "error"]
    flown = [r for r in records if r.status != "error"]
    assert errors and flown
    assert all("orbit" in r.error for r in errors), [r.error for r in errors]
    assert all(r.sampled["orbit.eccentricity"] > 0.05 for r in errors)
    assert all(r.sampled["orbit.eccentricity"] < 0.08 for r in flown)


@pytest.mark.slow
def test_local_pool_and_dask_local_cluster_give_the_same_runs(tmp_path):
    """CI's Dask path: a two-worker LocalCluster on loopback runs the same campaign as the
    local process pool, bit for bit in the metrics."""
    from distributed import LocalCluster

    path = _scenario(tmp_path)
    local, interrupted = run_campaign(str(path), 4, 11, workers=2, duration_s=30.0)
    assert not interrupted and [r.index for r in local] == [0, 1, 2, 3]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        remote, _ = run_campaign(str(path), 4, 11, dask_address=cluster.scheduler_address,
                                 duration_s=30.0)
    for a, b in zip(local, remote, strict=True):
        assert a.status == b.status and a.seed == b.seed and a.sampled == b.sampled
        assert [c["value"] for c in a.checks] == [c["value"] for c in b.checks]


def test_cli_campaign_outputs(tmp_path, capsys):
    path = _scenario(tmp_path, duration_s=20.0)
    out = tmp_path / "campaign"
    code = main(["montecarlo", str(path), "-n", "3", "--workers", "1", "--seed", "4",
                 "--out", str(out), "--quiet"])
    assert code in (0, 1)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs_finished"] == 3 and summary["audit_mismatches"] == 0
    req = summary["requirements"]["SIM-1"]
    assert req["n"] == 3 and req["passed"] + req["failed"] + req["not_verified"] == 3
    assert req["ci95"] == pytest.approx(list(wilson_interval(req["passed"],
                                                             req["passed"] + req["failed"])))
    rows = (out / "runs.csv").read_text().splitlines()
    assert len(rows) == 4 and "applied:spacecraft.inertia_kgm2" in rows[0]
    md = (out / "campaign.md").read_text()
    assert "--mc-run" in md and "Requirements verification matrix" in md
    assert list((out / "plots").glob("*.png"))
    # the replay command reproduces a run of the campaign
    code = main(["run", str(path), "--mc-run", "1", "--seed", "4", "--out",
                 str(tmp_path / "replay"), "--quiet"])
    replay = json.loads((tmp_path / "replay" / "summary.json").read_text())
    row = next(r for r in rows[1:] if r.startswith("1,"))
    assert str(replay["seed"]) == row.split(",")[1]


def _check(requirement, metric, status, value=1.0):
    return {"requirement": requirement, "metric": metric, "value": value, "threshold": 2.0,
            "unit": "deg", "comparator": "<", "margin": None if value is None else 2.0 - value,
            "status": status}


def test_campaign_statistics_leave_unverified_runs_out_of_the_rate():
    """The matrix rules of `bench check` (bench/verify/campaign.py), run by run, on hand-made
    records: A has two checks, B one. Run 0 passes both; run 1 fails A's first check; run 2
    flew too short for A's second check (not evaluated: A incomplete, not verified) and
    passes B; run 3 aborted (status error) after passing its checks, which then verify
    nothing, and fails every requirement as a run that raised; run 4 raised before flying
    (no checks). So A: 1 passed, 3 failed, 1 not verified; B: 2 passed, 2 failed, 1 not
    verified (run 1 has no B check: B not evaluated there). Expected counts by those rules;
    the intervals from `wilson_interval` (tested here against Agresti & Coull)."""
    from bench.montecarlo.report import statistics
    from bench.montecarlo.runner import RunRecord

    def run(i, status, checks):
        return RunRecord(index=i, status=status, checks=checks)

    records = [
        run(0, "passed", [_check("A", "x", "passed"), _check("A", "y", "passed"),
                          _check("B", "z", "passed")]),
        run(1, "failed", [_check("A", "x", "failed", 3.0), _check("A", "y", "passed")]),
        run(2, "passed", [_check("A", "x", "passed"), _check("A", "y", "not evaluated", None),
                          _check("B", "z", "passed")]),
        run(3, "error", [_check("A", "x", "passed"), _check("A", "y", "passed"),
                         _check("B", "z", "passed")]),
        run(4, "error", []),
    ]
    stats = statistics(records)
    a, b = stats["requirements"]["A"], stats["requirements"]["B"]
    assert (a["n"], a["passed"], a["failed"], a["not_verified"]) == (5, 1, 3, 1)
    assert (b["n"], b["passed"], b["failed"], b["not_verified"]) == (5, 2, 2, 1)
    assert a["rate"] == pytest.approx(1 / 4) and b["rate"] == pytest.approx(2 / 4)
    assert a["ci95"] == pytest.approx(list(wilson_interval(1, 4)))
    assert b["ci95"] == pytest.approx(list(wilson_interval(2, 4)))
    # per check: the aborted run's passed checks and the short run's are not evaluated,
    # and only evaluated values enter the percentiles and the worst runs
    x, y = stats["checks"]["A x"], stats["checks"]["A y"]
    assert (x["passed"], x["failed"], x["not_verified"]) == (2, 1, 1)
    assert (y["passed"], y["failed"], y["not_verified"]) == (2, 0, 2)
    assert x["max"] == 3.0 and [w["run"] for w in x["worst_runs"]] == [1, 0, 2]
    assert stats["checks"]["B z"]["rate"] == pytest.approx(1.0)


def test_wilson_interval_reference_values():
    """Agresti & Coull 1998, Table 1 style check: x = 0, n = 10 gives [0, 0.2775];
    x = 5, n = 10 gives [0.2366, 0.7634]."""
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)


@pytest.mark.parametrize("argv", [["-n", "2", "--seed", "-1"], ["-n", "0"],
                                  ["-n", "2", "--workers", "0"]])
def test_cli_bad_campaign_arguments_exit_2(tmp_path, capsys, argv):
    path = _scenario(tmp_path)
    assert main(["montecarlo", str(path), *argv, "--out", str(tmp_path / "c")]) == 2
    assert "error:" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_replay_command_carries_the_campaign_overrides(tmp_path):
    path = _scenario(tmp_path, duration_s=20.0)
    out = tmp_path / "c"
    main(["montecarlo", str(path), "-n", "1", "--workers", "1", "--out", str(out), "--quiet",
          "--set", "orbit.altitude_km=550", "--duration", "10"])
    summary = json.loads((out / "summary.json").read_text())
    assert "--set 'orbit.altitude_km=550'" in summary["replay"]
    assert "--duration 10" in summary["replay"]
