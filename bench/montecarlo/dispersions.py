"""Sampling a scenario's `[[dispersions]]` for one run of a campaign (docs/montecarlo.md).

A run is defined by (scenario file, campaign seed, run index): its generator is
``numpy.random.default_rng(SeedSequence([campaign_seed, index]))``, the dispersions are drawn
from it in file order, and the run's own noise seed (``scenario.seed``) is the next draw, so
sensor noise differs between runs too. Each dispersed value becomes a ``--set`` style
override (file units), so the loader validates it exactly like a hand-written value and a
run that draws an impossible value fails with the loader's message, naming the key.
"""

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.stats import truncnorm

from bench.scenario.errors import ScenarioError
from bench.scenario.loader import load_raw, load_scenario
from bench.scenario.schema import Dispersion, Scenario


@dataclass(frozen=True)
class RunSpec:
    """What one campaign run flies: the overrides (file units) and the noise seed."""

    index: int
    campaign_seed: int
    seed: int
    overrides: tuple[str, ...]
    sampled: dict  # key path -> value (file units), as drawn
    # the nominal spacecraft.inertia_kgm2 (SI): the flight software's design inertia, which a
    # dispersion of the plant's inertia does not change
    design_inertia_kgm2: tuple = ()


def _nominal(raw: dict, key_path: str):
    node = raw
    for k in key_path.split("."):
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def _components(d: Dispersion, nominal, default_len: int | None) -> int | None:
    """None for a scalar key, else the number of components."""
    for v in (nominal, d.low, d.high, d.mean, d.sigma):
        if isinstance(v, list):
            return len(v)
    return default_len


def _draw(d: Dispersion, rng: np.random.Generator, n: int | None, file: str, where: str):
    shape = () if n is None else (n,)

    def arr(v, name):
        if v is None:
            raise ScenarioError(file, f"{where}.{name}",
                                f"expected a number (or {n} numbers) for a {d.distribution} "
                                "dispersion")
        a = np.asarray(v, dtype=float)
        return np.broadcast_to(a, shape) if a.shape in ((), shape) else None

    if d.distribution == "choice":
        if not isinstance(d.values, list) or not d.values:
            raise ScenarioError(file, f"{where}.values", "expected a non-empty array of values")
        return d.values[int(rng.integers(len(d.values)))]
    if d.distribution == "uniform":
        lo, hi = arr(d.low, "low"), arr(d.high, "high")
        if lo is None or hi is None or np.any(lo > hi):
            raise ScenarioError(file, f"{where}.low", "expected low <= high, scalars or one per "
                                              "component")
        x = rng.uniform(lo, hi)
    else:
        mu, sd = arr(d.mean, "mean"), arr(d.sigma, "sigma")
        if mu is None or sd is None or np.any(sd < 0):
            raise ScenarioError(file, f"{where}.sigma", "expected sigma >= 0, scalar or one per "
                                                "component")
        if d.distribution == "normal":
            x = rng.normal(mu, sd)
        else:
            lo, hi = arr(d.low, "low"), arr(d.high, "high")
            if lo is None or hi is None or np.any(lo >= hi) or np.any(sd <= 0):
                raise ScenarioError(file, f"{where}.low", "expected low < high and sigma > 0 for a "
                                                  "truncated normal")
            a, b = (lo - mu) / sd, (hi - mu) / sd
            x = truncnorm.rvs(a, b, loc=mu, scale=sd, size=shape or None, random_state=rng)
    return float(x) if n is None else [float(v) for v in np.atleast_1d(x)]


def _applied(d: Dispersion, x, nominal, file: str, where: str):
    if d.apply == "set" or d.distribution == "choice":
        return x
    if nominal is None:
        raise ScenarioError(file, f"{where}.apply",
                            f"apply = \"{d.apply}\" needs the key set in the scenario file "
                            "(the nominal value)")
    nom = np.asarray(nominal, dtype=float)
    val = nom + np.asarray(x) if d.apply == "add" else nom * (1.0 + np.asarray(x))
    return float(val) if val.ndim == 0 else [float(v) for v in val]


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return str(value)


def run_spec(path: str | Path, s: Scenario, campaign_seed: int, index: int,
             overrides: list[str] = ()) -> RunSpec:
    """The overrides and seed of run `index` of the campaign `campaign_seed`; nominal values
    are the file's with the campaign's own ``--set`` overrides applied."""
    if campaign_seed < 0 or index < 0:
        raise ScenarioError(str(path), "--seed/--mc-run", f"expected a campaign seed and run "
                                                          f"index >= 0, got {campaign_seed}, "
                                                          f"{index}")
    spec = sample(load_raw(path, list(overrides)), s.dispersions, str(path), campaign_seed,
                  index)
    return replace(spec, design_inertia_kgm2=tuple(s.spacecraft.inertia_kgm2))


def sample(raw: dict, dispersions: list[Dispersion], file: str, campaign_seed: int,
           index: int) -> RunSpec:
    """Draw run `index` from the file's table `raw` (the nominal values)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(campaign_seed), int(index)]))
    sampled, overrides = {}, []
    for i, d in enumerate(dispersions):
        where = f"dispersions[{i}]"
        nominal = _nominal(raw, d.path)
        x = _draw(d, rng, _components(d, nominal, None), file, where)
        value = _applied(d, x, nominal, file, where)
        sampled[d.path] = value
        overrides.append(f"{d.path}={_toml(value)}")
    seed = int(rng.integers(0, 2**31 - 1))
    return RunSpec(index, int(campaign_seed), seed, tuple(overrides), sampled)


def run_scenario(path: str | Path, spec: RunSpec, overrides: list[str] = (),
                 duration_s: float | None = None) -> Scenario:
    """The validated scenario flying `spec`: the drawn values and the run's noise seed."""
    s = load_scenario(path, list(overrides) + list(spec.overrides), duration_s)
    return replace(s, scenario=replace(s.scenario, seed=spec.seed))


def load_run(path: str | Path, campaign_seed: int, index: int, overrides: list[str] = (),
             duration_s: float | None = None) -> tuple[Scenario, RunSpec]:
    """The validated scenario of one campaign run (``bench run --mc-run I --seed S``)."""
    base = load_scenario(path, overrides, duration_s)
    spec = run_spec(path, base, campaign_seed, index, overrides)
    return run_scenario(path, spec, overrides, duration_s), spec
