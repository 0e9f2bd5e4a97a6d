"""End-to-end tests of the harness: the `bench` command, outputs, MCAP read-back, Rerun
conversion, determinism, exit codes, and truth/FSW separation (DESIGN §3, §6)."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.scenario.loader import load_scenario
from bench.sim.loop import Simulation
from bench.telemetry.channels import CHANNELS
from bench.telemetry.mcap_log import McapLog
from bench.telemetry.reader import read_mcap

REPO = Path(__file__).resolve().parents[1]
GG = REPO / "scenarios" / "gg_tumble_v1.toml"
RERUN = Path(sys.executable).with_name("rerun")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "gg"
    assert main(["run", str(GG), "--out", str(out), "--duration", "1800", "--quiet"]) == 0
    return out


def test_run_writes_the_documented_outputs(short_run: Path):
    for name in ("telemetry.mcap", "summary.json", "report.md"):
        assert (short_run / name).is_file(), name
    summary = json.loads((short_run / "summary.json").read_text())
    assert summary["status"] == "passed" and summary["sim_s"] == 1800.0
    assert {c["metric"] for c in summary["checks"]} == {"momentum_budget_residual",
                                                        "momentum_change"}
    for c in summary["checks"]:
        assert {"value", "threshold", "unit", "passed"} <= set(c)


def test_mcap_reads_back_the_in_memory_run(short_run: Path):
    """The logged truth equals the recorded samples at the telemetry instants (10 s)."""
    s = load_scenario(GG, duration_s=1800)
    result = Simulation(s, str(GG)).run()
    tm = read_mcap(short_run / "telemetry.mcap")
    assert tm.metadata["scenario"] == "gg_tumble_v1" and "prox1.xml" in tm.attachments
    t_s = (tm["/truth/state"]["t_unix_ns"] - tm["/truth/state"]["t_unix_ns"][0]) / 1e9
    np.testing.assert_array_equal(t_s, np.arange(0, 1801, 10.0))
    h = result.history
    idx = np.searchsorted(h["t_s"], t_s)
    np.testing.assert_array_equal(tm.columns("/truth/state", "r_eci_m"), h["r_eci_m"][idx])
    np.testing.assert_array_equal(tm.columns("/truth/state", "q_eci_body"), h["q_eci_body"][idx])
    np.testing.assert_array_equal(tm.columns("/truth/torques", "gravity_gradient_body_Nm"),
                                  h["tau_gravity_body_Nm"][idx])
    assert set(tm.topics) >= {"/truth/state", "/truth/torques", "/fsw/command", "/fsw/status",
                              "/tf", "/events"}


def test_rerun_mcap_convert_decodes_every_channel_of_a_run(short_run: Path, tmp_path: Path):
    import rerun as rr

    rrd = tmp_path / "run.rrd"
    proc = subprocess.run([str(RERUN), "mcap", "convert", "--disable-raw-fallback",
                           str(short_run / "telemetry.mcap"), "-o", str(rrd)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "ERROR" not in proc.stderr, proc.stderr
    entities = {}
    for chunk in rr.chunk.RrdReader(rrd).stream():
        names = chunk.to_record_batch().schema.names
        assert "McapMessage:data" not in names, f"{chunk.entity_path} fell back to raw bytes"
        entities.setdefault(chunk.entity_path, set()).update(names)
    tm = read_mcap(short_run / "telemetry.mcap")
    for ch in CHANNELS:
        if ch.topic in tm and len(tm[ch.topic]["t_unix_ns"]):  # channels with messages
            assert f"bench.{ch.message}:message" in entities[ch.topic], ch.topic


def test_same_scenario_and_seed_give_identical_telemetry(tmp_path: Path):
    def payloads(out):
        s = load_scenario(GG, duration_s=300)
        with McapLog(out, CHANNELS, {"scenario": "x"}) as log:
            Simulation(s, str(GG)).run(telemetry=log)
        from mcap.reader import make_reader

        with open(out, "rb") as f:
            return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages()]

    a, b = payloads(tmp_path / "a.mcap"), payloads(tmp_path / "b.mcap")
    assert len(a) > 100 and a == b


def test_bad_scenario_exits_2_and_creates_nothing(tmp_path: Path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(GG.read_text().replace("eccentricity", "x").replace(
        "altitude_km = 500.0", "altitude_km = 500.0\neccentricity = 1.2"))
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "orbit.eccentricity" in err[0]
    assert not out.exists()


def test_failed_requirement_exits_1(tmp_path: Path):
    strict = tmp_path / "strict.toml"
    strict.write_text(GG.read_text().replace("threshold = 1.0e-5", "threshold = 1.0e-12"))
    assert main(["run", str(strict), "--out", str(tmp_path / "o"), "--duration", "300",
                 "--quiet"]) == 1
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["status"] == "failed"


def test_a_run_too_short_for_its_checks_says_so(tmp_path: Path, capsys):
    """A 10 min detumble cannot verify ADC-2 (its window starts at 3 h, its settle time's
    threshold is 3 h): exit 0, as nothing failed, but the last line says how many checks
    were not evaluated rather than a bare PASSED."""
    detumble = GG.parent / "coarse_detumble_v1.toml"
    assert main(["run", str(detumble), "--out", str(tmp_path / "o"), "--duration", "600",
                 "--quiet"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert "PASSED (2 of 2 checks not evaluated)" in last, last


def test_interrupted_run_is_aborted_with_a_readable_log(tmp_path: Path):
    s = load_scenario(GG, duration_s=600)

    def interrupt(sim_s, total_s):
        if sim_s >= 100:
            raise KeyboardInterrupt

    with McapLog(tmp_path / "t.mcap", CHANNELS, {}) as log:
        result = Simulation(s, str(GG)).run(interrupt, telemetry=log)
    assert result.status == "aborted" and result.abort_reason == "interrupted"
    assert result.exit_code == 3
    tm = read_mcap(tmp_path / "t.mcap")
    assert tm.complete and len(tm["/truth/state"]["t_unix_ns"]) == 11


def test_a_diverged_state_aborts_the_run(tmp_path: Path, monkeypatch):
    """A plant state gone NaN mid-run (here: poisoned at t = 100 s, in qvel and in qpos)
    aborts the run at the next stop of the steps, before a sensor or a record reads it:
    MuJoCo's automatic reset, which would restart the state from the initial conditions and
    carry on, is disabled in the model."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the cwd
    for field in ("qvel", "qpos"):
        sim = Simulation(load_scenario(GG, duration_s=600), str(GG))

        def poison(sim_s, total_s, sim=sim, field=field):
            if 100.0 <= sim_s < 101.0:
                getattr(sim.plant.data, field)[-1] = np.nan

        result = sim.run(poison)
        assert result.status == "aborted"
        assert result.abort_reason.startswith("non-finite state at t = 10"), result.abort_reason
        assert sim.plant.data.time > 100.0  # not restarted from t = 0


def test_check_writes_summary_junit_and_rvm(tmp_path: Path):
    code = main(["check", str(GG), "--out", str(tmp_path), "--duration", "300", "--quiet"])
    assert code == 0
    for name in ("summary.json", "junit.xml", "rvm.md"):
        assert (tmp_path / name).is_file()
    assert "SIM-1" in (tmp_path / "rvm.md").read_text()


def test_replay_and_export(short_run: Path, tmp_path: Path):
    rrd = tmp_path / "replay.rrd"
    assert main(["replay", str(short_run), "--out", str(rrd)]) == 0
    assert rrd.stat().st_size > 1000
    assert main(["export", str(short_run), "--format", "csv", "--out", str(tmp_path)]) == 0
    header = (tmp_path / "truth_state.csv").read_text().splitlines()[0]
    assert header.startswith("t_unix_ns,t_s,r_eci_m_x")


def test_python_dash_m_bench_help():
    proc = subprocess.run([sys.executable, "-m", "bench", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and "run" in proc.stdout and "check" in proc.stdout


FORBIDDEN = ("mujoco", "bench.sim", "bench.plant", "bench.environment", "bench.hardware",
             "bench.telemetry", "bench.verify")


def test_flight_software_cannot_import_the_plant():
    """Statically: no module under bench/fsw imports mujoco or the truth side. Dynamically:
    importing every bench.fsw module with those imports blocked succeeds."""
    fsw_files = sorted((REPO / "bench" / "fsw").rglob("*.py"))
    assert fsw_files
    for path in fsw_files:
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            for name in names:
                assert not name.startswith(FORBIDDEN), f"{path.name} imports {name}"
    modules = [".".join(p.relative_to(REPO).with_suffix("").parts) for p in fsw_files]
    code = (
        "import sys, importlib\n"
        f"BLOCK = {FORBIDDEN!r}\n"
        "class Blocker:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.startswith(BLOCK):\n"
        "            raise ImportError('flight software imported ' + name)\n"
        "sys.meta_path.insert(0, Blocker())\n"
        f"for m in {modules!r}:\n"
        "    importlib.import_module(m.removesuffix('.__init__'))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
def test_gg_tumble_full_scenario_passes(tmp_path: Path):
    """The README's main scenario over its full 3 h: the momentum budget closes."""
    assert main(["run", str(GG), "--out", str(tmp_path / "full"), "--quiet"]) == 0
