"""Unit conversions between scenario units and the SI core.

Scenario files, the Python API and every output use the paper's units: lengths
in cm, Young's modulus in Pa, moments in N·m (keys ending ``_Nm``). The C++ core
works in SI (metres).
A unit slip changes curvature by 100x, so every conversion goes through here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

METRES_PER_CM = 0.01
CM_PER_METRE = 100.0

#: cm per length unit of an input file (centerline files name their units).
LENGTH_UNITS_TO_CM: dict[str, float] = {"mm": 0.1, "cm": 1.0, "m": 100.0}


def cm_to_m(value: ArrayLike) -> NDArray[np.float64] | float:
    """Convert a length (scalar or array) from cm to m."""
    out = np.asarray(value, dtype=np.float64) * METRES_PER_CM
    return float(out) if out.ndim == 0 else out


def m_to_cm(value: ArrayLike) -> NDArray[np.float64] | float:
    """Convert a length (scalar or array) from m to cm."""
    out = np.asarray(value, dtype=np.float64) * CM_PER_METRE
    return float(out) if out.ndim == 0 else out


def second_moment_of_area(radius_m: float) -> float:
    """I = pi r^4 / 4 of a solid circular cross-section, in m^4."""
    return float(np.pi * radius_m**4 / 4.0)


def bending_stiffness(radius_cm: float, youngs_modulus_pa: float) -> float:
    """EI in N·m² of a solid round catheter of radius ``radius_cm`` (cm)."""
    return youngs_modulus_pa * second_moment_of_area(float(cm_to_m(radius_cm)))
