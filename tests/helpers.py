"""Shared test constants and helpers: the paper's Ts, the Table 1 start, small configs."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from unittest import mock

import numpy as np
from hypothesis import strategies as st

import linterp as L
from linterp.core.controllers import ANTIWINDUP, V_LAWS, LinearInterpolation
from linterp.scenario.config import load_config

ROOT = Path(__file__).resolve().parents[1]
TABLE1 = ROOT / "configs" / "table1.toml"

# 8 s of the Table 1 scenario: long enough for the integrators to matter, short enough that
# a 30-run tuning takes a fraction of a second.
SHORT = ["simulation.n_steps=80"]


def small_config(*extra: str):
    return load_config(TABLE1, [*SHORT, *extra])


TS = 0.1  # the paper's sampling period (Sec. 4.1)

# The decided Table 1 scenario (docs/reproduction.md): robot on the reference, already moving with it.
TABLE1_POSE0 = (0.0, 0.0, np.pi / 4)
TABLE1_SPEEDS0 = (float(np.hypot(0.2, 0.2)), 0.0)


def two_sample_reference(x0, y0, x1, y1, Ts=TS):
    """A reference with samples n = 0, 1 only (derivatives unused by the LI controller)."""
    z = np.zeros(2)
    return L.Reference(Ts, np.array([x0, x1]), np.array([y0, y1]), z, z, z, z, "two-point")


def stopping_reference(Ts=TS, speed=0.2, heading=0.0, t_stop=10.0, duration=30.0, start=(0.0, 0.0)):
    """A straight line at ``speed`` that stands still from ``t_stop`` on: z_ref(t) = start
    + speed·min(t, t_stop)·(cos, sin)(heading); x_ref = min(0.2 t, 2) with the defaults."""
    t = np.arange(int(round(duration / Ts)) + 1) * Ts
    s = speed * np.minimum(t, t_stop)
    v = np.where(t < t_stop, speed, 0.0)
    c, sn = np.cos(heading), np.sin(heading)
    z = np.zeros_like(t)
    return L.Reference(Ts, start[0] + s * c, start[1] + s * sn, v * c, v * sn, z, z.copy(), "stop")


def alive(pid: int) -> bool:
    """True while process ``pid`` exists and is not a zombie (Linux /proc)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


_LIBM_ATAN2 = None


@contextlib.contextmanager
def pinned_atan2():
    """numpy's arctan2 replaced by the C library's (elementwise ``math.atan2``), so that the
    numpy reference computes the compiled loop's arithmetic exactly (tests/native)."""
    global _LIBM_ATAN2
    if _LIBM_ATAN2 is None:
        _LIBM_ATAN2 = np.vectorize(math.atan2, otypes=[float])
    with mock.patch.object(np, "arctan2", lambda y, x: _LIBM_ATAN2(y, x)):
        yield


@st.composite
def li_controllers(draw, B: int, low: float = 0.5, **extra):
    """A batch of B linear-interpolation controllers: p = 0..6 roots in (low, 0.99), any V
    law and anti-windup mode with its settings; ``extra`` maps further keywords to their
    strategies (e.g. theta_ref0, hold)."""
    p = draw(st.integers(0, 6))
    roots = draw(st.lists(st.floats(low, 0.99), min_size=(p + 1) * B, max_size=(p + 1) * B))
    aw = draw(st.sampled_from(ANTIWINDUP))
    kw = dict(v_law=draw(st.sampled_from(V_LAWS)), antiwindup=aw)
    kw |= {name: draw(strategy) for name, strategy in extra.items()}
    if aw in ("conditional", "backcalc") or draw(st.booleans()):
        kw["limits"] = (draw(st.floats(0.2, 2.0)), draw(st.floats(0.5, 3.0)))
        kw["saturate_output"] = draw(st.booleans())
    if aw == "clamp":
        kw["clamp"] = draw(st.floats(1e-3, 0.5))
    if aw == "conditional" and draw(st.booleans()):
        kw["gate"] = draw(st.floats(0.01, 1.0))
    if aw == "backcalc":
        kw["k_aw"] = draw(st.floats(0.05, 1.0))
        if draw(st.booleans()):
            kw["accel_limits"] = (draw(st.floats(0.1, 1.0)), draw(st.floats(0.5, 3.0)))
    return LinearInterpolation.from_roots(np.array(roots).reshape(B, p + 1), TS, **kw)


def chromium() -> str | None:
    """The headless browser of the HTML tests (Debian's chromium package), or None."""
    import shutil

    return next(
        (shutil.which(c) for c in ("chromium", "chromium-browser", "google-chrome")
         if shutil.which(c)), None,
    )  # fmt: skip


def chromium_flags(tmp: Path) -> list[str]:
    """Headless, offline (no background connections on a closed network), a fresh profile."""
    return [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--no-first-run", "--disable-component-update", "--disable-sync",
        f"--user-data-dir={tmp / 'profile'}",
    ]  # fmt: skip
