"""Persistent mismatch of a scenario set: what stays wrong for a whole run.

The paper's integrators (eqs. 20–23) are there to reject a persistent polynomial
uncertainty E_n (eq. 18); the Sec. 5.2 actuator noise is zero-mean and fresh at every
step, which integrators cannot reject. A ``[mismatch]`` section of a scenario set draws,
per scenario and from the SeedSequence like everything else:

* ``gain_V``, ``gain_W`` — an actuator gain error held for the run: V ← V(1 + δ_V),
  W ← W(1 + δ_W);
* ``theta_bias`` — a bias of the Pioneer's parameters: each θ_i × (1 + β_i), β_i drawn
  independently from the range (a number is the same bias for every θ_i);
* ``wheel_radius``, ``track`` — relative wheel radius and track errors ε_r, ε_b of a
  differential drive: V = r(ω_R + ω_L)/2 and W = r(ω_R − ω_L)/b, so the commands are
  scaled by (1 + ε_r) and (1 + ε_r)/(1 + ε_b);
* ``E_constant``, ``E_ramp`` — the E_n of eq. (18), c + r·n on the position, with
  |c| (m per sample) and |r| (m per sample²) drawn from the ranges, each in a uniform
  direction;
* ``noise_x``, ``noise_y``, ``noise_theta`` — σ of a Gaussian pose measurement noise per
  axis (m, m, rad): the controller sees the pose plus the noise, the cost the true pose;
* ``delay`` — a control delay of d samples (integers, uniform over [low, high]).

``probability``: the share of scenarios that get a mismatch (default 1). The numbers
come from ``SeedSequence(seed, spawn_key=(1000, stream, i, 2))`` in the order of the
list above, the noise sequence from ``(1000, stream, i, 3)``; a set without the section
draws exactly what it drew before. docs/scenario-sets.md.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import LinterpError

__all__ = ["MISMATCH_KEYS", "parse_mismatch", "draw_mismatch"]

# key -> (low, high) bounds of the range
MISMATCH_KEYS = {
    "gain_V": (-0.9, 1.0),
    "gain_W": (-0.9, 1.0),
    "theta_bias": (-0.5, 0.5),
    "wheel_radius": (-0.5, 0.5),
    "track": (-0.5, 0.5),
    "E_constant": (0.0, 0.1),
    "E_ramp": (0.0, 1e-3),
    "noise_x": (0.0, 1.0),
    "noise_y": (0.0, 1.0),
    "noise_theta": (0.0, 1.0),
    "delay": (0.0, 64.0),
}


def parse_mismatch(sec: dict) -> dict:
    """{key: Range} of every key given, and ``probability`` (a float in [0, 1])."""
    from .sets import Range, _number

    out: dict = {"probability": _number("mismatch.probability", sec.get("probability", 1.0), 0, 1)}
    for key, (lo, hi) in MISMATCH_KEYS.items():
        if key in sec:
            out[key] = Range.parse(f"mismatch.{key}", sec[key], lo, hi)
    if "delay" in out and any(
        a != math.floor(a) or b != math.floor(b) for a, b in out["delay"].intervals
    ):
        raise LinterpError("scenario set key 'mismatch.delay' must hold integers (samples)")
    return out


def _value(mm: dict, key: str, u: float) -> float:
    return mm[key].sample(u) if key in mm else 0.0


def _direction(magnitude: float, u: float) -> np.ndarray:
    a = 2.0 * math.pi * u
    return np.array([magnitude * math.cos(a), magnitude * math.sin(a), 0.0])


def draw_mismatch(sset, sc, seed: int, stream: int):
    """Scenario ``sc`` with its mismatch drawn (module docstring), as a new DrawnScenario."""
    mm = sset.mismatch
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1000, stream, sc.index, 2)))
    u = rng.random(18)  # a fixed layout, whatever keys the set gives
    if not u[0] < mm["probability"]:
        return sc
    gV, gW = _value(mm, "gain_V", u[1]), _value(mm, "gain_W", u[2])
    beta = np.array([_value(mm, "theta_bias", x) for x in u[3:9]])
    er, eb = _value(mm, "wheel_radius", u[9]), _value(mm, "track", u[10])
    gain = np.array([(1.0 + gV) * (1.0 + er) - 1.0, (1.0 + gW) * (1.0 + er) / (1.0 + eb) - 1.0])
    N = sset.n_steps
    E = None
    if "E_constant" in mm or "E_ramp" in mm:
        c = _direction(_value(mm, "E_constant", u[11]), u[12])
        r = _direction(_value(mm, "E_ramp", u[13]), u[14])
        E = c[None, :] + r[None, :] * np.arange(N, dtype=float)[:, None]
    sigma = np.array(
        [
            _value(mm, k, x)
            for k, x in zip(("noise_x", "noise_y", "noise_theta"), u[15:18], strict=True)
        ]
    )
    noise = None
    if sigma.any():
        nrng = np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(1000, stream, sc.index, 3))
        )
        noise = nrng.standard_normal((N + 1, 3)) * sigma
    delay = 0
    if "delay" in mm:
        lo, hi = mm["delay"].intervals[0][0], mm["delay"].intervals[-1][1]
        delay = int(min(lo + math.floor(rng.random() * (hi - lo + 1)), hi))
    deltas = sc.deltas
    if gain.any():
        deltas = (1.0 + sc.deltas) * (1.0 + gain) - 1.0
    theta = sc.theta * (1.0 + beta) if beta.any() else sc.theta
    return dataclasses.replace(
        sc, gain=gain, E=E, noise=noise, delay=delay, deltas=deltas, theta=theta
    )
