"""Reference trajectories sampled at Ts, with first and second time derivatives.

Every reference is a :class:`Reference`: arrays ``x, y, dx, dy, ddx, ddy`` of length
n_steps + 1 (samples t_0 .. t_N), so a run of N control steps can read z_ref,n+1 at its
last step. The linear-interpolation controller needs only positions; the baselines
(VFO, Kanayama) need the derivatives.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import LinterpError

__all__ = [
    "Reference",
    "line",
    "sinusoid",
    "square",
    "circle",
    "lemniscate",
    "from_csv",
    "make_reference",
]


@dataclass(frozen=True)
class Reference:
    """A reference (x_ref, y_ref) sampled at t_n = n·Ts, n = 0..N, with derivatives.

    Each array has shape (N+1,), one reference shared by every batch member, or
    (N+1, batch), one reference per batch member (``reference.x[n]`` is then a row of
    the batch, and every controller and the engine broadcast over it).
    """

    Ts: float
    x: np.ndarray
    y: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    ddx: np.ndarray
    ddy: np.ndarray
    name: str = "reference"

    @property
    def n_steps(self) -> int:
        """Number of control steps N the reference supports (samples − 1)."""
        return self.x.shape[0] - 1

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.x.shape[0]) * self.Ts

    @property
    def heading(self) -> np.ndarray:
        """Tangent direction atan2(ẏ, ẋ), unwrapped along time."""
        return np.unwrap(np.arctan2(self.dy, self.dx), axis=0)

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.dx, self.dy)

    @cached_property
    def step_scale(self) -> np.ndarray | float:
        """Largest distance between consecutive samples, max_n ‖z_ref,n+1 − z_ref,n‖ in m:
        the reference's top speed × Ts (0 for a reference that never moves). A float, or
        shape (batch,) for a reference per batch member. Computed once per reference; the
        linear-interpolation controller scales its stand-still threshold by it."""
        if self.x.shape[0] < 2:
            return 0.0 if np.ndim(self.x) == 1 else np.zeros(self.x.shape[1])
        step = np.hypot(np.diff(self.x, axis=0), np.diff(self.y, axis=0))
        scale = step.max(axis=0)
        return float(scale) if np.ndim(scale) == 0 else scale

    @property
    def angular_rate(self) -> np.ndarray:
        """ω_ref = (ẋÿ − ẏẍ)/(ẋ² + ẏ²), 0 where the reference stands still."""
        v2 = self.dx**2 + self.dy**2
        num = self.dx * self.ddy - self.dy * self.ddx
        return np.divide(num, v2, out=np.zeros_like(num), where=v2 > 1e-12)


def _check_positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise LinterpError(f"{name} must be a finite number > 0; got {value!r}")
    return float(value)


# A reference holds six float64 arrays; 10⁷ samples (the cap on simulation.n_steps) are
# 480 MB. Longer ones are refused before anything is allocated, with the size they need.
MAX_SAMPLES = 10_000_000
_BYTES_PER_SAMPLE = 6 * 8


def _size(nbytes: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if nbytes < 1000 or unit == "PB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1000
    return f"{nbytes:.3g} PB"  # pragma: no cover


def check_samples(n: float, what: str = "trajectory duration / Ts") -> int:
    """Refuse a reference of more than :data:`MAX_SAMPLES` samples, naming its size."""
    if not n <= MAX_SAMPLES:
        raise LinterpError(
            f"{what} gives {n:.4g} samples, which would need {_size(n * _BYTES_PER_SAMPLE)} "
            f"for the reference alone; at most {MAX_SAMPLES:.0e} samples"
        )
    return int(n)


def _times(Ts: float, duration: float) -> np.ndarray:
    Ts = _check_positive("Ts", Ts)
    duration = _check_positive("duration", duration)
    n = check_samples(round(duration / Ts))
    if n < 1:
        raise LinterpError(f"duration must be at least one sampling period Ts={Ts}; got {duration}")
    return np.arange(n + 1) * Ts


def line(
    Ts: float,
    duration: float,
    speed: float = 0.2,
    heading: float = 0.0,
    start: tuple[float, float] = (0.0, 0.0),
) -> Reference:
    """Straight line at constant speed: the reference where the nonlinear terms h vanish."""
    t = _times(Ts, duration)
    c, s = np.cos(heading), np.sin(heading)
    z = np.zeros_like(t)
    return Reference(
        Ts,
        start[0] + speed * c * t,
        start[1] + speed * s * t,
        z + speed * c,
        z + speed * s,
        z.copy(),
        z.copy(),
        "line",
    )


def sinusoid(
    Ts: float,
    duration: float = 60.0,
    amplitude: float = 1.0,
    omega: float = 0.2,
    speed: float = 0.2,
    start: tuple[float, float] = (0.0, 0.0),
) -> Reference:
    """x_ref = x0 + speed·t, y_ref = y0 + amplitude·sin(omega·t) (paper Sec. 4; docs/reproduction.md)."""
    t = _times(Ts, duration)
    _check_positive("omega", omega)
    return Reference(
        Ts,
        start[0] + speed * t,
        start[1] + amplitude * np.sin(omega * t),
        np.full_like(t, speed),
        amplitude * omega * np.cos(omega * t),
        np.zeros_like(t),
        -amplitude * omega**2 * np.sin(omega * t),
        "sinusoid",
    )


def square(
    Ts: float,
    side: float = 2.0,
    speed: float = 0.3,
    start: tuple[float, float] = (1.0, 1.0),
    laps: float = 1.0,
) -> Reference:
    """Square traversed counter-clockwise at constant speed from ``start`` (paper Sec. 5.1).

    The velocity jumps at the corners; derivatives there are the one-sided values of
    the segment being entered, and accelerations are zero (a corner is an impulse).
    """
    side = _check_positive("side", side)
    speed = _check_positive("speed", speed)
    laps = _check_positive("laps", laps)
    t = _times(Ts, laps * 4 * side / speed)
    s = (speed * t) % (4 * side)
    seg = np.minimum((s // side).astype(int), 3)
    u = s - seg * side
    dirs = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    corners = np.array([[0.0, 0.0], [side, 0.0], [side, side], [0.0, side]])
    pos = corners[seg] + dirs[seg] * u[:, None]
    vel = dirs[seg] * speed
    z = np.zeros_like(t)
    return Reference(
        Ts, start[0] + pos[:, 0], start[1] + pos[:, 1], vel[:, 0], vel[:, 1], z, z.copy(), "square"
    )


def circle(
    Ts: float,
    radius: float = 1.5,
    speed: float = 0.3,
    start: tuple[float, float] = (1.5, 0.0),
    duration: float | None = None,
    laps: float = 1.0,
) -> Reference:
    """Circle of ``radius`` traversed counter-clockwise from ``start`` (paper Sec. 5.3).

    The circle passes through ``start`` with its centre at start − (radius, 0), so the
    paper's three radii 1.5, 2.5, 3.5 m all begin at (1.5 m, 0) heading +y.
    """
    radius = _check_positive("radius", radius)
    speed = _check_positive("speed", speed)
    if duration is None:
        duration = laps * 2 * np.pi * radius / speed
    t = _times(Ts, duration)
    w = speed / radius
    cx, cy = start[0] - radius, start[1]
    c, s = np.cos(w * t), np.sin(w * t)
    return Reference(
        Ts,
        cx + radius * c,
        cy + radius * s,
        -speed * s,
        speed * c,
        -speed * w * c,
        -speed * w * s,
        f"circle r={radius:g}",
    )


def lemniscate(
    Ts: float,
    duration: float = 60.0,
    a: float = 1.5,
    omega: float = 0.15,
    center: tuple[float, float] = (0.0, 0.0),
) -> Reference:
    """Figure-eight (lemniscate of Gerono): x = a·sin(ωt), y = (a/2)·sin(2ωt)."""
    t = _times(Ts, duration)
    a = _check_positive("a", a)
    w = _check_positive("omega", omega)
    return Reference(
        Ts,
        center[0] + a * np.sin(w * t),
        center[1] + 0.5 * a * np.sin(2 * w * t),
        a * w * np.cos(w * t),
        a * w * np.cos(2 * w * t),
        -a * w**2 * np.sin(w * t),
        -2 * a * w**2 * np.sin(2 * w * t),
        "lemniscate",
    )


def _derivatives(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.gradient(v, t, edge_order=2)
    return d, np.gradient(d, t, edge_order=2)


# a reference of 10 h at 1 kHz is about 1 MB of t, x, y: 64 MiB is far beyond any real one
CSV_MAX_BYTES = 64 * 2**20


def _csv_rows(path: Path) -> list[list[str]]:
    """The rows of a CSV file; a file that is not text, or not CSV, is one error. Only a
    regular file of at most CSV_MAX_BYTES is read (a device such as /dev/zero never
    ends a line)."""
    if not path.is_file():
        what = "does not exist" if not path.exists() else (
            "is a directory" if path.is_dir() else "is not a regular file")  # fmt: skip
        raise LinterpError(f"trajectory file {str(path)!r} cannot be read: it {what}")
    if path.stat().st_size > CSV_MAX_BYTES:
        raise LinterpError(
            f"trajectory file {str(path)!r} is larger than {CSV_MAX_BYTES // 2**20} MiB"
        )
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            return list(csv.reader(fh))
    except OSError as exc:
        raise LinterpError(f"trajectory file {str(path)!r} cannot be read: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise LinterpError(
            f"trajectory file {str(path)!r} is not a UTF-8 text CSV (byte {exc.start} is not text)"
        ) from None
    except csv.Error as exc:  # a field over csv's 128 KiB limit, a NUL byte, …
        raise LinterpError(
            f"trajectory file {str(path)!r} is not a CSV of t, x, y: {exc}"
        ) from None


def from_csv(path: str | Path, Ts: float, resample: bool = False) -> Reference:
    """Load a reference from a CSV with columns t, x, y (header row required).

    ``t`` must be strictly increasing and every value finite. If the spacing is not Ts
    (to 1e-9 s) the file is refused unless ``resample=True``, in which case x and y are
    linearly interpolated onto t_0 + n·Ts. Derivatives come from second-order finite
    differences.
    """
    Ts = _check_positive("Ts", Ts)
    path = Path(path)
    rows = _csv_rows(path)
    if not rows:
        raise LinterpError(f"trajectory file {str(path)!r} is empty")
    header = [h.strip().lower() for h in rows[0]]
    if not {"t", "x", "y"} <= set(header):
        raise LinterpError(
            f"trajectory file {str(path)!r} needs a header with columns t, x, y; got {rows[0]}"
        )
    idx = [header.index(c) for c in ("t", "x", "y")]
    data = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            data.append([float(row[i]) for i in idx])
        except (ValueError, IndexError) as exc:
            raise LinterpError(
                f"trajectory file {str(path)!r} line {lineno}: not three numbers"
            ) from exc
    arr = np.array(data, dtype=float).reshape(-1, 3)
    if arr.shape[0] < 3:
        raise LinterpError(
            f"trajectory file {str(path)!r} needs at least 3 samples; got {arr.shape[0]}"
        )
    if not np.isfinite(arr).all():
        bad = int(np.argwhere(~np.isfinite(arr))[0, 0]) + 2
        raise LinterpError(f"trajectory file {str(path)!r} line {bad}: non-finite value")
    t, x, y = arr.T
    dt = np.diff(t)
    if (dt <= 0).any():
        bad = int(np.argmax(dt <= 0)) + 3
        raise LinterpError(
            f"trajectory file {str(path)!r} line {bad}: t must be strictly increasing"
        )
    if np.abs(dt - Ts).max() > 1e-9:
        if not resample:
            raise LinterpError(
                f"trajectory file {str(path)!r}: sample spacing {dt.min():g}..{dt.max():g} s "
                f"differs from Ts={Ts:g} s; pass resample=True to interpolate explicitly"
            )
        n = check_samples(
            np.floor((t[-1] - t[0]) / Ts + 1e-9) + 1, f"trajectory file {str(path)!r}"
        )
        tn = t[0] + np.arange(n) * Ts
        x, y, t = np.interp(tn, t, x), np.interp(tn, t, y), tn
    dx, ddx = _derivatives(t, x)
    dy, ddy = _derivatives(t, y)
    return Reference(Ts, x, y, dx, dy, ddx, ddy, path.stem)


_BUILDERS = {
    "line": line,
    "sinusoid": sinusoid,
    "square": square,
    "circle": circle,
    "lemniscate": lemniscate,
}


def make_reference(kind: str, Ts: float, **params) -> Reference:
    """Build a reference by name: line, sinusoid, square, circle, lemniscate, csv."""
    if kind == "csv":
        params = dict(params)
        path = params.pop("path")
        return from_csv(path, Ts, **params)
    try:
        builder = _BUILDERS[kind]
    except KeyError:
        raise LinterpError(
            f"trajectory kind must be one of {sorted([*_BUILDERS, 'csv'])}; got {kind!r}"
        ) from None
    try:
        with np.errstate(all="ignore"):  # overflow is checked below, on the result
            ref = builder(Ts, **params)
    except TypeError as exc:
        raise LinterpError(f"trajectory {kind!r}: {exc}") from None
    except OverflowError:
        ref = None
    if ref is None or not all(
        np.isfinite(a).all() for a in (ref.x, ref.y, ref.dx, ref.dy, ref.ddx, ref.ddy)
    ):
        given = ", ".join(f"{k}={v!r}" for k, v in sorted(params.items()))
        raise LinterpError(
            f"trajectory {kind!r} overflows (non-finite samples or derivatives) with {given}"
        )
    return ref
