"""Road profiles: ISO 8608 random roads, discrete events, measured CSV profiles.

A road is a height profile z(x) along the track (m, + = up) with its slope dz/dx, both sampled on
a fine grid; every component gives its slope analytically (the random profile by spectral
differentiation), so the road velocity ż = dz/dx · v handed to the tyre damper is the exact
derivative of the height at the grid points. ``RoadProfile.sample`` turns distance into time at a
constant or time-varying speed.
"""

from __future__ import annotations

import csv
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .limits import check_bytes

N0_CYCLES_PER_M = 0.1
# ISO 8608 Table 1: geometric-mean Gd(n0) per class, m³ (= m²/(cycle/m)); each class is 4× the previous.
ISO8608_GD_N0 = {c: 16e-6 * 4 ** k for k, c in enumerate("ABCDEFGH")}


class RoadError(ValueError):
    """A road parameter is invalid; the message names the field and its allowed values."""


# -- components ---------------------------------------------------------------------------------
TILE_POINTS = 2 ** 16  # grid points of one random tile (3.3 km at the 5 cm grid)
AMPLITUDES = ("fixed", "rayleigh")


@dataclass(frozen=True)
class ISO8608:
    """Random profile of ISO 8608 class ``road_class``: Gd(n) = Gd(n0)·(n/n0)^−w on [n_min, n_max].

    Harmonic superposition: each harmonic of spacing Δn has a uniform random phase and a cosine
    amplitude of sqrt(2·Gd(n)·Δn) (``amplitudes="fixed"``), or that amplitude times a Rayleigh
    factor (``"rayleigh"``: a Gaussian road, whose statistics over a finite length vary from seed
    to seed as a real road's do). The profile is a function of absolute position x alone: periodic
    tiles of ``TILE_POINTS`` grid points, each from its own seed, anchored at x = 0 and overlapped
    by half with power-complementary sine/cosine windows. So a longer road extends a shorter one
    with the same seed, point for point, and its PSD is that of one tile."""

    road_class: str = "C"
    waviness: float = 2.0
    n_min: float = 0.011  # cycle/m
    n_max: float = 2.83
    seed: int = 1
    gd_n0: float | None = None  # overrides the class level, m³
    amplitudes: str = "fixed"

    def __post_init__(self) -> None:
        if self.gd_n0 is None and self.road_class not in ISO8608_GD_N0:
            raise RoadError(f"road.class must be one of {', '.join(ISO8608_GD_N0)}, got {self.road_class!r}")
        if not 0.5 <= self.waviness <= 4.0:
            raise RoadError(f"road.waviness must be in [0.5, 4], got {self.waviness!r}")
        if not 0 < self.n_min < self.n_max:
            raise RoadError(f"road band must satisfy 0 < n_min < n_max (cycle/m), got n_min={self.n_min}, "
                            f"n_max={self.n_max}")
        if self.amplitudes not in AMPLITUDES:
            raise RoadError(f"road.amplitudes must be one of {', '.join(AMPLITUDES)}, got {self.amplitudes!r}")

    @property
    def level(self) -> float:
        return self.gd_n0 if self.gd_n0 is not None else ISO8608_GD_N0[self.road_class]

    def psd(self, n: np.ndarray) -> np.ndarray:
        """One-sided displacement PSD Gd(n), m³, zero outside the band."""
        n = np.asarray(n, float)
        out = np.zeros_like(n)
        band = (n >= self.n_min) & (n <= self.n_max)
        out[band] = self.level * (n[band] / N0_CYCLES_PER_M) ** (-self.waviness)
        return out

    def generate(self, x: np.ndarray, dx: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Height and slope on the uniform grid ``x`` of spacing ``dx`` (m; default from ``x``), whose
        nodes must be integer multiples of it (``RoadProfile`` anchors its grid so)."""
        return _overlap_add(self.tile_spectrum, x, dx)

    def tile_spectrum(self, k: int, dx: float, stream: int = 0) -> np.ndarray:
        """The rfft spectrum of random tile k (``TILE_POINTS`` points of ``dx``); ``stream`` 1 draws an
        independent tile of the same statistics (a second wheel track)."""
        entropy = [self.seed, k + 2 ** 31] + ([stream] if stream else [])  # entropy >= 0; k starts at -1
        return self._spectrum(TILE_POINTS, dx, np.random.default_rng(entropy))

    def _spectrum(self, n_pts: int, dx: float, rng: np.random.Generator) -> np.ndarray:
        n = np.fft.rfftfreq(n_pts, dx)
        dn = 1.0 / (n_pts * dx)
        amplitude = np.sqrt(2.0 * self.psd(n) * dn)  # cosine amplitude of each harmonic
        phase = rng.uniform(0.0, 2 * np.pi, n.size)
        if self.amplitudes == "rayleigh":  # |A|² exponential with the same mean: a Gaussian process
            amplitude = amplitude * np.sqrt(rng.exponential(1.0, n.size))
        return 0.5 * n_pts * amplitude * np.exp(1j * phase)


LEFT_RIGHT = ("coherent", "identical", "independent")


@dataclass(frozen=True)
class RightTrack:
    """The right wheel track of a two-track ISO 8608 road whose left track is ``left`` (the road a
    one-track car rides), of the same class.

    ``independent``: its own random tiles. ``coherent``: harmonic by harmonic, tile by tile,
    R(n) = γ(n)·L(n) + √(1 − γ(n)²)·I(n) with I the independent tile and the coherence function
    γ(n) = exp(−B·n / (L_c·n0)) of track width B, ``coherence_length_m`` L_c and n0 = 0.1 cycle/m:
    waves much longer than the track lift both wheels alike, short ones are independent. The
    cross-spectrum of the two tracks is then γ(n)·Gd(n) and each track's PSD Gd(n) (in expectation:
    with ``amplitudes: fixed`` the mixed harmonics' amplitudes scatter as a Gaussian road's do)."""

    left: ISO8608
    left_right: str = "coherent"
    track_width_m: float = 2.0
    coherence_length_m: float = 5.0

    def __post_init__(self) -> None:
        if self.left_right not in ("coherent", "independent"):
            raise RoadError(f"road.left_right of a right track must be coherent or independent, got "
                            f"{self.left_right!r} (identical: the left track itself)")
        if not (math.isfinite(self.coherence_length_m) and self.coherence_length_m > 0):
            raise RoadError(f"road.coherence_length_m must be > 0, got {self.coherence_length_m!r}")

    def coherence(self, n: np.ndarray) -> np.ndarray:
        """γ(n), the ratio of the tracks' cross-spectrum to their PSD (1 for identical tracks)."""
        if self.left_right == "independent":
            return np.zeros_like(np.asarray(n, float))
        return np.exp(-self.track_width_m * np.asarray(n, float) / (self.coherence_length_m * N0_CYCLES_PER_M))

    def generate(self, x: np.ndarray, dx: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        return _overlap_add(self.tile_spectrum, x, dx)

    def tile_spectrum(self, k: int, dx: float) -> np.ndarray:
        own = self.left.tile_spectrum(k, dx, stream=1)
        if self.left_right == "independent":
            return own
        gamma = self.coherence(np.fft.rfftfreq(TILE_POINTS, dx))
        return gamma * self.left.tile_spectrum(k, dx) + np.sqrt(1.0 - gamma ** 2) * own


def _overlap_add(tile_spectrum, x: np.ndarray, dx: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Height and slope on the grid ``x`` from periodic random tiles (``tile_spectrum(k, dx)``: rfft of
    tile k), anchored at x = 0 and overlapped by half with power-complementary sine/cosine windows:
    a longer road extends a shorter one point for point, and its PSD is that of one tile."""
    dx = float(x[1] - x[0]) if dx is None else dx
    index = np.rint(x / dx).astype(np.int64)
    first, last = int(index[0]), int(index[-1])
    half = TILE_POINTS // 2
    z, s = np.zeros(x.size), np.zeros(x.size)
    n = np.fft.rfftfreq(TILE_POINTS, dx)
    for k in range(first // half - 1, last // half + 1):  # tile k spans indices [k·half, k·half + 2·half)
        lo, hi = max(k * half, first), min((k + 2) * half, last + 1)
        if lo >= hi:
            continue
        spectrum = tile_spectrum(k, dx)
        zt, st = np.fft.irfft(spectrum, TILE_POINTS), np.fft.irfft(spectrum * (2j * np.pi * n), TILE_POINTS)
        u = slice(lo - k * half, hi - k * half)
        w, dw = _tile_window()
        z[lo - first:hi - first] += w[u] * zt[u]
        s[lo - first:hi - first] += w[u] * st[u] + dw[u] / dx * zt[u]
    return z, s


@functools.lru_cache(maxsize=1)
def _tile_window() -> tuple[np.ndarray, np.ndarray]:
    """A tile's window sin(π·u/P) over its P = TILE_POINTS points and its derivative per grid step.
    Computed once for the whole tile, so a point's weight does not depend on which part of the tile
    a road covers (vectorised sin/cos may round differently in an array's tail)."""
    angle = np.pi * np.arange(TILE_POINTS) / TILE_POINTS
    return np.sin(angle), np.cos(angle) * np.pi / TILE_POINTS


@dataclass(frozen=True)
class Bump:
    """Speed bump starting at ``x_m``: half-sine or trapezoid (ramps of ``ramp_m``) of ``height_m``."""

    x_m: float = 20.0
    height_m: float = 0.08
    length_m: float = 0.5
    shape: str = "half_sine"
    ramp_m: float = 0.1

    def __post_init__(self) -> None:
        if self.shape not in ("half_sine", "trapezoid"):
            raise RoadError(f"bump shape must be one of half_sine, trapezoid, got {self.shape!r}")
        if not self.length_m > 0:
            raise RoadError(f"bump length_m must be > 0, got {self.length_m!r}")
        if self.shape == "trapezoid" and not 0 < 2 * self.ramp_m <= self.length_m:
            raise RoadError(f"bump ramp_m must be > 0 and at most half of length_m, got {self.ramp_m!r}")

    def generate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = x - self.x_m
        inside = (u >= 0) & (u <= self.length_m)
        z, s = np.zeros_like(x), np.zeros_like(x)
        if self.shape == "half_sine":
            k = np.pi / self.length_m
            z[inside] = self.height_m * np.sin(k * u[inside])
            s[inside] = self.height_m * k * np.cos(k * u[inside])
        else:
            r, L, h = self.ramp_m, self.length_m, self.height_m
            up, top, down = inside & (u < r), inside & (u >= r) & (u <= L - r), inside & (u > L - r)
            z[up], s[up] = h * u[up] / r, h / r
            z[top] = h
            z[down], s[down] = h * (L - u[down]) / r, -h / r
        return z, s


@dataclass(frozen=True)
class Pothole:
    """A cosine-shaped dip of ``depth_m`` (> 0 goes down) and ``length_m`` starting at ``x_m``."""

    x_m: float = 20.0
    depth_m: float = 0.05
    length_m: float = 0.6

    def __post_init__(self) -> None:
        if not self.length_m > 0 or not self.depth_m > 0:
            raise RoadError(f"pothole depth_m and length_m must be > 0, got {self.depth_m!r}, {self.length_m!r}")

    def generate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = x - self.x_m
        inside = (u >= 0) & (u <= self.length_m)
        k = 2 * np.pi / self.length_m
        z, s = np.zeros_like(x), np.zeros_like(x)
        z[inside] = -0.5 * self.depth_m * (1 - np.cos(k * u[inside]))
        s[inside] = -0.5 * self.depth_m * k * np.sin(k * u[inside])
        return z, s


@dataclass(frozen=True)
class Step:
    """A step of ``height_m`` at ``x_m``, rising over ``rise_m`` along a half-cosine."""

    x_m: float = 20.0
    height_m: float = 0.03
    rise_m: float = 0.05

    def __post_init__(self) -> None:
        if not self.rise_m > 0:
            raise RoadError(f"step rise_m must be > 0, got {self.rise_m!r}")

    def generate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = np.clip((x - self.x_m) / self.rise_m, 0.0, 1.0)
        z = self.height_m * 0.5 * (1 - np.cos(np.pi * u))
        inside = (x > self.x_m) & (x < self.x_m + self.rise_m)
        s = np.where(inside, self.height_m * 0.5 * np.pi / self.rise_m * np.sin(np.pi * u), 0.0)
        return z, s


@dataclass(frozen=True)
class Sweep:
    """Swept sine from ``f_start_hz`` to ``f_end_hz`` (linear in time at ``speed_m_s``) of ``amplitude_m``,
    from ``x_m`` over ``duration_s`` of driving."""

    f_start_hz: float = 0.5
    f_end_hz: float = 20.0
    amplitude_m: float = 0.005
    speed_m_s: float = 20.0
    x_m: float = 10.0
    duration_s: float = 20.0

    def __post_init__(self) -> None:
        if not 0 < self.f_start_hz < self.f_end_hz:
            raise RoadError(f"sweep needs 0 < f_start_hz < f_end_hz, got {self.f_start_hz!r}, {self.f_end_hz!r}")
        if not self.speed_m_s > 0 or not self.duration_s > 0:
            raise RoadError("sweep speed and duration_s must be > 0")

    def generate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = (x - self.x_m) / self.speed_m_s
        inside = (t >= 0) & (t <= self.duration_s)
        rate = (self.f_end_hz - self.f_start_hz) / self.duration_s
        phase = 2 * np.pi * (self.f_start_hz * t + 0.5 * rate * t * t)
        freq = self.f_start_hz + rate * t
        z = np.where(inside, self.amplitude_m * np.sin(phase), 0.0)
        s = np.where(inside, self.amplitude_m * np.cos(phase) * 2 * np.pi * freq / self.speed_m_s, 0.0)
        return z, s


@dataclass(frozen=True)
class Measured:
    """A measured profile from a CSV with columns ``x_m,z_m``, or ``x_m,z_left_m,z_right_m`` for two
    wheel tracks (header required, x increasing); ``column`` names the heights this track reads."""

    path: str
    column: str = "z_m"

    def generate(self, x: np.ndarray, dx: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        xs, zs = read_profile_csv(self.path, self.column)
        z = np.interp(x, xs, zs, left=zs[0], right=zs[-1])
        return z, np.gradient(z, x)


PROFILE_HEADERS = (("x_m", "z_m"), ("x_m", "z_left_m", "z_right_m"))


def profile_columns(path: str | Path) -> tuple[str, ...]:
    """The height columns of a profile CSV: ("z_m",) or ("z_left_m", "z_right_m")."""
    stat = Path(path).stat()
    return _read_profile(str(path), stat.st_size, stat.st_mtime_ns)[0][1:]


MAX_PROFILE_BYTES = 256 << 20  # 256 MiB: about 10 million rows, 500 km at 5 cm
MAX_PROFILE_HEIGHT_M = 1.0  # a road surface, not a cliff


def read_profile_csv(path: str | Path, column: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read the ``x_m`` column and a height column (default the first: ``z_m``, or ``z_left_m`` of a
    two-track file); raise RoadError naming the file and the problem. At most ``MAX_PROFILE_BYTES``
    are read; every value must be a finite number, heights within ±``MAX_PROFILE_HEIGHT_M``."""
    try:
        stat = Path(path).stat()
    except OSError as exc:
        raise RoadError(f"road.csv: cannot read {path}: {exc.strerror or exc}") from None
    header, data = _read_profile(str(path), stat.st_size, stat.st_mtime_ns)
    column = header[1] if column is None else column
    if column not in header[1:]:
        raise RoadError(f"road.csv: {path} has no column {column!r}; its heights: {', '.join(header[1:])}")
    return data[:, 0], data[:, header.index(column)]


@functools.lru_cache(maxsize=8)
def _read_profile(path: str, size: int, mtime_ns: int) -> tuple[tuple[str, ...], np.ndarray]:
    """The header and the rows of a profile CSV, read once per version of the file."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_PROFILE_BYTES + 1)
    except OSError as exc:
        raise RoadError(f"road.csv: cannot read {path}: {exc.strerror or exc}") from None
    if len(raw) > MAX_PROFILE_BYTES:
        raise RoadError(f"road.csv: {path} is larger than {MAX_PROFILE_BYTES >> 20} MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RoadError(f"road.csv: {path} is not UTF-8 text (byte {exc.start})") from None
    rows = list(csv.reader(text.splitlines()))
    header = tuple(c.strip() for c in rows[0]) if rows else ()
    if header not in PROFILE_HEADERS:
        raise RoadError(f"road.csv: {path} must start with the header 'x_m,z_m' or 'x_m,z_left_m,z_right_m'")
    width = len(header)
    try:
        data = np.array([[float(v) for v in r[:width]] for r in rows[1:] if r], float)
        if data.size and data.shape[1] != width:
            raise ValueError
    except (ValueError, IndexError):
        raise RoadError(f"road.csv: {path} has a row that is not {('two', 'three')[width - 2]} numbers "
                        f"{','.join(header)}") from None
    if data.shape[0] < 2:
        raise RoadError(f"road.csv: {path} needs at least two rows")
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise RoadError(f"road.csv: {path} row {int(np.argmax(bad)) + 2} is not finite; every value must be "
                        f"a finite number")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise RoadError(f"road.csv: {path} needs strictly increasing x_m")
    if np.abs(data[:, 1:]).max() > MAX_PROFILE_HEIGHT_M:
        raise RoadError(f"road.csv: {path} has a height beyond ±{MAX_PROFILE_HEIGHT_M:g} m (allowed: within "
                        f"±{MAX_PROFILE_HEIGHT_M:g} m)")
    return header, data


Component = ISO8608 | RightTrack | Bump | Pothole | Step | Sweep | Measured


# -- the assembled profile ------------------------------------------------------------------------
GRIDDED = (ISO8608, RightTrack, Measured)


def _hermite(t, z0, z1, s0, s1, dx):
    """Cubic Hermite height and slope at fraction ``t`` of a grid cell of ``dx`` (m), from the end
    heights and end slopes × dx; floats or arrays alike."""
    t2 = t * t
    t3 = t2 * t
    z = (2 * t3 - 3 * t2 + 1) * z0 + (t3 - 2 * t2 + t) * s0 + (3 * t2 - 2 * t3) * z1 + (t3 - t2) * s1
    slope = ((6 * t2 - 6 * t) * (z0 - z1) + (3 * t2 - 4 * t + 1) * s0 + (3 * t2 - 2 * t) * s1) / dx
    return z, slope


@dataclass
class RoadProfile:
    """Sum of components from ``x_start`` to ``x_end`` (m).

    Random and measured components live on a uniform grid of spacing ``dx`` (m) with their exact
    slopes, and are read between nodes by cubic Hermite interpolation (fourth-order accurate, its
    derivative consistent with its height); events are evaluated analytically where they are read.
    So memory grows with road length only as (x, z, slope) on a 5 cm grid, whatever the events.
    """

    components: Sequence[Component]
    x_start: float
    x_end: float
    dx: float = 0.05
    fade_in_m: float = 10.0  # raised-cosine fade of the random part over x = 0..fade_in_m (level before it)
    envelope_m: float = 0.0  # tyre contact-patch moving-average length (0 = point contact)
    first: int = field(init=False, repr=False)  # index of the first grid node: x[0] = first·dx
    x: np.ndarray = field(init=False, repr=False)
    z: np.ndarray = field(init=False, repr=False)
    slope: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.x_end > self.x_start:
            raise RoadError(f"road length must be > 0 m, got {self.x_start}..{self.x_end}")
        if not self.dx > 0:
            raise RoadError(f"road grid dx must be > 0, got {self.dx}")
        if self.envelope_m < 0:
            raise RoadError(f"road.envelope_m must be >= 0, got {self.envelope_m}")
        # The grid's nodes are integer multiples of dx, so a road is the same function of x whatever
        # its extent (the random part is anchored at x = 0).
        first = self.first = math.floor(self.x_start / self.dx)
        n = int(math.ceil(self.x_end / self.dx)) - first + 1
        # x, z and slope, and the same again while a random component is summed in.
        check_bytes(6 * 8 * n, f"a road of {self.x_end - self.x_start:.4g} m on a {self.dx:g} m grid",
                    "shorten it (duration_s, speed_kmh or --length-m)")
        self.x = self.dx * (first + np.arange(n))
        z, s = np.zeros(n), np.zeros(n)
        for comp in self.components:
            if isinstance(comp, GRIDDED):
                zc, sc = comp.generate(self.x, self.dx)
                if isinstance(comp, (ISO8608, RightTrack)) and self.fade_in_m > 0:
                    # From x = 0, where the front wheel starts, not from the grid's start behind the
                    # rear wheel: every wheel then starts on level road at rest (the fade began 5 m
                    # behind, and the front tyre started on half the random height: 1.5 cm under it).
                    head = slice(0, max(0, min(n, int(math.ceil((self.fade_in_m - self.x[0]) / self.dx)) + 1)))
                    zc[head], sc[head] = _fade_in(self.x[head], zc[head], sc[head], self.fade_in_m)
                z += zc
                s += sc
                del zc, sc
        self.z, self.slope = z, s
        self._events = [c for c in self.components if not isinstance(c, GRIDDED)]
        # Contact-patch enveloping: the mean over the patch, by an odd number of points across it.
        k = max(1, int(math.ceil(self.envelope_m / 0.02))) | 1 if self.envelope_m > 0 else 1
        self._patch = np.linspace(-self.envelope_m / 2, self.envelope_m / 2, k) if k > 1 else np.zeros(1)

    def _point(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height and slope of the point-contact road at ``x`` (array, m)."""
        # Cell and fraction from the absolute position alone, so they do not depend on the grid's extent.
        u = x / self.dx
        cell = np.floor(u)
        t = u - cell
        i = cell.astype(np.int64) - self.first
        below, above = i < 0, i > self.x.size - 2
        i = np.clip(i, 0, self.x.size - 2)
        t = np.where(below, 0.0, np.where(above, 1.0, t))
        z, slope = _hermite(t, self.z[i], self.z[i + 1], self.slope[i] * self.dx, self.slope[i + 1] * self.dx, self.dx)
        outside = (x < self.x[0]) | (x > self.x[-1])
        slope = np.where(outside, 0.0, slope)
        for event in self._events:
            ze, se = event.generate(x)
            z = z + ze
            slope = slope + se
        return z, slope

    def _point_scalar(self, x: float) -> tuple[float, float]:
        """`_point` for one Python float, without numpy's per-call overhead (ODE right-hand sides)."""
        u = x / self.dx
        cell = math.floor(u)
        t = u - cell
        i = cell - self.first
        if i < 0:
            i, t = 0, 0.0
        elif i > self.x.size - 2:
            i, t = self.x.size - 2, 1.0
        z, slope = _hermite(t, float(self.z[i]), float(self.z[i + 1]), float(self.slope[i]) * self.dx,
                            float(self.slope[i + 1]) * self.dx, self.dx)
        inside = float(self.x[0]) <= x <= float(self.x[-1])
        return z, slope if inside else 0.0

    def height_slope(self, x: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and slope dz/dx (–) the tyre sees at ``x`` (m), enveloped over the patch."""
        if isinstance(x, float) and self._patch.size == 1 and not self._events:
            return self._point_scalar(x)
        x = np.asarray(x, float)
        if self._patch.size == 1:
            return self._point(x)
        zs, ss = self._point(x[..., None] + self._patch)
        return zs.mean(axis=-1), ss.mean(axis=-1)

    def height(self, x: np.ndarray | float) -> np.ndarray:
        return self.height_slope(x)[0]

    def sample(self, time: np.ndarray, speed_m_s: float | np.ndarray, *, offset_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Height (m) and its time derivative (m/s) under a wheel ``offset_m`` behind the front one,
        the front wheel starting at x = 0.

        ``speed_m_s`` is a constant or an array like ``time`` (time-varying speed, m/s).
        """
        time = np.asarray(time, float)
        speed = np.broadcast_to(np.asarray(speed_m_s, float), time.shape)
        if np.any(speed < 0):
            raise RoadError("road.speed must be >= 0")
        if speed.ndim and speed.size > 1 and not np.all(speed == speed.flat[0]):
            dist = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(time))]) + speed[0] * time[0]
        else:
            dist = speed * time
        z, slope = self.height_slope(dist - offset_m)  # the front wheel is at x = 0 at t = 0
        return z, slope * speed


def _fade_in(u: np.ndarray, z: np.ndarray, s: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    w = np.where(u < length, 0.5 * (1 - np.cos(np.pi * np.clip(u / length, 0, 1))), 1.0)
    dw = np.where(u < length, 0.5 * np.pi / length * np.sin(np.pi * np.clip(u / length, 0, 1)), 0.0)
    return z * w, s * w + z * dw
