"""linterp: linear-interpolation trajectory-tracking controllers for wheeled mobile robots.

Implements Scaglia et al.'s controller family (p = 0, 1, 2, … integrators), batched
closed-loop simulation, Monte Carlo tuning and paper-ready reporting.
"""

# Names are imported on first use (PEP 562), so that ``import linterp`` — and with it
# ``linterp --help`` — does not pay for numpy and the numerics until they are needed.
_EXPORTS = {
    "V_LAWS": "core.controllers",
    "LinearInterpolation": "core.controllers",
    "hard_controller": "core.controllers",
    "CostWindow": "core.cost",
    "SimulationResult": "core.engine",
    "simulate": "native.run",
    "LinterpError": "errors",
    "characteristic_polynomial": "core.gains",
    "gains_from_roots": "core.gains",
    "PIONEER_PARAMETERS": "plants",
    "ActuatorDisturbance": "plants",
    "Kinematic": "plants",
    "MobileSim": "plants",
    "Pioneer": "plants",
    "UncertainKinematic": "plants",
    "make_plant": "plants",
    "Scenario": "scenario",
    "load_config": "scenario",
    "tune": "tuning",
    "search": "api",
    "robust_tune": "api",
    "validate": "api",
    "run_experiments": "experiments",
    "ControllerFamily": "core.families",
    "Reference": "core.trajectories",
    "circle": "core.trajectories",
    "from_csv": "core.trajectories",
    "lemniscate": "core.trajectories",
    "line": "core.trajectories",
    "make_reference": "core.trajectories",
    "sinusoid": "core.trajectories",
    "square": "core.trajectories",
}


def __getattr__(name: str):
    import importlib

    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    try:  # submodules as attributes, e.g. linterp.cost, as after an eager import
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))


from ._version import __version__  # noqa: E402

__all__ = [
    "V_LAWS",
    "ActuatorDisturbance",
    "CostWindow",
    "Kinematic",
    "LinearInterpolation",
    "LinterpError",
    "MobileSim",
    "PIONEER_PARAMETERS",
    "Pioneer",
    "Reference",
    "SimulationResult",
    "UncertainKinematic",
    "characteristic_polynomial",
    "circle",
    "from_csv",
    "gains_from_roots",
    "hard_controller",
    "lemniscate",
    "line",
    "make_plant",
    "make_reference",
    "simulate",
    "sinusoid",
    "square",
    "Scenario",
    "load_config",
    "tune",
    "search",
    "robust_tune",
    "validate",
    "run_experiments",
    "ControllerFamily",
    "__version__",
]
