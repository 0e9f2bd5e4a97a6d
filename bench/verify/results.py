"""The result of one run: status, checks, timing, and where its outputs went."""

from dataclasses import dataclass, field
from pathlib import Path

from bench.verify.checks import CheckResult
from bench.verify.history import History

EXIT_PASSED, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_ABORTED = 0, 1, 2, 3


@dataclass
class RunResult:
    scenario: str  # scenario name
    scenario_file: str
    description: str
    seed: int
    status: str  # "passed" | "failed" | "aborted"
    abort_reason: str | None
    sim_s: float  # simulated seconds actually run
    duration_s: float  # simulated seconds asked for
    wall_s: float
    checks: list[CheckResult]
    history: History
    events: list[tuple[float, str, str]]  # (t_s, name, message)
    out_dir: Path | None
    metadata: dict = field(default_factory=dict)  # git revision, versions, epoch, ...

    @property
    def exit_code(self) -> int:
        return {"passed": EXIT_PASSED, "failed": EXIT_FAILED}.get(self.status, EXIT_ABORTED)

    @property
    def speedup(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")

    def summary(self) -> dict:
        return {
            "scenario": self.scenario,
            "scenario_file": self.scenario_file,
            "description": self.description,
            "seed": self.seed,
            "status": self.status,
            "abort_reason": self.abort_reason,
            "sim_s": self.sim_s,
            "duration_s": self.duration_s,
            "wall_s": self.wall_s,
            "speedup": self.speedup,
            "checks": [c.to_dict() for c in self.checks],
            "events": [{"t_s": t, "name": n, "message": m} for t, n, m in self.events],
            "metadata": self.metadata,
        }
