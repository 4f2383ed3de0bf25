"""Option checking for the public calls (issue 12): every bad option is a ValueError, never a
TypeError from the C++ boundary, and integers are integers (Python int or any numpy integer,
never a bool, a float or a string).

    o = sample_options(method="area", resolution=np.int64(3), max_r=8, ...)   # normalised dict
    _core._sample(mesh, images, face_r=face_r, **o)

The ranges themselves are checked in the C++ core (validate_options); these helpers check the
types and turn numpy scalars into plain Python values.
"""
from __future__ import annotations

import math
import numbers
import operator
from typing import Any, Callable, Optional, Sequence

__all__ = ["integer", "real", "boolean", "choice", "callback", "resolution_policy", "sample_options",
           "pack_options"]


def _numpy_bool(value: Any) -> bool:
    return type(value).__name__ in ("bool_", "bool") and hasattr(value, "dtype")


def integer(name: str, value: Any, lo: Optional[int] = None, hi: Optional[int] = None) -> int:
    """`value` as a Python int: int or numpy integer (no bool, float or str), within [lo, hi]."""
    if (isinstance(value, (bool, float, str, bytes)) or _numpy_bool(value)
            or not hasattr(type(value), "__index__")):
        raise ValueError(f"{name} must be an integer, not {type(value).__name__} {value!r}")
    v = operator.index(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} = {v} is out of range [{lo_s}, {hi_s}]")
    return int(v)


def real(name: str, value: Any, lo: Optional[float] = None, hi: Optional[float] = None) -> float:
    """`value` as a finite Python float: int, float or numpy number (no bool, str), in [lo, hi]."""
    if isinstance(value, bool) or _numpy_bool(value) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, not {type(value).__name__} {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, not {v}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{name} = {v} is out of range [{lo}, {hi}]")
    return v


def boolean(name: str, value: Any) -> bool:
    """`value` as a bool: True/False or numpy.bool_ (no 0/1, no strings)."""
    if isinstance(value, bool):
        return value
    if _numpy_bool(value):
        return bool(value)
    raise ValueError(f"{name} must be True or False, not {type(value).__name__} {value!r}")


def choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """`value` as one of the strings `choices`."""
    if not isinstance(value, str) or value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {allowed}, not {value!r}")
    return value


def callback(name: str, value: Any) -> Optional[Callable]:
    """None or a callable."""
    if value is not None and not callable(value):
        raise ValueError(f"{name} must be a callable or None, not {type(value).__name__}")
    return value


def resolution_policy(value: Any, max_level: int):
    """(policy, r, target) of a resolution: an integer r (numpy integers too), "density", or an
    object with an `rmse` attribute (meshcolors.ErrorTarget)."""
    if isinstance(value, str):
        if value != "density":
            raise ValueError(f"resolution must be an int r, 'density' or ErrorTarget(rmse=...), not {value!r}")
        return "density", 0, 0.0
    if hasattr(value, "rmse") and not isinstance(value, numbers.Number):
        return "error", 0, real("ErrorTarget.rmse", value.rmse, 0.0)
    try:
        r = integer("resolution", value, 0, max_level)
    except ValueError as e:
        if isinstance(value, numbers.Integral) and not isinstance(value, bool):
            raise  # an integer out of range: say so
        raise ValueError(f"resolution must be an int r, 'density' or ErrorTarget(rmse=...), not {value!r}") from e
    return "fixed", r, 0.0


def sample_options(*, method="area", resolution="density", max_r=8, density_scale=1.0, supersample=1.0,
                   max_quadrature=64, fit_iterations=100, fit_tolerance=1e-5, threads=0, max_bytes=8 << 30,
                   progress=None, weighting="texture", max_level: int = 10) -> dict:
    """The options of meshcolors.sample(), type-checked and normalised, keyed as _core._sample's
    parameters (policy, r and target_rmse come from `resolution`). Raises ValueError."""
    policy, r, target = resolution_policy(resolution, max_level)
    return dict(
        method=choice("method", method, ("point", "area", "fit", "average")),
        policy=policy, r=r, target_rmse=target,
        max_r=integer("max_r", max_r, 0, max_level),
        density_scale=real("density_scale", density_scale),
        supersample=real("supersample", supersample),
        max_quadrature=integer("max_quadrature", max_quadrature, 1, 1024),
        fit_iterations=integer("fit_iterations", fit_iterations, 0, 100000),
        fit_tolerance=real("fit_tolerance", fit_tolerance, 0.0),
        threads=integer("threads", threads, 0, 1 << 16),
        max_bytes=integer("max_bytes", max_bytes, 0, (1 << 64) - 1),
        progress=callback("progress", progress),
        weighting=choice("weighting", weighting, ("texture", "surface")),
    )


def pack_options(*, max_level=None, max_size=16384, exact=False, adjust_8bit=True, adjust_iterations=32,
                 adjust_margin=2.0 / 255.0, matching_effort=64, threads=0, max_bytes=8 << 30, progress=None,
                 max_texture_level: int = 10) -> dict:
    """The options of meshcolors.pack(), type-checked and normalised, keyed as _core._pack's
    parameters (max_level None becomes -1). Raises ValueError."""
    return dict(
        max_level=-1 if max_level is None else integer("max_level", max_level, -1, max_texture_level),
        max_size=integer("max_size", max_size, 2, 1 << 20),
        exact=boolean("exact", exact),
        adjust_8bit=boolean("adjust_8bit", adjust_8bit),
        adjust_iterations=integer("adjust_iterations", adjust_iterations, 0, 100000),
        adjust_margin=real("adjust_margin", adjust_margin, 0.0, 0.25),
        matching_effort=integer("matching_effort", matching_effort, 0, 1 << 30),
        threads=integer("threads", threads, 0, 1 << 16),
        max_bytes=integer("max_bytes", max_bytes, 0, (1 << 64) - 1),
        progress=callback("progress", progress),
    )
