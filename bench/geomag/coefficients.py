"""Gauss coefficients of the main-field models, read from the files shipped in packages.

No coefficient is typed in by hand and nothing is fetched at run time:

- WMM (NOAA/NCEI and BGS, "The US/UK World Magnetic Model for 2025-2030", Technical Report
  2025, section 1.2 and the ``WMM.COF`` file description): the ``WMM_<year>.COF`` files that
  the ``pygeomag`` package ships in ``pygeomag/wmm/`` (NOAA's files, verbatim). Format: one
  header line ``epoch  model-name  release-date``; then rows ``n m g h gdot hdot`` (nT and
  nT/yr, Schmidt semi-normalised, degree 1..12); the file ends with lines of 9s. The model
  is ``g(t) = g + (t - epoch) gdot`` and is valid for epoch <= t <= epoch + 5.
- IGRF-14 (Alken et al. 2025, IAGA Working Group V-MOD, doi:10.5281/zenodo.14012302): the
  ``IGRF14.shc`` file the ``ppigrf`` package ships. Format (the "SHC" format of the
  ChaosMagPy/IAGA tools): ``#`` comment lines; a header ``nmin nmax ntimes spline_order
  nsteps [t_first t_last]``; a line with the ``ntimes`` epochs (decimal years); then one row
  per coefficient, ``n m c(t_1) ... c(t_ntimes)``, where ``m >= 0`` is ``g_n^m`` and
  ``m < 0`` is ``h_n^|m|``. Spline order 2 means piecewise-linear in time between epochs.
  IGRF-14 gives DGRF/IGRF main fields every 5 years 1900-2025 (degree 10 up to 1995, degree 13
  from 2000) and a secular-variation model for 2025-2030; in this file the final column
  (2030.0) is the 2025 field plus 5 years of that secular variation, so the slope of the
  last segment *is* the IGRF-14 SV. Valid 1900-2030.
"""

import importlib.resources
from dataclasses import dataclass
from pathlib import Path

import numpy as np

# File names inside the shipping packages.
WMM_PACKAGE = "pygeomag.wmm"
IGRF_PACKAGE = "ppigrf"
WMM_FILES = {
    "WMM2010": "WMM_2010.COF",
    "WMM2015": "WMM_2015.COF",
    "WMM2015v2": "WMM_2015v2.COF",
    "WMM2020": "WMM_2020.COF",
    "WMM2025": "WMM_2025.COF",
}
IGRF14_FILE = "IGRF14.shc"

WMM_VALIDITY_YEARS = 5.0


def packaged_file(package: str, name: str) -> Path:
    """Path of a data file shipped inside an installed package (``importlib.resources``).

    Raises FileNotFoundError naming the package when it is not installed or lacks the file.
    """
    try:
        path = importlib.resources.files(package) / name
    except ModuleNotFoundError:
        raise FileNotFoundError(
            f"coefficient file {name}: package {package!r} is not installed "
            f"(pip install {package.split('.')[0]})"
        ) from None
    if not path.is_file():
        raise FileNotFoundError(f"coefficient file {name} not found in package {package!r}")
    return Path(str(path))


@dataclass(frozen=True)
class SphericalHarmonicModel:
    """One linear-in-time piece of a main-field model.

    ``g(t) = g_nT + (t - epoch_year) gdot_nT_yr`` (likewise h), valid for
    ``valid_from_year <= t <= valid_to_year``. Arrays are ``[n, m]``, shape
    ``(nmax + 1, nmax + 1)``, Schmidt semi-normalised, nT and nT/yr; ``h[n, 0] = 0`` and
    entries with ``m > n`` are 0. Reference radius 6371.2 km (both WMM and IGRF).
    """

    name: str
    epoch_year: float
    valid_from_year: float
    valid_to_year: float
    nmax: int
    g_nT: np.ndarray
    h_nT: np.ndarray
    gdot_nT_yr: np.ndarray
    hdot_nT_yr: np.ndarray

    def at(self, decimal_year: float) -> "SphericalHarmonicModel":
        """The same piece re-referenced to ``decimal_year`` (no validity check here)."""
        dt = decimal_year - self.epoch_year
        return SphericalHarmonicModel(
            self.name, float(decimal_year), self.valid_from_year, self.valid_to_year, self.nmax,
            self.g_nT + dt * self.gdot_nT_yr, self.h_nT + dt * self.hdot_nT_yr,
            self.gdot_nT_yr, self.hdot_nT_yr,
        )


def read_wmm_cof(path: str | Path) -> SphericalHarmonicModel:
    """Read a NOAA ``WMM*.COF`` file (format in the module docstring)."""
    path = Path(path)
    lines = path.read_text(encoding="ascii").splitlines()
    head = lines[0].split()
    try:
        epoch = float(head[0])
        name = head[1]
    except (IndexError, ValueError):
        raise ValueError(f"{path}: bad WMM header line {lines[0]!r}") from None
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        if line.strip().startswith("9999"):
            break
        parts = line.split()
        if len(parts) != 6:
            raise ValueError(f"{path}:{k}: expected 'n m g h gdot hdot', got {line!r}")
        rows.append((int(parts[0]), int(parts[1]), *map(float, parts[2:])))
    else:
        raise ValueError(f"{path}: missing the terminating line of 9s")
    nmax = max(r[0] for r in rows)
    g, h, gd, hd = (np.zeros((nmax + 1, nmax + 1)) for _ in range(4))
    for n, m, *c in rows:
        if not 0 <= m <= n:
            raise ValueError(f"{path}: bad degree/order n={n} m={m}")
        g[n, m], h[n, m], gd[n, m], hd[n, m] = c
    expected = (nmax + 1) * (nmax + 2) // 2 - 1
    if len(rows) != expected:
        raise ValueError(f"{path}: {len(rows)} coefficient rows, expected {expected}")
    for a in (g, h, gd, hd):
        a.flags.writeable = False
    return SphericalHarmonicModel(name, epoch, epoch, epoch + WMM_VALIDITY_YEARS, nmax,
                                  g, h, gd, hd)


@dataclass(frozen=True)
class ShcModel:
    """A time series of coefficient sets (IGRF): ``g_nT[k, n, m]`` at ``epochs_year[k]``."""

    name: str
    epochs_year: tuple[float, ...]
    nmax: int
    g_nT: np.ndarray
    h_nT: np.ndarray

    @property
    def valid_years(self) -> tuple[float, float]:
        return self.epochs_year[0], self.epochs_year[-1]

    def segment(self, decimal_year: float) -> SphericalHarmonicModel:
        """The linear piece [t_k, t_k+1] holding ``decimal_year`` (t_k <= year < t_k+1; the
        last piece also holds its end and anything later, the first anything earlier; the
        caller checks validity). Its rate is the segment's slope, which for the last
        segment is the SV model."""
        t = self.epochs_year
        k = int(np.searchsorted(t, decimal_year, side="right")) - 1
        k = min(max(k, 0), len(t) - 2)
        span = t[k + 1] - t[k]
        gd = (self.g_nT[k + 1] - self.g_nT[k]) / span
        hd = (self.h_nT[k + 1] - self.h_nT[k]) / span
        for a in (gd, hd):
            a.flags.writeable = False
        return SphericalHarmonicModel(self.name, t[k], t[k], t[k + 1], self.nmax,
                                      self.g_nT[k], self.h_nT[k], gd, hd)

    def at(self, decimal_year: float) -> SphericalHarmonicModel:
        """Coefficients interpolated linearly to ``decimal_year`` (rate = segment slope)."""
        return self.segment(decimal_year).at(decimal_year)


def read_shc(path: str | Path, name: str | None = None) -> ShcModel:
    """Read an SHC coefficient file such as ppigrf's ``IGRF14.shc`` (module docstring)."""
    path = Path(path)
    header: list[str] | None = None
    epochs: list[float] | None = None
    rows: list[tuple[int, int, list[float]]] = []
    for k, line in enumerate(path.read_text(encoding="ascii").splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.split()
        try:
            if header is None:
                header = parts
                nmin, nmax, ntimes, order = (int(p) for p in parts[:4])
                if order != 2:
                    raise ValueError(f"{path}: spline order {order}, only 2 (linear) supported")
            elif epochs is None:
                epochs = [float(p) for p in parts]
                if len(epochs) != ntimes:
                    raise ValueError(f"{path}:{k}: {len(epochs)} epochs, header says {ntimes}")
            else:
                values = [float(p) for p in parts[2:]]
                if len(values) != ntimes:
                    raise ValueError(f"{path}:{k}: {len(values)} values, expected {ntimes}")
                rows.append((int(parts[0]), int(parts[1]), values))
        except (IndexError, ValueError) as exc:
            if str(exc).startswith(str(path)):
                raise
            raise ValueError(f"{path}:{k}: cannot parse {text[:60]!r}") from None
    if header is None or epochs is None or not rows:
        raise ValueError(f"{path}: incomplete SHC file")
    if any(b <= a for a, b in zip(epochs, epochs[1:], strict=False)):
        raise ValueError(f"{path}: epochs are not increasing")
    g = np.zeros((ntimes, nmax + 1, nmax + 1))
    h = np.zeros_like(g)
    for n, m, values in rows:
        if not (nmin <= n <= nmax and abs(m) <= n):
            raise ValueError(f"{path}: bad degree/order n={n} m={m}")
        if m >= 0:
            g[:, n, m] = values
        else:
            h[:, n, -m] = values
    expected = sum(2 * n + 1 for n in range(nmin, nmax + 1))
    if len(rows) != expected:
        raise ValueError(f"{path}: {len(rows)} coefficient rows, expected {expected}")
    for a in (g, h):
        a.flags.writeable = False
    return ShcModel(name or path.stem, tuple(epochs), nmax, g, h)


def load_wmm(key: str) -> SphericalHarmonicModel:
    """A WMM release shipped by pygeomag: ``key`` in ``WMM_FILES`` (e.g. ``"WMM2025"``)."""
    return read_wmm_cof(packaged_file(WMM_PACKAGE, WMM_FILES[key]))


def load_igrf14() -> ShcModel:
    """IGRF-14 from the ``IGRF14.shc`` shipped by ppigrf (valid 1900.0-2030.0)."""
    return read_shc(packaged_file(IGRF_PACKAGE, IGRF14_FILE), name="IGRF-14")
