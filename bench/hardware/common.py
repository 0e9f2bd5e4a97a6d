"""What every sensor model shares: fault hooks, the latency line, mounting frames, helpers.

Sensors follow dm_control's observable shape (``composer/observation/observable/base.py``:
``update_interval``, ``delay``, ``corruptor``): each has a frozen ``Config`` with ``rate_hz``
(the loop calls ``sample`` at that rate; the sensor does not enforce it), ``latency_s`` (the
delay between a measurement's time tag and its delivery), noise, bias, misalignment and its
own parameters, and is built as ``Sensor(config, rng, geometry...)`` with a seeded
``numpy.random.Generator``.

``sample(truth)`` makes the measurement of the truth at ``truth.t_s`` (time tag ``t_s`` =
``truth.t_s``), puts it on the delay line, and returns the newest message whose delivery time
(``t_s + latency_s``) has come, or ``None``. Messages that became due between two calls and
were overtaken by a newer due one are dropped (the flight computer reads the latest value
of a register). ``poll(t_s)`` delivers without measuring, for a loop that runs faster than
the sensor.

Fault hooks (``inject_fault(kind, **params)``, for scripted scenario events):

- ``"dropout"``: no valid output. The message still comes, with ``valid=False`` and NaN
  values (the wheel tachometer, whose message has no validity flag, returns ``None``).
- ``"stuck"``: the output freezes at the last message made before the fault (its values and
  validity); the time tag keeps advancing, as a stuck sensor keeps reporting.
- ``"bias_jump"``: ``bias=...`` is added to the sensor's bias (in the sensor's own units
  and frame, given in each model's docstring); repeated jumps add up.
- ``"clear"``: removes every fault.

Noise is drawn at every sample whatever the faults, so a faulted run and a nominal run with
the same seed share their noise after the fault is cleared. Each model draws the same number
of standard normals at every sample (`SensorModel._normals`), from blocks drawn ahead.
"""

import math
from collections import deque
from dataclasses import dataclass, replace
from enum import StrEnum
from functools import lru_cache
from typing import Any

import mujoco
import numpy as np

from bench.astro.quaternion import q_mul, q_normalize, q_rotate
from bench.astro.vector import floats
from bench.sim import names

# Two instants closer than this are the same instant (the loop's clock is integer ns).
TIME_TOL_S = 1e-9

NORMAL_BLOCK = 256  # samples of noise drawn at a time (`SensorModel._normals`)

ARCSEC_RAD = math.pi / (180.0 * 3600.0)
DEG_RAD = math.pi / 180.0
RPM_RADPS = 2.0 * math.pi / 60.0


class FaultKind(StrEnum):
    DROPOUT = "dropout"
    STUCK = "stuck"
    BIAS_JUMP = "bias_jump"
    CLEAR = "clear"


class Status(StrEnum):
    """Why a sample is (in)valid; logged beside each sample."""

    OK = "ok"
    DROPOUT = "dropout"  # fault
    STUCK = "stuck"  # fault (the message is the frozen one)
    OFF = "off"  # not powered
    WARMING_UP = "warming_up"  # star tracker before readiness
    ACQUIRING = "acquiring"  # star tracker solving lost-in-space
    NO_FIX = "no_fix"  # GPS before its first fix
    RATE = "rate"  # body rate above the tracking limit
    SUN = "sun"  # sun inside the exclusion cone
    EARTH = "earth"  # Earth's limb inside the exclusion cone
    DARK = "dark"  # sun sensor: output below the detection threshold
    FOV = "fov"  # target outside the field of view
    RANGE = "range"  # target outside the range window
    NO_TARGET = "no_target"  # no CubeSat flown


@dataclass(frozen=True)
class SampleRecord:
    """One sample for the log: the truth the sensor saw, what it made of it, and why.

    ``truth`` maps names (the message's field names, with units) to true values in the same
    frame as the message; ``measured`` is the message made at this instant (before the
    latency line), or None when the sensor made none.
    """

    t_s: float
    truth: dict[str, Any]
    measured: Any
    status: Status


@dataclass(frozen=True)
class Mount:
    """Where a sensor sits on the bus: position (m, body) and ``q_body_sensor`` (sensor z =
    boresight)."""

    pos_body_m: np.ndarray
    q_body_sensor: np.ndarray

    @property
    def boresight_body(self) -> np.ndarray:
        return q_rotate(self.q_body_sensor, np.array([0.0, 0.0, 1.0]))


def site_mount(model: mujoco.MjModel, site: str) -> Mount:
    """The mount of a site on the bus, read by name from a compiled model.

    The site must be a direct child of the bus body (all Prox-1 sensor sites are), so its
    ``site_pos`` / ``site_quat`` are already in body axes."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise KeyError(f"site {site!r} not in the model")
    bus = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.BUS_BODY)
    if model.site_bodyid[sid] != bus:
        raise ValueError(f"site {site!r} is not on the {names.BUS_BODY!r} body")
    return Mount(np.array(model.site_pos[sid], dtype=float),
                 q_normalize(np.array(model.site_quat[sid], dtype=float)))


@lru_cache(maxsize=1)
def prox1_model() -> mujoco.MjModel:
    """The Prox-1 model (``models/prox1/prox1.xml``), compiled once: the default geometry of
    every sensor comes from its sites, so the numbers live in one place."""
    return mujoco.MjModel.from_xml_path(str(names.MODEL_XML))


def default_mount(site: str) -> Mount:
    return site_mount(prox1_model(), site)


def vec(x, n: int | None, what: str) -> np.ndarray:
    """``x`` as a float array of length n (any length if n is None); clear error otherwise."""
    a = np.array(x, dtype=float)
    if a.ndim != 1 or (n is not None and a.shape[0] != n) or \
            not all(map(math.isfinite, a.tolist())):  # np.isfinite: ~3 us on 3 numbers
        raise ValueError(f"{what} must be {n if n else 'a list of'} finite numbers, got {x!r}")
    return a


def require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def quantize(x, lsb: float):
    """Round to the nearest multiple of ``lsb`` (no quantisation when lsb <= 0)."""
    if lsb <= 0.0:
        return x
    return np.round(np.asarray(x, dtype=float) / lsb) * lsb


def unit(v: np.ndarray) -> np.ndarray:
    n = math.sqrt(float(v @ v))
    if not n > 0.0:
        raise ValueError("zero vector has no direction")
    return v / n


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) between two non-zero vectors, accurate at small and large angles."""
    ax, ay, az = floats(a)
    bx, by, bz = floats(b)
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


def q_compose(*qs: np.ndarray) -> np.ndarray:
    out = qs[0]
    for q in qs[1:]:
        out = q_mul(out, q)
    return out


def check_common(config, what: str) -> None:
    require(math.isfinite(config.rate_hz) and config.rate_hz > 0.0,
            f"{what}.rate_hz must be > 0, got {config.rate_hz!r}")
    require(math.isfinite(config.latency_s) and config.latency_s >= 0.0,
            f"{what}.latency_s must be >= 0, got {config.latency_s!r}")


class DelayLine:
    """Messages in flight: each one is delivered ``latency_s`` after its time tag."""

    def __init__(self, latency_s: float):
        require(latency_s >= 0.0 and math.isfinite(latency_s), f"bad latency {latency_s!r}")
        self.latency_s = float(latency_s)
        self._queue: deque[tuple[float, Any]] = deque()

    def push(self, t_s: float, message: Any) -> None:
        self._queue.append((t_s + self.latency_s, message))

    def pop(self, t_now_s: float) -> Any:
        """The newest message due at ``t_now_s`` (older due ones are dropped), or None."""
        newest = None
        while self._queue and self._queue[0][0] <= t_now_s + TIME_TOL_S:
            newest = self._queue.popleft()[1]
        return newest

    @property
    def passes(self) -> bool:
        """No latency and nothing in flight: `deliver` returns each message as it is."""
        return self.latency_s == 0.0 and not self._queue

    def deliver(self, t_s: float, message: Any) -> Any:
        """`push` (a message, or None for none) then `pop` at t_s; with no latency and nothing
        in flight that is the message itself."""
        if self.passes:
            return message
        if message is not None:
            self.push(t_s, message)
        return self.pop(t_s)

    def clear(self) -> None:
        self._queue.clear()


class SensorModel:
    """Base of the sensor models: faults, latency, the log record. Subclasses implement
    ``_measure(truth) -> (message, truth_dict, status)`` (honouring ``self._bias_jump``)
    and ``_invalid(message) -> message`` (the dropout form of a message)."""

    BIAS_SHAPE: tuple[int, ...] | None = (3,)  # shape of a bias_jump; None: any 1-D

    def __init__(self, config, rng: np.random.Generator):
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        check_common(config, type(config).__name__)
        self.config = config
        self.rng = rng
        self._line = DelayLine(config.latency_s)
        self._dropout = False
        self._stuck = False
        self._frozen = None
        self._last_message = None
        self._bias_jump = np.zeros(self.BIAS_SHAPE) if self.BIAS_SHAPE is not None else 0.0
        self._sample: tuple | None = None  # the last SampleRecord's fields
        self._normal_block = np.empty((0, 0))
        self._normal_next = 0

    @property
    def period_s(self) -> float:
        return 1.0 / self.config.rate_hz

    # ---- the loop's calls ----------------------------------------------------------------

    def sample(self, truth):
        """Measure ``truth`` now; return the newest message due now (or None)."""
        message, true_values, status = self._measure(truth)
        if self._dropout:
            message, status = self._invalid(message), Status.DROPOUT
        elif self._stuck:
            if self._frozen is None:
                self._frozen = message
            message = None if self._frozen is None else replace(self._frozen, t_s=truth.t_s)
            status = Status.STUCK
        self._sample = (truth.t_s, true_values, message, status)
        self._last_message = message
        return self._line.deliver(truth.t_s, message)

    def sample_rows(self, rows) -> list:
        """`sample` at each row of a `TruthRows` in turn; the messages delivered, in order.
        With no fault and no latency, a model with ``_measure_rows(rows) -> (messages, the
        last row's true values and status)`` measures them all in one call (the same numbers:
        each model draws its noise in the same order); otherwise row by row."""
        measure_rows = getattr(self, "_measure_rows", None)
        if not len(rows):
            return []
        if measure_rows is None or self._dropout or self._stuck or not self._line.passes:
            return [m for m in map(self.sample, map(rows.at, range(len(rows))))
                    if m is not None]
        messages, true_values, status = measure_rows(rows)
        self._sample = (rows.t_s[-1], true_values, messages[-1], status)
        self._last_message = messages[-1]
        return messages

    def poll(self, t_s: float):
        """Deliver the newest message due at ``t_s`` without measuring (or None)."""
        return self._line.pop(t_s)

    def truth_and_measured(self) -> SampleRecord | None:
        """The last sample: true values, the message made (before latency), the status."""
        return None if self._sample is None else SampleRecord(*self._sample)

    def inject_fault(self, kind: str | FaultKind, **params) -> None:
        """Scripted fault: ``dropout``, ``stuck``, ``bias_jump`` (``bias=...``), ``clear``."""
        try:
            kind = FaultKind(kind)
        except ValueError:
            raise ValueError(f"unknown fault kind {kind!r} for {type(self).__name__}; "
                             f"expected one of {[k.value for k in FaultKind]}") from None
        allowed = self._fault_params(kind)
        extra = set(params) - allowed
        if extra or (kind is FaultKind.BIAS_JUMP and not params):
            raise ValueError(f"fault {kind.value!r} of {type(self).__name__} takes "
                             f"{sorted(allowed) or 'no parameters'}, got {sorted(params)}")
        if kind is FaultKind.DROPOUT:
            self._dropout = True
        elif kind is FaultKind.STUCK:
            if not self._stuck:
                self._stuck = True
                self._frozen = self._last_message
        elif kind is FaultKind.BIAS_JUMP:
            self._apply_bias_jump(**params)
        else:
            self._dropout = self._stuck = False
            self._frozen = None
            self._bias_jump = self._bias_jump * 0.0
            self._clear_extra()

    @property
    def faults(self) -> dict[str, Any]:
        """The active faults (for logs and tests)."""
        out: dict[str, Any] = {}
        if self._dropout:
            out["dropout"] = True
        if self._stuck:
            out["stuck"] = True
        if np.any(np.asarray(self._bias_jump) != 0.0):
            out["bias_jump"] = np.array(self._bias_jump, dtype=float)
        return out

    # ---- hooks for subclasses ------------------------------------------------------------

    def _normals(self, n: int) -> np.ndarray:
        """The next n standard normals of the sensor's stream (a read-only row): the same
        numbers in the same order as ``rng.standard_normal(n)`` at each call — numpy fills
        an array element by element from the bit generator — drawn NORMAL_BLOCK samples at a
        time (a draw costs 0.6 µs, a row 0.2 µs). A model draws one size throughout."""
        block = self._normal_block
        if block.size and block.shape[1] != n:
            raise ValueError(f"{type(self).__name__} drew {block.shape[1]} normals a sample, "
                             f"now {n}: one size throughout")
        if self._normal_next >= block.shape[0]:
            block = self._normal_block = self.rng.standard_normal((NORMAL_BLOCK, n))
            block.flags.writeable = False
            self._normal_next = 0
        self._normal_next += 1
        return block[self._normal_next - 1]

    def _normal_rows(self, rows: int, n: int) -> np.ndarray:
        """The next ``rows`` rows of n normals (`_normals` called that many times), as one
        (rows, n) array."""
        if self._normal_block.size and self._normal_block.shape[1] == n and \
                self._normal_next + rows <= self._normal_block.shape[0]:
            start = self._normal_next
            self._normal_next += rows
            return self._normal_block[start:self._normal_next]
        return np.array([self._normals(n) for _ in range(rows)])

    def _fault_params(self, kind: FaultKind) -> set[str]:
        return {"bias"} if kind is FaultKind.BIAS_JUMP else set()

    def _apply_bias_jump(self, bias) -> None:
        b = np.array(bias, dtype=float)
        if (b.shape != self.BIAS_SHAPE) if self.BIAS_SHAPE is not None else b.ndim != 1:
            raise ValueError(f"bias_jump of {type(self).__name__} needs shape "
                             f"{self.BIAS_SHAPE or '(n,)'}, got {b.shape}")
        if not np.all(np.isfinite(b)):
            raise ValueError(f"bias_jump must be finite, got {bias!r}")
        self._bias_jump = self._bias_jump + b

    def _clear_extra(self) -> None:
        """Subclasses with extra fault state reset it here."""

    def _measure(self, truth):  # pragma: no cover - abstract
        raise NotImplementedError

    def _invalid(self, message):  # pragma: no cover - abstract
        raise NotImplementedError
