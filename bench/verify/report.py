"""The human and machine outputs of one run: ``summary.json``, ``report.md`` and PNG plots.

`write_run_outputs` fills a run's output directory::

    out_dir/
      plots/rates.png, momentum.png, ...   one figure per quantity recorded
      report.md                            status, run facts, verdicts, timeline, plots
      summary.json                         RunResult.summary(), written last and atomically

``summary.json`` marks a finished run: a directory without it is an unfinished run (DESIGN §6,
logs stay readable if a run is interrupted). `format_verdict_table` is the terminal view of
one or many runs.

Units: everything in the History is SI (DESIGN §4); the conversion to degrees, deg/s, rpm,
µN m and minutes/hours happens here, once, on the way to the axes. Plots are drawn with
`matplotlib.figure.Figure` directly (no pyplot, no global state, no display needed).

A check's window is shaded on the plot of the quantity its metric measures (`METRIC_PLOTS`);
a metric missing from that dict simply gets no shading. Add new metrics there.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from bench.scenario.units import UNITS
from bench.verify.checks import CheckResult
from bench.verify.history import History
from bench.verify.results import RunResult

DEG = 180.0 / math.pi  # rad -> deg
RPM = 60.0 / (2.0 * math.pi)  # rad/s -> rpm
SUN_EXCLUSION_DEG = 15.0  # ADC-5 (DESIGN §2)
WHEEL_CAPACITY_NMS = 0.1  # paper Table X: 0.1 N m s per wheel
# Per plotted line; longer series are min/max decimated (peaks kept). 3,000 points are 1,500
# buckets across a panel ~950 px wide: each pixel column still holds its samples' extremes,
# and Agg draws the plots in half the time of 20,000 points (a 3 h run at 1 s records 10,801)
MAX_POINTS = 3_000

# metric name -> the plot (file stem under plots/) whose quantity it measures
METRIC_PLOTS: dict[str, str] = {
    "max_rate_norm": "rates",
    "detumble_time": "rates",
    "momentum_budget_residual": "momentum",
    "momentum_change": "momentum",
    "max_abs_attitude_error": "attitude_error",
    "max_abs_estimation_error": "estimation_error",
    "min_sun_angle": "sun_angle",
}

_AXES = ("x", "y", "z")
_EULER = ("roll", "pitch", "yaw")
_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_WINDOW_COLORS = ("tab:orange", "tab:purple", "tab:cyan", "tab:olive", "tab:pink", "tab:brown")


# -- numbers and JSON ------------------------------------------------------------------------
def fmt(value: float | None, digits: int = 4) -> str:
    """A number with `digits` significant digits; '—' for None or NaN.

    >>> fmt(0.123456), fmt(12345.6), fmt(None), fmt(-2.5e-7)
    ('0.1235', '1.235e+04', '—', '-2.5e-07')
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.{digits}g}"


def with_unit(text: str, unit: str) -> str:
    """`text` followed by its unit; the dimensionless unit "1" is not written.

    >>> with_unit("0.5", "deg/s"), with_unit("3", "1")
    ('0.5 deg/s', '3')
    """
    return text if unit in ("1", "") else f"{text} {unit}"


def json_safe(obj):
    """`obj` with NaN/inf turned into None, numpy values into Python ones, paths into str.

    >>> json_safe({"a": float("nan"), "b": [1.0, float("inf")], "c": np.float64(2.0)})
    {'a': None, 'b': [1.0, None], 'c': 2.0}
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps_json(obj) -> str:
    """Strict JSON (no NaN), indent 2, keys sorted so that files diff cleanly."""
    return json.dumps(json_safe(obj), indent=2, sort_keys=True, allow_nan=False,
                      ensure_ascii=False) + "\n"


def write_atomic(path: Path, text: str) -> Path:
    """Write `text` to `path` through a temporary name and `os.replace` (all or nothing)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


# -- check windows -----------------------------------------------------------------------------
_WINDOW_RE = re.compile(
    r"^\[(?P<lo>[^ ,]+) s, (?:(?P<hi>[^ ,]+) s|end)\](?: in mode (?P<mode>.+))?$")


@dataclass(frozen=True)
class Window:
    """A check's window, parsed back from `CheckResult.window` ("[10800 s, end] in mode X")."""

    from_s: float
    to_s: float | None
    mode: str | None

    @classmethod
    def parse(cls, text: str) -> Window | None:
        """None when the text is not in the form `bench.verify.checks` writes.

        >>> Window.parse("[10800 s, end] in mode FINE")
        Window(from_s=10800.0, to_s=None, mode='FINE')
        >>> Window.parse("[0 s, 600 s]")
        Window(from_s=0.0, to_s=600.0, mode=None)
        """
        m = _WINDOW_RE.match(text.strip())
        if m is None:
            return None
        try:
            hi = None if m["hi"] is None else float(m["hi"])
            return cls(float(m["lo"]), hi, m["mode"])
        except ValueError:
            return None

    def spans(self, t_s: np.ndarray, mode: np.ndarray | None) -> list[tuple[float, float]]:
        """Time spans (s) covered by the window on the run's samples."""
        if t_s.size == 0:
            return []
        hi = t_s[-1] if self.to_s is None else self.to_s
        if self.mode is None or mode is None:
            lo, hi = max(self.from_s, t_s[0]), min(hi, t_s[-1])
            return [(lo, hi)] if hi > lo else []
        inside = (t_s >= self.from_s - 1e-9) & (t_s <= hi + 1e-9) & (mode == self.mode)
        edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        # a sample stands for the interval up to the next sample
        return [(float(t_s[a]), float(t_s[min(b, t_s.size - 1)])) for a, b in zip(starts, stops,
                                                                                 strict=True)]


# -- time axis and decimation ----------------------------------------------------------------
@dataclass(frozen=True)
class TimeAxis:
    """Sim time shown in minutes (runs up to 2 h) or hours."""

    scale: float  # seconds per axis unit
    label: str

    @classmethod
    def for_run(cls, end_s: float) -> TimeAxis:
        return cls(60.0, "time [min]") if end_s <= 7200.0 else cls(3600.0, "time [h]")

    def __call__(self, t_s):
        return np.asarray(t_s, dtype=float) / self.scale


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS):
    """Min/max envelope of a long 1-D series, so that peaks stay visible on the plot."""
    n = t.size
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    per = n // buckets
    m = buckets * per
    yb = y[:m].reshape(buckets, per)
    tb = t[:m].reshape(buckets, per)
    i_lo, i_hi = np.argmin(yb, axis=1), np.argmax(yb, axis=1)
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    rows = np.arange(buckets)
    tt = np.column_stack([tb[rows, first], tb[rows, second]]).ravel()
    yy = np.column_stack([yb[rows, first], yb[rows, second]]).ravel()
    return np.concatenate([tt, t[m:]]), np.concatenate([yy, y[m:]])


# -- plotting context ----------------------------------------------------------------------------
@dataclass
class _Ctx:
    h: History
    t_s: np.ndarray
    tx: TimeAxis
    checks: list[CheckResult]  # checks related to the plot being drawn
    mode_changes_s: list[float]

    def line(self, ax, y, **kw):
        t, yy = decimate(self.t_s, np.asarray(y, dtype=float))
        ax.plot(self.tx(t), yy, linewidth=1.0, **kw)

    def decorate(self, axes) -> None:
        """Check windows, mode changes, grid, legends (outside, right) and the time label.

        Each related check's window is a coloured band along the top of the first panel;
        a window that is only part of the run is also shaded lightly on every panel.
        """
        mode = self.h["mode"] if "mode" in self.h else None
        t0, t1 = float(self.t_s[0]), float(self.t_s[-1])
        tol = 1e-6 * max(t1 - t0, 1.0)
        for ax in axes:
            for tm in self.mode_changes_s:
                ax.axvline(self.tx(tm), color="0.55", linestyle=":", linewidth=0.8)
        for i, c in enumerate(self.checks):
            w = Window.parse(c.window)
            spans = [] if w is None else w.spans(self.t_s, mode)
            color = _WINDOW_COLORS[i % len(_WINDOW_COLORS)]
            whole = len(spans) == 1 and spans[0][0] - t0 < tol and t1 - spans[0][1] < tol
            for j, (lo, hi) in enumerate(spans):
                x0, x1 = self.tx(lo), self.tx(hi)
                top = 1.0 - 0.03 * (i % 8)  # one band per check, stacked down from the top
                axes[0].axvspan(x0, x1, ymin=top - 0.025, ymax=top, color=color, alpha=0.9,
                                linewidth=0, label=f"{c.requirement} {c.metric}\nwindow "
                                                   f"{c.window}" if j == 0 else None)
                if not whole:
                    for ax in axes:
                        ax.axvspan(x0, x1, color=color, alpha=0.08, linewidth=0)
        if self.checks:  # headroom so that the bands do not hide the data
            _headroom(axes[0], 0.03 * min(len(self.checks), 8) + 0.02)
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.set_xlim(self.tx(t0), self.tx(t1))
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=7,
                          framealpha=0.85, borderaxespad=0.0)
        axes[-1].set_xlabel(self.tx.label)

    def thresholds(self, ax, factor: float, dimension: str, metrics: Iterable[str] | None = None,
                   symmetric: bool = False) -> None:
        """Dashed lines at the thresholds of related checks of `dimension` (SI x `factor`)."""
        wanted = None if metrics is None else set(metrics)
        for c in self.checks:
            if wanted is not None and c.metric not in wanted:
                continue
            unit = UNITS.get(c.unit)
            if unit is None or unit[0] != dimension:
                continue
            y = c.threshold * unit[1] * factor
            color = "tab:red" if c.status == "failed" else "0.2"
            label = f"{c.requirement} {with_unit(f'{c.comparator} {fmt(c.threshold)}', c.unit)}"
            ax.axhline(y, color=color, linestyle="--", linewidth=1.1, label=label)
            if symmetric:
                ax.axhline(-y, color=color, linestyle="--", linewidth=1.1)


def _headroom(ax, fraction: float) -> None:
    """Raise the top of the y range so that the top `fraction` of the panel holds no data."""
    lo, hi = ax.get_ylim()
    k = fraction / (1.0 - fraction)
    if ax.get_yscale() == "log" and lo > 0:
        ax.set_ylim(lo, hi * (hi / lo) ** k)
    elif ax.get_yscale() == "linear":
        ax.set_ylim(lo, hi + (hi - lo) * k)


def _figure(n_panels: int, title: str) -> tuple[Figure, list]:
    fig = Figure(figsize=(10.0, 1.2 + 2.6 * n_panels), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(n_panels, 1, sharex=True)))
    fig.suptitle(title, fontsize=12)
    return fig, axes


def _per_axis(ctx: _Ctx, ax, y, factor: float, names=_AXES, prefix: str = "") -> None:
    y = np.asarray(y, dtype=float).reshape(len(ctx.t_s), -1) * factor
    for i in range(y.shape[1]):
        name = names[i] if i < len(names) else str(i + 1)
        ctx.line(ax, y[:, i], color=_AXIS_COLORS[i % 3], label=f"{prefix}{name}")
    if y.size and not np.any(y):
        _note(ax, "zero throughout the run")


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.62, text, transform=ax.transAxes, ha="center", va="center", color="0.35",
            fontsize=9, style="italic")


# -- the plots -----------------------------------------------------------------------------------
def _plot_rates(ctx: _Ctx) -> Figure:
    w = ctx.h["w_body_radps"]
    fig, (a1, a2) = _figure(2, "Body rates (body relative to ECI, body axes)")
    _per_axis(ctx, a1, w, DEG, prefix="ω_")
    a1.set_ylabel("ω [deg/s]")
    norm = np.linalg.norm(w, axis=1) * DEG
    ctx.line(a2, norm, color="k", label="|ω|")
    ctx.thresholds(a2, DEG, "angular_rate")
    if np.all(norm > 0) and norm.max() > 20.0 * norm.min():  # detumble: decades of rate
        a2.set_yscale("log")
    a2.set_ylabel("|ω| [deg/s]")
    ctx.decorate([a1, a2])
    return fig


def _plot_attitude_error(ctx: _Ctx) -> Figure:
    err = ctx.h["att_err_321_rad"] * DEG
    fig, axes = _figure(3, "Attitude control error (3-2-1 angles of q_ref⁻¹ ⊗ q_true)")
    for i, ax in enumerate(axes):
        ctx.line(ax, err[:, i], color=_AXIS_COLORS[i], label=_EULER[i])
        ctx.thresholds(ax, DEG, "angle", symmetric=True)
        ax.set_ylabel(f"{_EULER[i]} error [deg]")
    ctx.decorate(axes)
    return fig


def _plot_estimation_error(ctx: _Ctx) -> Figure:
    err = ctx.h["est_err_321_rad"] * DEG
    sigma = ctx.h["est_sigma_321_rad"] * DEG if "est_sigma_321_rad" in ctx.h else None
    fig, axes = _figure(3, "Attitude determination error (3-2-1 angles of q_est⁻¹ ⊗ q_true)")
    for i, ax in enumerate(axes):
        ctx.line(ax, err[:, i], color=_AXIS_COLORS[i], label=_EULER[i])
        if sigma is not None:
            ctx.line(ax, 3.0 * sigma[:, i], color="0.4", linestyle="-.", label="±3σ (filter)")
            ctx.line(ax, -3.0 * sigma[:, i], color="0.4", linestyle="-.")
        ctx.thresholds(ax, DEG, "angle", symmetric=True)
        ax.set_ylabel(f"{_EULER[i]} error [deg]")
    ctx.decorate(axes)
    return fig


def _plot_sun_angle(ctx: _Ctx) -> Figure:
    ang = ctx.h["sun_angle_rad"] * DEG
    fig, (ax,) = _figure(1, "Sun angle to the imager boresight (true)")
    ctx.line(ax, ang, color="k", label="sun angle")
    ax.axhspan(0.0, SUN_EXCLUSION_DEG, color="tab:red", alpha=0.12,
               label=f"exclusion zone < {SUN_EXCLUSION_DEG:g} deg (ADC-5)")
    ax.axhline(SUN_EXCLUSION_DEG, color="tab:red", linestyle="--", linewidth=1.1)
    ctx.thresholds(ax, DEG, "angle")
    ax.set_ylim(0.0, 180.0)
    ax.set_yticks(range(0, 181, 30))
    ax.set_ylabel("sun angle [deg]")
    ctx.decorate([ax])
    return fig


def _wheel_momentum_column(h: History) -> str | None:
    for name in h.columns:
        if name.startswith(("h_wheel", "wheel_momentum", "h_rw")):
            return name
    return None


def _plot_wheels(ctx: _Ctx) -> Figure:
    hw = _wheel_momentum_column(ctx.h)
    fig, axes = _figure(2 if hw else 1, "Reaction wheels")
    names = tuple(f"wheel {i + 1}" for i in range(3))
    _per_axis(ctx, axes[0], ctx.h["wheel_speed_radps"], RPM, names=names)
    axes[0].set_ylabel("speed rel. bus [rpm]")
    if hw:
        _per_axis(ctx, axes[1], ctx.h[hw], 1e3, names=names)
        for s in (1.0, -1.0):
            axes[1].axhline(s * WHEEL_CAPACITY_NMS * 1e3, color="tab:red", linestyle="--",
                            linewidth=1.1, label="capacity 0.1 N m s (Table X)" if s > 0 else None)
        axes[1].set_ylabel("momentum [mN m s]")
    ctx.decorate(axes)
    return fig


def _plot_momentum(ctx: _Ctx) -> Figure:
    H = ctx.h["h_total_eci_Nms"]
    budget = "tau_ext_eci_Nm" in ctx.h
    fig, axes = _figure(3 if budget else 2,
                        "Total angular momentum, bus + wheels about the CoM (ECI)")
    _per_axis(ctx, axes[0], H, 1.0, prefix="H_")
    ctx.line(axes[0], np.linalg.norm(H, axis=1), color="k", label="|H|")
    axes[0].set_ylabel("H [N m s]")
    dH = (H - H[0]) * 1e3
    _per_axis(ctx, axes[1], dH, 1.0, prefix="ΔH_")
    ctx.line(axes[1], np.linalg.norm(dH, axis=1), color="k", label="|ΔH|")
    ctx.thresholds(axes[1], 1e3, "angular_momentum", metrics=["momentum_change"])
    axes[1].set_ylabel("H(t) − H(0) [mN m s]")
    if budget:
        tau = ctx.h["tau_ext_eci_Nm"]
        steps = 0.5 * (tau[1:] + tau[:-1]) * np.diff(ctx.t_s)[:, None]
        integral = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        resid = np.linalg.norm(H - H[0] - integral, axis=1) * 1e6
        ctx.line(axes[2], resid, color="k", label="|ΔH − ∫τ_ext dt|")
        ctx.thresholds(axes[2], 1e6, "angular_momentum", metrics=["momentum_budget_residual"])
        if np.all(resid[1:] > 0):
            axes[2].set_yscale("log")
        axes[2].set_ylabel("budget residual [µN m s]")
    ctx.decorate(axes)
    return fig


_TORQUES = (("tau_gravity_body_Nm", "gravity gradient"), ("tau_rods_body_Nm", "torque rods"),
            ("tau_wheels_body_Nm", "reaction wheels (on the bus)"))


def _plot_torques(ctx: _Ctx) -> Figure:
    present = [(c, n) for c, n in _TORQUES if c in ctx.h]
    fig, axes = _figure(len(present), "Torques on the spacecraft (body axes)")
    for ax, (col, name) in zip(axes, present, strict=True):
        _per_axis(ctx, ax, ctx.h[col], 1e6, prefix="τ_")
        ax.set_title(name, fontsize=9, loc="left")
        ax.set_ylabel("τ [µN m]")
    ctx.decorate(axes)
    return fig


def _plot_dipole(ctx: _Ctx) -> Figure:
    fig, (ax,) = _figure(1, "Torque-rod dipole command (body axes)")
    _per_axis(ctx, ax, ctx.h["dipole_cmd_body_Am2"], 1.0, prefix="m_")
    ax.set_ylabel("dipole [A m²]")
    ctx.decorate([ax])
    return fig


def _mode_labels(h: History) -> list[str]:
    return ["—" if m is None else str(m) for m in h.columns["mode"]]


def _plot_modes(ctx: _Ctx) -> Figure:
    labels = _mode_labels(ctx.h)
    cats = list(dict.fromkeys(labels))  # order of first appearance
    y = np.array([cats.index(m) for m in labels], dtype=float)
    fig = Figure(figsize=(10.0, 1.6 + 0.45 * len(cats)), layout="constrained")
    ax = fig.subplots()
    fig.suptitle("Flight-software mode timeline", fontsize=12)
    ax.step(ctx.tx(ctx.t_s), y, where="post", color="k", linewidth=1.5)
    ax.set_yticks(range(len(cats)), cats)
    ax.set_ylim(-0.5, len(cats) - 0.5)
    ctx.decorate([ax])
    return fig


@dataclass(frozen=True)
class _Plot:
    name: str  # file stem under plots/, and the METRIC_PLOTS target
    title: str
    needs: tuple[str, ...]  # every column needed ...
    any_of: tuple[str, ...]  # ... and at least one of these (empty: none needed)
    draw: Callable[[_Ctx], Figure]


PLOTS: tuple[_Plot, ...] = (
    _Plot("rates", "Body rates", ("w_body_radps",), (), _plot_rates),
    _Plot("attitude_error", "Attitude control error", ("att_err_321_rad",), (),
          _plot_attitude_error),
    _Plot("estimation_error", "Attitude determination error", ("est_err_321_rad",), (),
          _plot_estimation_error),
    _Plot("sun_angle", "Sun angle", ("sun_angle_rad",), (), _plot_sun_angle),
    _Plot("wheels", "Reaction wheels", ("wheel_speed_radps",), (), _plot_wheels),
    _Plot("momentum", "Angular momentum", ("h_total_eci_Nms",), (), _plot_momentum),
    _Plot("torques", "Torques", (), tuple(c for c, _ in _TORQUES), _plot_torques),
    _Plot("dipole", "Dipole command", ("dipole_cmd_body_Am2",), (), _plot_dipole),
    _Plot("modes", "Mode timeline", ("mode",), (), _plot_modes),
)


def _mode_changes(h: History) -> list[float]:
    if "mode" not in h:
        return []
    labels, t = _mode_labels(h), h["t_s"]
    return [float(t[i]) for i in range(1, len(labels)) if labels[i] != labels[i - 1]]


def _has_data(h: History, column: str) -> bool:
    """Recorded and not all NaN (e.g. estimate columns of a run with no estimator)."""
    if column not in h:
        return False
    x = h[column]
    return x.dtype.kind not in "fc" or bool(np.isfinite(x).any())


def write_plots(result: RunResult, plot_dir: Path) -> list[tuple[_Plot, Path]]:
    """Draw every plot whose columns the run recorded; return (plot, path) in PLOTS order."""
    h = result.history
    if len(h) < 2:
        return []
    plot_dir.mkdir(parents=True, exist_ok=True)
    t_s = h["t_s"].astype(float)
    tx = TimeAxis.for_run(float(t_s[-1]))
    changes = _mode_changes(h)
    if len(changes) > 40:  # a chattering mode would hide the data behind the markers
        changes = []
    written = []
    for p in PLOTS:
        if not all(_has_data(h, c) for c in p.needs) or (
                p.any_of and not any(_has_data(h, c) for c in p.any_of)):
            continue
        related = [c for c in result.checks if METRIC_PLOTS.get(c.metric) == p.name]
        fig = p.draw(_Ctx(h, t_s, tx, related, changes))
        fig.text(0.005, 0.003, f"{result.scenario}  seed {result.seed}", fontsize=7,
                 color="0.4")
        path = plot_dir / f"{p.name}.png"
        fig.savefig(path, dpi=110)
        written.append((p, path))
    return written


# -- report.md -------------------------------------------------------------------------------------
def md_cell(text) -> str:
    """A markdown table cell: pipes escaped, newlines flattened."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _duration(seconds: float) -> str:
    """A duration for people.

    >>> _duration(10800.0), _duration(95.0), _duration(3725.0), _duration(12.5)
    ('3 h 00 min 00 s', '1 min 35 s', '1 h 02 min 05 s', '12.5 s')
    """
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    if h:
        return f"{h} h {m:02d} min {sec:02d} s"
    if m:
        return f"{m} min {sec:02d} s"
    return f"{seconds:.3g} s"


_COMPARATOR_TEXT = {"<": "<", "<=": "≤", ">": ">", ">=": "≥"}
_VERDICT_MD = {"passed": "passed", "failed": "**FAILED**", "not evaluated": "*not evaluated*"}
_GIT_KEYS = ("git_revision", "git_rev", "git", "revision", "git_commit", "commit")


def _status_banner(r: RunResult) -> str:
    n = len(r.checks)
    failed = [c for c in r.checks if c.status == "failed"]
    skipped = [c for c in r.checks if c.status == "not evaluated"]
    if r.status == "aborted":
        text = (f"**ABORTED** — {r.abort_reason or 'no reason given'} (ran {_duration(r.sim_s)} "
                f"of {_duration(r.duration_s)}). The verdicts below are from the partial run "
                "and do not verify anything.")
    elif r.status == "failed":
        names = ", ".join(f"{c.requirement} {c.metric}" for c in failed)
        text = f"**FAILED** — {len(failed)} of {n} checks failed: {names}."
    else:
        text = f"**PASSED** — {n - len(skipped)} of {n} checks passed."
    if skipped and r.status != "aborted":
        text += f" {len(skipped)} not evaluated."
    return "> " + text


def _facts(r: RunResult) -> list[str]:
    meta = dict(r.metadata)
    rows = [("scenario file", f"`{r.scenario_file}`"), ("seed", str(r.seed))]
    if "epoch_utc" in meta:
        rows.append(("epoch (UTC)", str(meta.pop("epoch_utc"))))
    sim = f"{_duration(r.sim_s)} ({r.sim_s:g} s)"
    if abs(r.sim_s - r.duration_s) > 1e-6:
        sim += f" of {_duration(r.duration_s)} asked for"
    rows += [("simulated time", sim), ("wall time", f"{r.wall_s:.3g} s"),
             ("speed-up", f"{r.speedup:.0f} × real time" if r.speedup >= 100
              else f"{fmt(r.speedup, 3)} × real time")]
    for key in _GIT_KEYS:
        if key in meta:
            rows.append(("git revision", f"`{meta.pop(key)}`"))
            break
    rows += [(str(k), str(v)) for k, v in sorted(meta.items(), key=lambda kv: str(kv[0]))]
    return ["| | |", "|---|---|"] + [f"| {md_cell(k)} | {md_cell(v)} |" for k, v in rows]


def _verdict_rows(checks: list[CheckResult]) -> list[str]:
    if not checks:
        return ["No checks were evaluated."]
    out = ["| requirement | description | metric | window | value | threshold | margin | verdict |",
           "|---|---|---|---|---:|---|---:|---|"]
    for c in checks:
        thr = with_unit(f"{_COMPARATOR_TEXT.get(c.comparator, c.comparator)} {fmt(c.threshold)}",
                        c.unit)
        out.append("| " + " | ".join(md_cell(x) for x in (
            c.requirement, c.description, f"`{c.metric}`", c.window, fmt(c.value), thr,
            fmt(c.margin), _VERDICT_MD.get(c.status, c.status))) + " |")
    out.append("")
    out.append("Value, threshold and margin are in the check's unit; the margin is positive "
               "when the requirement is met.")
    return out


def _mode_segments(h: History) -> list[tuple[str, float, float]]:
    if "mode" not in h or len(h) == 0:
        return []
    labels, t = _mode_labels(h), h["t_s"]
    segs, start = [], 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            segs.append((labels[start], float(t[start]), float(t[i if i < len(labels) else -1])))
            start = i
    return segs


def _timeline(r: RunResult, max_rows: int = 200) -> list[str]:
    out = []
    segs = _mode_segments(r.history)
    if segs:
        out += ["Modes (from the recorded samples):", "",
                "| mode | from | to | duration |", "|---|---:|---:|---:|"]
        for mode, lo, hi in segs[:max_rows]:
            out.append(f"| {md_cell(mode)} | {lo:g} s | {hi:g} s | {_duration(hi - lo)} |")
        if len(segs) > max_rows:
            out.append(f"| … {len(segs) - max_rows} more | | | |")
        out.append("")
    if r.events:
        out += ["Events:", "", "| t | event | message |", "|---:|---|---|"]
        for t, name, msg in r.events[:max_rows]:
            out.append(f"| {t:g} s | {md_cell(name)} | {md_cell(msg)} |")
        if len(r.events) > max_rows:
            out.append(f"| | … | {len(r.events) - max_rows} more events (summary.json) |")
    else:
        out.append("No events.")
    return out


def render_report(result: RunResult, plots: list[tuple[_Plot, Path]], out_dir: Path) -> str:
    """The text of report.md; `plots` are the files `write_plots` wrote under out_dir."""
    r = result
    lines = [f"# {r.scenario} — run report", "", " ".join(r.description.split()), "",
             _status_banner(r), "", "## Run", "", *_facts(r), "",
             "## Verdicts", "", *_verdict_rows(r.checks), "",
             "## Timeline", "", *_timeline(r), "", "## Plots", ""]
    if not plots:
        lines.append("No plots (fewer than two samples were recorded).")
    for p, path in plots:
        rel = path.relative_to(out_dir).as_posix()
        lines += [f"### {p.title}", "", f"![{p.title}]({rel})", ""]
    lines += ["", "Shaded bands: the time windows of the checks on that quantity; dotted "
              "vertical lines: mode changes; dashed lines: check thresholds.", ""]
    return "\n".join(lines)


def write_run_outputs(result: RunResult, out_dir: Path) -> list[Path]:
    """Write plots/*.png, report.md, then summary.json (last, atomically); return the paths.

    A stale summary.json is removed first, so that a directory holds one only once the new
    outputs are complete.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = out_dir / "summary.json"
    summary.unlink(missing_ok=True)
    plots = write_plots(result, out_dir / "plots")
    report = write_atomic(out_dir / "report.md", render_report(result, plots, out_dir))
    write_atomic(summary, dumps_json(result.summary()))
    return [p for _, p in plots] + [report, summary]


# -- terminal table --------------------------------------------------------------------------------
_ANSI = {"passed": "\033[32m", "failed": "\033[1;31m", "not evaluated": "\033[33m",
         "aborted": "\033[1;35m"}
_RESET = "\033[0m"


def format_verdict_table(results: list[RunResult], color: bool = False) -> str:
    """One row per check (and one per aborted run), columns sized to their content.

    `color` adds ANSI colours to the verdict column (for a terminal that shows them).
    """
    header = ("scenario", "requirement", "metric", "value", "threshold", "margin", "verdict")
    rows: list[tuple[tuple[str, ...], str]] = []  # (cells, status for colour)
    for r in results:
        for c in r.checks:
            thr = with_unit(f"{c.comparator} {fmt(c.threshold)}", c.unit)
            rows.append(((r.scenario, c.requirement, c.metric, fmt(c.value), thr, fmt(c.margin),
                          c.status.upper() if c.status == "failed" else c.status), c.status))
        if r.status == "aborted":
            rows.append(((r.scenario, "—", "(run)", "—", "—", "—",
                          f"ABORTED: {r.abort_reason or 'no reason given'}"), "aborted"))
        elif not r.checks:
            rows.append(((r.scenario, "—", "(no checks)", "—", "—", "—", r.status), r.status))
    widths = [max(len(x) for x in col) for col in zip(header, *(c for c, _ in rows), strict=True)]

    def line(cells: tuple[str, ...], status: str | None = None) -> str:
        parts = [x.ljust(w) if i not in (3, 5) else x.rjust(w)
                 for i, (x, w) in enumerate(zip(cells, widths, strict=True))]
        parts[-1] = cells[-1]  # no trailing padding
        if color and status in _ANSI:
            parts[-1] = _ANSI[status] + parts[-1] + _RESET
        return "  ".join(parts).rstrip()

    out = [line(header), "  ".join("-" * w for w in widths)]
    out += [line(cells, status) for cells, status in rows]
    return "\n".join(out)
