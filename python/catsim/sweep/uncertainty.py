"""The ``[uncertainty]`` table of a study: what varies, how it is drawn, and the
perturbed catheter and vessel of one sample (issue 13, item 3).

Keys (all optional; a spread of 0 leaves its quantity at the nominal value)::

    [uncertainty]
    modulus_rel_sd = 0.05          # Young's modulus E
    radius_rel_sd = 0.02           # catheter radius r
    section_length_rel_sd = 0.02   # each section length (the total length is kept)
    moment_gain_rel_sd = 0.05      # multiplicative error on every applied moment
    moment_offset_sd_Nm = 0.01     # additive error on every applied moment
    centerline_amplitude_cm = 0.05 # smooth displacement of the vessel
    centerline_correlation_cm = 2.0
    samples = 100                  # 1 .. 10000
    seed = 0                       # default: 0
    replanned = true               # also track every sample with the optimiser

The sampling rule, exactly (so that a test can redraw it with NumPy alone). Every
spread is the standard deviation of a normal truncated at +-3 sigma: a variate is
``z = Phi^-1(Phi(-3) + u (Phi(3) - Phi(-3)))`` with ``u`` uniform in [0, 1) from
``Generator.random`` (inverse CDF; ``Phi`` the standard normal CDF, here
``statistics.NormalDist``), so a relative
spread must be below 1/3 to keep every quantity positive. Sample ``j`` (0-based)
draws from three streams ``default_rng(SeedSequence(seed, spawn_key=(j, c)))``:

- ``c = 0``, the catheter: ``u = random(2 + 64)``; ``E' = E (1 + modulus_rel_sd z_0)``,
  ``r' = r (1 + radius_rel_sd z_1)``, and section i (0-based) of every count
  ``L'_i = L_i (1 + section_length_rel_sd z_{2+i})``, then all scaled by the same
  factor so that they sum to the catheter length ``l`` (the device is cut to length;
  where the section boundaries fall varies);
- ``c = 1``, the moments, for a design with n actuators: ``random((T, 2 n))`` (T the
  steps of the plan; row t is step t + 1), columns ``:n`` the gain variates ``g``,
  ``n:`` the offset variates ``o``; the moment applied at step t is
  ``M'_t = (1 + moment_gain_rel_sd g_t) M_t + moment_offset_sd_Nm o_t`` (per section);
- ``c = 2``, the centerline: a displacement field of position ``u(x) = A (f(x) -
  f(x_0))``, ``f(x) = sqrt(2 / F) cos(x W^T + b) V`` with ``F = 64`` random Fourier
  features of the squared-exponential kernel ``exp(-|x - x'|^2 / (2 ell^2))``:
  ``W = standard_normal((F, D)) / ell``, ``b = uniform(0, 2 pi, F)``, ``V =
  standard_normal((F, D))`` drawn in this order (D = 2 or 3, x in cm), A the
  amplitude and ell the correlation length; ``x_0`` the insertion point (the first
  vertex of the vessel). Every vertex moves by ``u`` of its own position, so the
  prefixes that branches share move identically, and the insertion point stays put.

The same sample number draws the same numbers for every design and vessel (common
random numbers: designs are compared on the same draws).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pathlib import Path

    from catsim.scenario import Scenario

__all__ = [
    "KEYS",
    "MAX_SAMPLES",
    "Uncertainty",
    "feature_field",
    "moment_errors",
    "parse_uncertainty",
    "perturbed_scenario",
    "truncated_normal",
    "wilson_interval",
]

#: Samples a study may draw per case: a typo guard (each re-planned one is a selection).
MAX_SAMPLES = 10_000
#: Random Fourier features of the centerline field.
FEATURES = 64
#: Section variates drawn per sample (catsim's largest actuator count).
SECTION_VARIATES = 64
#: Truncation of every normal, in standard deviations.
TRUNCATION = 3.0
#: z of a two-sided 95 % interval: Phi^-1(0.975).
Z95 = 1.959963984540054

_SPREADS = {
    "modulus_rel_sd": "relative standard deviation of Young's modulus",
    "radius_rel_sd": "relative standard deviation of the catheter radius",
    "section_length_rel_sd": "relative standard deviation of each section length",
    "moment_gain_rel_sd": "relative standard deviation of every applied moment",
    "moment_offset_sd_Nm": "standard deviation (N·m) added to every applied moment",
    "centerline_amplitude_cm": "amplitude (cm) of the centerline displacement",
    "centerline_correlation_cm": "correlation length (cm) of the centerline displacement",
}
_RELATIVE = ("modulus_rel_sd", "radius_rel_sd", "section_length_rel_sd", "moment_gain_rel_sd")
KEYS = (*_SPREADS, "samples", "seed", "replanned")


@dataclass(frozen=True)
class Uncertainty:
    """A validated ``[uncertainty]`` table (see the module docstring)."""

    modulus_rel_sd: float = 0.0
    radius_rel_sd: float = 0.0
    section_length_rel_sd: float = 0.0
    moment_gain_rel_sd: float = 0.0
    moment_offset_sd_Nm: float = 0.0
    centerline_amplitude_cm: float = 0.0
    centerline_correlation_cm: float = 1.0
    samples: int = 100
    seed: int = 0
    replanned: bool = True

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def moves_catheter(self) -> bool:
        return any(
            v > 0.0 for v in (self.modulus_rel_sd, self.radius_rel_sd, self.section_length_rel_sd)
        )

    @property
    def moves_moments(self) -> bool:
        return self.moment_gain_rel_sd > 0.0 or self.moment_offset_sd_Nm > 0.0


def parse_uncertainty(file: Path, table: Any) -> Uncertainty:
    """Validate a study's ``[uncertainty]`` table.

    Raises
    ------
    StudyError
        An unknown key, a negative or non-finite spread, a relative spread of 1/3 or
        more (the truncated normal would reach a non-positive value), a correlation
        length <= 0, ``samples`` outside 1..10000, a bad seed or ``replanned``; the
        message names the file, the field (``uncertainty.KEY``), the value and why.
    """
    from catsim._checks import did_you_mean, is_integer, is_number
    from catsim.sweep.study import StudyError

    def fail(key: str, reason: str, value: Any) -> StudyError:
        return StudyError(reason, file=file, field=f"uncertainty.{key}", value=value)

    if not isinstance(table, Mapping):
        raise StudyError(
            "must be a table of spreads ([uncertainty])", file=file, field="uncertainty"
        )
    for key in table:
        if key not in KEYS:
            close = did_you_mean(key, KEYS)
            hint = f"did you mean {close!r}? " if close else ""
            raise StudyError(
                f"unknown key; {hint}allowed here: {', '.join(KEYS)}",
                file=file,
                field=f"uncertainty.{key}",
            )
    values: dict[str, Any] = {}
    for key, what in _SPREADS.items():
        if key not in table:
            continue
        raw = table[key]
        if isinstance(raw, bool) or not is_number(raw) or not math.isfinite(float(raw)):
            raise fail(key, f"must be a finite number: the {what}", raw)
        v = float(raw)
        if key == "centerline_correlation_cm":
            if v <= 0.0:
                raise fail(key, "must be > 0 (cm)", raw)
        elif v < 0.0:
            raise fail(key, f"must be >= 0: the {what}", raw)
        if key in _RELATIVE and v >= 1.0 / TRUNCATION:
            raise fail(
                key,
                "must be below 1/3: the normal is truncated at +-3 sigma and the "
                "quantity must stay positive",
                raw,
            )
        values[key] = v
    if "samples" in table:
        n = table["samples"]
        if isinstance(n, bool) or not is_integer(n) or not 1 <= int(n) <= MAX_SAMPLES:
            raise fail("samples", f"must be an integer from 1 to {MAX_SAMPLES}", n)
        values["samples"] = int(n)
    if "seed" in table:
        s = table["seed"]
        if isinstance(s, bool) or not is_integer(s) or not 0 <= int(s) < 2**63:
            raise fail("seed", "must be an integer from 0 to 2^63 - 1", s)
        values["seed"] = int(s)
    if "replanned" in table:
        r = table["replanned"]
        if not isinstance(r, bool):
            raise fail("replanned", "must be true or false", r)
        values["replanned"] = r
    return Uncertainty(**values)


# ------------------------------------------------------------------ the draws


def truncated_normal(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Standard normal variates truncated at +-3 from uniforms ``u`` in [0, 1)
    (inverse CDF, see the module docstring)."""
    from statistics import NormalDist

    normal = NormalDist()
    lo, hi = normal.cdf(-TRUNCATION), normal.cdf(TRUNCATION)
    x = np.asarray(u, dtype=np.float64)
    flat = [normal.inv_cdf(lo + float(v) * (hi - lo)) for v in x.reshape(-1)]
    return np.array(flat, dtype=np.float64).reshape(x.shape)


def _stream(spec: Uncertainty, sample: int, c: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(sample, c)))


def moment_errors(
    spec: Uncertainty, sample: int, n: int, steps: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(gain, offset), each (steps, n): ``M' = (1 + gain) M + offset`` at each step."""
    z = truncated_normal(_stream(spec, sample, 1).random((steps, 2 * n)))
    return spec.moment_gain_rel_sd * z[:, :n], spec.moment_offset_sd_Nm * z[:, n:]


def _perturbed_catheter(spec: Uncertainty, sample: int, catheter: Any) -> Any:
    if not spec.moves_catheter:
        return catheter
    z = truncated_normal(_stream(spec, sample, 0).random(2 + SECTION_VARIATES))
    changes: dict[str, Any] = {
        "youngs_modulus_pa": catheter.youngs_modulus_pa * (1.0 + spec.modulus_rel_sd * z[0]),
        "radius_cm": catheter.radius_cm * (1.0 + spec.radius_rel_sd * z[1]),
    }
    if spec.section_length_rel_sd > 0.0:
        sections = {}
        for n in catheter.actuator_counts:
            nominal = np.asarray(catheter.sections_for(n), dtype=np.float64)
            moved = nominal * (1.0 + spec.section_length_rel_sd * z[2 : 2 + n])
            sections[n] = tuple(float(v) for v in moved * (catheter.length_cm / moved.sum()))
        changes["section_lengths_cm"] = sections
    return dataclasses.replace(catheter, **changes)


def feature_field(
    spec: Uncertainty, sample: int, dim: int
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """The random-feature field ``f`` of sample ``sample`` (module docstring): a
    function of (N, dim) points (cm) returning (N, dim) values of variance about 1."""
    g = _stream(spec, sample, 2)
    ell = spec.centerline_correlation_cm
    w = g.standard_normal((FEATURES, dim)) / ell
    b = g.uniform(0.0, 2.0 * math.pi, FEATURES)
    v = g.standard_normal((FEATURES, dim))
    scale = math.sqrt(2.0 / FEATURES)

    def f(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return scale * (np.cos(np.asarray(x, dtype=np.float64) @ w.T + b) @ v)

    return f


def _perturbed_vessel(spec: Uncertainty, sample: int, vessel: Any) -> Any:
    if spec.centerline_amplitude_cm == 0.0:
        return vessel
    from catsim.vessels.tree import Branch, TreeSegment, Vessel

    origin = vessel.branches[0].points[0]
    f = feature_field(spec, sample, origin.size)
    # Every distinct vertex moved once, in one batch with the insertion point: equal
    # vertices stay bitwise equal (shared prefixes) and the insertion point stays put.
    every = np.vstack(
        [origin[None, :]]
        + [b.points for b in vessel.branches]
        + [s.points for s in vessel.segments]
    )
    unique, inverse = np.unique(every, axis=0, return_inverse=True)
    values = f(unique)
    shift = spec.centerline_amplitude_cm * (values - values[np.asarray(inverse).reshape(-1)[0]])
    moved = (unique + shift)[np.asarray(inverse).reshape(-1)][1:]
    out, k = [], 0
    for b in vessel.branches:
        out.append(Branch(b.id, moved[k : k + len(b.points)], b.radius_cm))
        k += len(b.points)
    segments = []
    for s in vessel.segments:
        segments.append(TreeSegment(s.id, moved[k : k + len(s.points)], s.depth, s.children))
        k += len(s.points)
    return Vessel(vessel.name, tuple(out), tuple(segments), vessel.reference_normal)


def perturbed_scenario(spec: Uncertainty, sample: int, scenario: Scenario) -> Scenario:
    """The scenario of sample ``sample``: its catheter and vessel perturbed (the
    scenario itself, unchanged, when every spread that touches them is 0)."""
    catheter = _perturbed_catheter(spec, sample, scenario.catheter)
    vessel = _perturbed_vessel(spec, sample, scenario.vessel)
    if catheter is scenario.catheter and vessel is scenario.vessel:
        return scenario
    return dataclasses.replace(
        scenario,
        catheter=catheter,
        vessel=vessel,
        vessel_spec=scenario.vessel_spec if vessel is scenario.vessel else None,
    )


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success probability (95 % by default).

    With p = k / n: ``(p + z^2 / (2 n) -+ z sqrt(p (1 - p) / n + z^2 / (4 n^2)))
    / (1 + z^2 / n)``; (0, 1) with no trial.
    """
    if trials <= 0:
        return 0.0, 1.0
    n = float(trials)
    p = successes / n
    denom = 1.0 + z * z / n
    center = (p + z * z / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return max(0.0, center - half), min(1.0, center + half)
