"""The package version: the one place it is written (pyproject reads it from here), and
the versions of the numerical libraries that every result file records."""

from __future__ import annotations

from functools import cache

__version__ = "0.1.0"


@cache
def _dist_version(name: str) -> str:
    """The installed distribution's version, read from its metadata (no import: reading
    MuJoCo's version does not load MuJoCo)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"


def library_versions(plant: str | None = None, *, scipy: bool = False) -> dict[str, str]:
    """The versions of the libraries that computed a result: numpy always (every plant
    and controller, eqs. (9)-(27), is numpy arithmetic), mujoco when the plant is
    MuJoCo's, scipy when the result used it (Sobol points, CMA-ES's logistic map,
    Clopper-Pearson bounds). No clock time: the same run on one machine records the
    same versions, so its files keep their bytes."""
    import numpy

    out = {"numpy": numpy.__version__}
    if scipy:
        out["scipy"] = _dist_version("scipy")
    if plant == "mujoco":
        out["mujoco"] = _dist_version("mujoco")
    return out
