"""catsim numeric core (SI units). Private: use the catsim Python API.

Type stubs for the pybind11 extension ``catsim._core`` (sources in ``cpp/bindings``).
Units are SI throughout: lengths in metres, moments in N·m, bending stiffness in
N·m², angles in radians from +x, counter-clockwise.

Every array argument must be a ``numpy.ndarray`` of dtype float64 (native byte
order), C-contiguous, of the stated shape, with finite values; anything else
raises ``TypeError`` (not an array, wrong dtype) or ``ValueError`` (shape,
layout, NaN / inf, out of range) naming the argument. Nothing is silently cast
or copied. Scalar arguments must be real numbers: int or float, numpy's
included, never bool, complex or str (``TypeError`` naming the argument); counts
(``n_threads``) must be ints; enum arguments (``base_motion``, ``mode``) must be
``str``, not bytes. Inputs whose derived quantities overflow (a segment length or
the polyline's extent whose square is not finite, ``1 / bending_stiffness``, a
candidate's turning ``M l / EI``) raise ``ValueError``: results are finite or
refused.
"""

from typing import Literal

import numpy as np
from numpy.typing import NDArray

_F64 = NDArray[np.float64]

class ArcChain:
    """Arc-chain catheter model in SI units (m, N*m).

    Parameters
    ----------
    section_lengths : ndarray of float64, shape (n,)
        Section lengths l_1..l_n in m, n >= 1, each > 0.
    bending_stiffness : float
        EI in N·m², finite and > 0.
    bending_directions : ndarray of float64, shape (n,), optional
        Bending direction psi_i of each section in rad (default all 0): section i
        bends towards b_i = cos(psi_i) e1 + sin(psi_i) e2 of the frame at its start
        (method.md section 7). Used by the 3D methods only; the planar ones
        (``points``, ``tip``) are the psi = 0 case.
    """

    def __init__(
        self,
        section_lengths: _F64,
        bending_stiffness: float,
        bending_directions: _F64 | None = None,
    ) -> None: ...
    @property
    def n_sections(self) -> int:
        """Number of sections n."""
    @property
    def length(self) -> float:
        """Total length l in m (sum of the section lengths)."""
    @property
    def bending_stiffness(self) -> float:
        """EI in N·m²."""
    @property
    def section_lengths(self) -> _F64:
        """Copy of the section lengths, shape (n,), in m."""
    def points(self, moments: _F64, s: _F64, base: _F64, heading: float) -> _F64:
        """Shape points (len(s), 2) at arc lengths s (m) from the base.

        Parameters
        ----------
        moments : ndarray of float64, shape (n,)
            Section moments in N·m.
        s : ndarray of float64, shape (k,)
            Arc lengths from the base, any order. Beyond the tip the last arc
            continues, below 0 the first one.
        base : ndarray of float64, shape (2,)
            Base point in m.
        heading : float
            Base heading in rad.
        """
    def tip(self, moments: _F64, base: _F64, heading: float) -> tuple[_F64, float]:
        """Tip point (2,) and heading."""
    @property
    def bending_directions(self) -> _F64:
        """Copy of the bending directions psi_i, shape (n,), in rad."""
    def points3(self, moments: _F64, s: _F64, base_point: _F64, base_frame: _F64) -> _F64:
        """Shape points (len(s), 3) at arc lengths s (m) from the base (method.md 7).

        ``base_frame`` is a (3, 3) rotation whose columns are [e1 e2 t] (orthonormal
        and right-handed to 1e-9, else ``ValueError``); ``base_point`` (3,) in m.
        """
    def frames3(self, moments: _F64, s: _F64, base_point: _F64, base_frame: _F64) -> _F64:
        """Cross-section frames (len(s), 3, 3), columns [e1 e2 t], at arc lengths s."""
    def tip3(self, moments: _F64, base_point: _F64, base_frame: _F64) -> tuple[_F64, _F64]:
        """Tip point (3,) and tip frame (3, 3)."""

class Polyline:
    """Planar polyline with arc-length queries, in metres.

    Parameters
    ----------
    vertices : ndarray of float64, shape (N, 2)
        N >= 2 finite vertices, no two consecutive ones equal.
    radii : ndarray of float64, shape (N,), optional
        Lumen radius per vertex (m), finite and >= 0 (method.md section 8): linear in
        arc length between vertices.
    """

    def __init__(self, vertices: _F64, radii: _F64 | None = None) -> None: ...
    @property
    def radii(self) -> _F64 | None:
        """Lumen radius per vertex (m), or None."""
    def radius_at(self, s: _F64) -> _F64:
        """Lumen radius (m) at arc lengths s, linear between vertices, clamped to
        [0, length]. ValueError without radii."""
    @property
    def length(self) -> float:
        """Total arc length in m."""
    @property
    def has_clearance_index(self) -> bool:
        """Whether the clearance index of a dense polyline has been built.

        It is built lazily, once, on the first distance query to a prefix of more
        than 16 segments in the ``"certified"`` distance mode; a polyline that never
        answers one never builds it.
        """
    @property
    def n_vertices(self) -> int:
        """Number of vertices N."""
    @property
    def vertices(self) -> _F64:
        """Copy of the vertices, shape (N, 2)."""
    @property
    def arc_lengths(self) -> _F64:
        """Cumulative arc length of each vertex, shape (N,), first 0, last ``length``."""
    def points_at(self, s: _F64) -> _F64:
        """Points (len(s), 2) at arc lengths s; the end segments extend beyond [0, length]."""
    def tangents_at(self, s: _F64) -> _F64:
        """Unit tangents (len(s), 2) at arc lengths s.

        At a vertex the incoming segment's; outside [0, length] the end segment's.
        """
    def distance(self, points: _F64, s_max: float) -> _F64:
        """Distance from each point (K, 2) to the prefix [0, s_max].

        ``s_max`` is clamped to [0, length]; the last segment of the prefix is cut
        at ``s_max``. Returns shape (K,). Releases the GIL.
        """
    def nearest_arc_length(self, points: _F64, s_max: float) -> _F64:
        """Arc length of the nearest point of the prefix [0, s_max], shape (K,)."""

class Polyline3:
    """Polyline in R^3 with arc-length queries and parallel-transport frames, in metres.

    Parameters
    ----------
    vertices : ndarray of float64, shape (N, 3)
        N >= 2 finite vertices; no zero-length segment and no reversal (a vertex
        where the path turns back by 180 degrees): ``ValueError`` naming the vertex.
    reference_normal : ndarray of float64, shape (3,), optional
        e1 of the start frame is this vector projected orthogonal to the first
        tangent. Default: the left normal of the best-fit plane of the first
        vertices (those within 2 cm past the first vertex off the first segment's
        line), oriented towards +z (else +y, +x); for a path in a plane z = const
        exactly the planar embedding e1 = (-t_y, t_x, 0), e2 = (0, 0, 1).
    radii : ndarray of float64, shape (N,), optional
        Lumen radius per vertex (m), finite and >= 0 (method.md section 8): linear in
        arc length between vertices.
    """

    def __init__(
        self, vertices: _F64, reference_normal: _F64 | None = None, radii: _F64 | None = None
    ) -> None: ...
    @property
    def radii(self) -> _F64 | None:
        """Lumen radius per vertex (m), or None."""
    def radius_at(self, s: _F64) -> _F64:
        """Lumen radius (m) at arc lengths s, linear between vertices, clamped to
        [0, length]. ValueError without radii."""
    @property
    def length(self) -> float:
        """Total arc length in m."""
    @property
    def n_vertices(self) -> int:
        """Number of vertices N."""
    @property
    def vertices(self) -> _F64:
        """Copy of the vertices, shape (N, 3)."""
    @property
    def arc_lengths(self) -> _F64:
        """Cumulative arc length of each vertex, shape (N,)."""
    @property
    def is_planar_z(self) -> bool:
        """Whether every vertex has the same z: distances from points in that plane
        are then answered by the planar index (the same values, to the bit)."""
    @property
    def is_planar(self) -> bool:
        """Whether the path lies in one plane, any plane, within 1e-12 of its extent:
        distances are then answered by the planar index after the rigid rotation of
        that plane to z = 0 (within plane_deviation of the exact values)."""
    @property
    def plane_rotation(self) -> _F64:
        """Rows: two in-plane axes and the unit normal of the path's plane (3, 3)."""
    @property
    def plane_origin(self) -> _F64:
        """A point of the path's plane (3,), m."""
    @property
    def plane_deviation(self) -> float:
        """Largest distance of a vertex from the path's plane, m (0 for z = const)."""
    def points_at(self, s: _F64) -> _F64:
        """Points (len(s), 3) at arc lengths s; the end segments extend beyond [0, length]."""
    def tangents_at(self, s: _F64) -> _F64:
        """Unit tangents (len(s), 3); at a vertex the incoming segment's."""
    def frames_at(self, s: _F64) -> _F64:
        """Parallel-transport frames (len(s), 3, 3), columns [e1 e2 t].

        Constant along a segment (at a vertex the incoming segment's); at a vertex
        the frame turns by the smallest rotation taking one tangent to the next.
        """
    def distance(self, points: _F64, s_max: float) -> _F64:
        """Distance from each point (K, 3) to the prefix [0, s_max]. Releases the GIL.

        Dense prefixes (> 16 segments) use a tube certificate with the hierarchy
        behind it (``"hierarchy"`` distance mode: the hierarchy alone); a path in a
        plane z = const answers points in that plane through the planar index.
        Every way gives the same values.
        """
    def nearest_arc_length(self, points: _F64, s_max: float) -> _F64:
        """Arc length of the nearest point of the prefix [0, s_max], shape (K,)."""

class StepEvaluator3:
    """Batch objective and constraints of one 3D tracking step (SI units, rad).

    Parameters
    ----------
    chain : ArcChain
        The catheter, with its bending directions (copied).
    path : Polyline3
        The extended path (shared, not copied).
    gamma : float
        Weight of d_body_mean in the objective, finite, >= 0.
    base_motion : {"rail", "straight"}
        ``"rail"``: base at the path point at d + dd, frame R_pt(d + dd) Rot(z,
        roll + droll). ``"straight"``: the base moves by dd along its tangent; its
        frame is the path's at the nearest point of the prefix, turned by the roll.
    roll : bool
        Whether actions carry the roll change droll (an (n + 2)-th column).
    wall_offset : float, optional
        Lumen clearance (method.md section 8): catheter radius + margin (m), finite
        and >= 0, on a path with radii. ``evaluate`` then also returns
        ``"wall_excess"`` = max_j (b_j + wall_offset - rho(s*_j)), s*_j the arc
        length of a nearest point of the prefix to sample j. Of equally near points:
        the one found by a short walk along the path from the previous sample's foot
        (when its segment is at exactly b_j), else the one on the lowest-index segment.
        The other keys are the same numbers with or without it.
    """

    def __init__(
        self,
        chain: ArcChain,
        path: Polyline3,
        gamma: float = 1.0,
        base_motion: Literal["rail", "straight"] = "rail",
        roll: bool = False,
        wall_offset: float | None = None,
    ) -> None: ...
    @property
    def wall_offset(self) -> float | None:
        """Catheter radius + margin (m) of the wall term, or None."""
    @property
    def gamma(self) -> float: ...
    @property
    def base_motion(self) -> Literal["rail", "straight"]: ...
    @property
    def n_actuators(self) -> int:
        """Number of catheter sections n."""
    @property
    def n_variables(self) -> int:
        """Columns of an action: n + 1, or n + 2 with roll."""
    @property
    def roll(self) -> bool: ...
    def base_after(
        self,
        moments: _F64,
        depth: float,
        roll_angle: float,
        base_point: _F64,
        base_frame: _F64,
        dd: float,
        droll: float,
        target_arc: float,
    ) -> tuple[_F64, _F64]:
        """Base point (3,) and frame (3, 3) after pushing by dd and rolling by droll
        (droll must be 0 without roll)."""
    def evaluate(
        self,
        moments: _F64,
        depth: float,
        roll_angle: float,
        base_point: _F64,
        base_frame: _F64,
        target_arc: float,
        body_samples: _F64,
        actions: _F64,
        n_threads: int = 1,
    ) -> dict[str, _F64]:
        """Evaluate K candidate actions (K, n_variables): dM_1..dM_n, dd[, droll].

        ``roll_angle`` is the accumulated roll alpha_t (rad); ``base_frame`` the
        frame at step t, roll included. Returns ``"objective"``, ``"d_tip"``,
        ``"d_body_mean"``, ``"d_body_max"``, each (K,). Results do not depend on
        ``n_threads``. Releases the GIL.
        """
    def evaluate_jacobian(
        self,
        moments: _F64,
        depth: float,
        roll_angle: float,
        base_point: _F64,
        base_frame: _F64,
        target_arc: float,
        body_samples: _F64,
        action: _F64,
    ) -> dict[str, float | int | _F64]:
        """Values and exact gradients of ONE action (n_variables,) (issue 14).

        Returns floats ``"objective"``, ``"d_tip"``, ``"d_body_mean"``,
        ``"d_body_max"`` (as ``evaluate``), ``"body_max_sample"`` (int, the active
        sample of the max), ``"body"`` (S,) the distances b_j, the gradients
        ``"objective_grad"``, ``"d_tip_grad"``, ``"d_body_mean_grad"``,
        ``"d_body_max_grad"`` (n_variables,) and ``"body_jac"`` (S, n_variables),
        row j the gradient of b_j. Exact where the distances are smooth; at a tie
        or a path vertex a one-sided gradient, 0 for a point on the path
        (cpp/include/catsim/step_jacobian.hpp). Releases the GIL.
        """

    def local_problem(
        self,
        moments: _F64,
        depth: float,
        roll_angle: float,
        base_point: _F64,
        base_frame: _F64,
        target_arc: float,
        body_samples: _F64,
        lower: _F64,
        span: _F64,
        length_scale: float,
        tip_limit: float,
        body_limit: float,
        margin: float,
        body_max: bool,
    ) -> StepLocalProblem:
        """The step as a local solver sees it (see :class:`StepLocalProblem`)."""

class StepEvaluator:
    """Batch objective and constraints of one tracking step (SI units).

    Parameters
    ----------
    chain : ArcChain
        The catheter (copied).
    path : Polyline
        The extended path: access segment + centerline (shared, not copied).
    gamma : float
        Weight of the mean body distance in J = d_tip + gamma * d_body_mean, finite, >= 0.
    base_motion : {"rail", "straight"}
        ``"rail"``: the base moves to the path point and tangent at d + dd.
        ``"straight"`` (P 8): the base moves by dd along its heading; its new heading
        is the path tangent at the nearest point of the prefix [0, target_arc].
    wall_offset : float, optional
        Lumen clearance (method.md section 8): catheter radius + margin (m), finite
        and >= 0, on a path with radii. ``evaluate`` then also returns
        ``"wall_excess"`` = max_j (b_j + wall_offset - rho(s*_j)), s*_j the arc
        length of a nearest point of the prefix to sample j. Of equally near points:
        the one found by a short walk along the path from the previous sample's foot
        (when its segment is at exactly b_j), else the one on the lowest-index segment.
        The other keys are the same numbers with or without it.
    """

    def __init__(
        self,
        chain: ArcChain,
        path: Polyline,
        gamma: float = 1.0,
        base_motion: Literal["rail", "straight"] = "rail",
        wall_offset: float | None = None,
    ) -> None: ...
    @property
    def wall_offset(self) -> float | None:
        """Catheter radius + margin (m) of the wall term, or None."""
    @property
    def gamma(self) -> float:
        """Weight of d_body_mean in the objective."""
    @property
    def base_motion(self) -> Literal["rail", "straight"]:
        """``"rail"`` or ``"straight"``."""
    @property
    def n_actuators(self) -> int:
        """Number of catheter sections n."""
    def base_after(
        self,
        moments: _F64,
        depth: float,
        base: _F64,
        heading: float,
        dd: float,
        target_arc: float,
    ) -> tuple[_F64, float]:
        """Base point (2,) and heading after pushing by dd from insertion depth ``depth``."""
    def evaluate(
        self,
        moments: _F64,
        depth: float,
        base: _F64,
        heading: float,
        target_arc: float,
        body_samples: _F64,
        actions: _F64,
        n_threads: int = 1,
    ) -> dict[str, _F64]:
        """Evaluate K candidate actions (K, n + 1); returns a dict of (K,) arrays.

        Parameters
        ----------
        moments : ndarray of float64, shape (n,)
            Moments M_t in N·m.
        depth : float
            Insertion depth d_t in m (arc length of the base on the path).
        base : ndarray of float64, shape (2,)
            Base point at step t, m.
        heading : float
            Base heading at step t, rad.
        target_arc : float
            Arc length s_{t+1} of the target on the path, m.
        body_samples : ndarray of float64, shape (S,)
            S >= 1 arc lengths from the base, each in (0, catheter length].
        actions : ndarray of float64, shape (K, n + 1)
            Candidates (dM_1..dM_n, dd).
        n_threads : int
            Worker threads (>= 1); the results do not depend on it, bit for bit.
            Releases the GIL.

        Returns
        -------
        dict
            ``"objective"``, ``"d_tip"``, ``"d_body_mean"``, ``"d_body_max"``, each (K,).
        """
    def evaluate_jacobian(
        self,
        moments: _F64,
        depth: float,
        base: _F64,
        heading: float,
        target_arc: float,
        body_samples: _F64,
        action: _F64,
    ) -> dict[str, float | int | _F64]:
        """Values and exact gradients of ONE action (n_variables,) (issue 14).

        Returns floats ``"objective"``, ``"d_tip"``, ``"d_body_mean"``,
        ``"d_body_max"`` (as ``evaluate``), ``"body_max_sample"`` (int, the active
        sample of the max), ``"body"`` (S,) the distances b_j, the gradients
        ``"objective_grad"``, ``"d_tip_grad"``, ``"d_body_mean_grad"``,
        ``"d_body_max_grad"`` (n_variables,) and ``"body_jac"`` (S, n_variables),
        row j the gradient of b_j. Exact where the distances are smooth; at a tie
        or a path vertex a one-sided gradient, 0 for a point on the path
        (cpp/include/catsim/step_jacobian.hpp). Releases the GIL.
        """

    def local_problem(
        self,
        moments: _F64,
        depth: float,
        base: _F64,
        heading: float,
        target_arc: float,
        body_samples: _F64,
        lower: _F64,
        span: _F64,
        length_scale: float,
        tip_limit: float,
        body_limit: float,
        margin: float,
        body_max: bool,
    ) -> StepLocalProblem:
        """The step as a local solver sees it (see :class:`StepLocalProblem`)."""

class StepLocalProblem:
    """One step's values and unit-box gradients in one call (issue 14).

    x = lower + z span (clipped; SI action units); lengths are multiplied by
    ``length_scale``. Pieces: d_tip - tip_limit, then one b_j - body_limit per
    active body sample (``body_max``) or d_body_mean - body_limit, each plus
    ``margin``. Every new point counts as an evaluation and competes for
    :meth:`best` by Deb's rules on the full constraints (all samples). Non-finite
    values become 1e300, non-finite derivatives 0
    (cpp/include/catsim/step_jacobian.hpp).
    """

    def __init__(self) -> None:
        """Not constructible from Python (TypeError): ``local_problem`` makes one."""
    @property
    def n_variables(self) -> int: ...
    @property
    def n_pieces(self) -> int:
        """1 + the active samples (``body_max``), else 2."""
    @property
    def evaluations(self) -> int: ...
    @property
    def body_limit(self) -> float: ...
    @property
    def active(self) -> list[int]: ...
    @property
    def last_body(self) -> _F64:
        """b_j * length_scale - body_limit at the last point (S,)."""
    def set_active(self, samples: list[int]) -> None:
        """The body samples whose pieces the solver sees (sorted, deduplicated)."""
    def at(self, z: _F64) -> bool:
        """Evaluate z unless it is the last point; False when z is not finite."""
    def objective(self, z: _F64, grad: _F64) -> float:
        """NLopt objective callback: the objective, its gradient into ``grad``."""
    def constraints(self, result: _F64, z: _F64, grad: _F64) -> None:
        """NLopt constraint callback: the pieces into ``result``, (n_pieces, n_variables)
        gradients into ``grad``."""
    def best(self) -> tuple[_F64, float, float, _F64] | None:
        """(z, objective, violation, constraints (2,)) of the best point, or None."""
    def slsqp(
        self,
        nlopt: NloptLibrary,
        z0: _F64,
        max_evaluations: int,
        x_tolerance: float,
        function_tolerance: float,
    ) -> tuple[int, _F64]:
        """One NLopt LD_SLSQP run from ``z0`` (unit box) on this problem's objective
        and current pieces, inside the core (the GIL released): (NLopt's result code,
        the point it returned). The same run as NLopt's Python wrapper with
        ``set_xtol_abs``, ``set_ftol_rel`` and ``set_maxeval`` of these values."""

class NloptLibrary:
    """NLopt's C API loaded from a shared object that exports it (the ``nlopt``
    wheel's extension module; cpp/include/catsim/nlopt_slsqp.hpp says why).
    ValueError naming the file and the missing symbol when it is not one."""

    def __init__(self, path: str) -> None: ...
    @property
    def path(self) -> str: ...
    @property
    def version(self) -> str:
        """NLopt's version, major.minor.bugfix."""

def set_distance_mode(mode: Literal["certified", "hierarchy"]) -> None:
    """Diagnostic: how dense distance queries are answered, process-wide.

    ``"certified"`` (the default): the clearance index, with the bounding-volume
    hierarchy where no certificate holds. ``"hierarchy"``: the hierarchy alone (no
    clearance index is built). The same for ``Polyline3`` and its tube certificate.
    Both give the same values, bit for bit; the switch exists for benchmarks
    (``benchmarks/bench_dense_select.py``) and tests; it is not meant to be switched
    while a select runs (it is safe, but then timings mix both modes).
    """

def distance_mode() -> Literal["certified", "hierarchy"]:
    """The current distance mode, ``"certified"`` or ``"hierarchy"``."""

def action_bounds(
    moments: _F64,
    tip_to_target: float,
    moment_step_max: float,
    moment_limit: float = ...,
    roll_step_max: float | None = None,
) -> tuple[_F64, _F64]:
    """Action bounds (lower, upper) of method.md section 3, each of length n + 1,
    or n + 2 when ``roll_step_max`` (rad, >= 0) is given: droll in
    [-roll_step_max, roll_step_max].

    dM_i in [min(-M_max, -|M_i|), max(M_max, |M_i|)], intersected with
    |M_i + dM_i| <= moment_limit when that is finite (default inf: no limit);
    dd in [0.5, 2] * tip_to_target. ``tip_to_target`` >= 0, ``moment_step_max`` > 0,
    ``moment_limit`` > 0.
    """
