"""The records of planning, each defined once (method.md sections 2-5).

:class:`TrackState` is the catheter state between steps; :class:`StepRecord`
and :class:`StepFailure` are the outcomes of one step; :class:`TrackResult` is
one trajectory; :class:`ActuatorSummary` and :class:`SelectionResult` are the
outcome of actuator selection over a vessel tree. A design is a
:class:`~catsim.planning.designs.Design`: an actuator count and a bending pattern
(method.md section 7). All in scenario units (cm, N·m, rad, s; angles whose name
ends in ``_deg`` in degrees). The results files are written from these
dataclasses' fields, so a field added here reaches ``results.json`` and the plan
CSV by itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from catsim.planning.designs import PLANAR, Design, simplest_design

if TYPE_CHECKING:
    from catsim.scenario import Scenario

__all__ = [
    "ActuatorSummary",
    "Design",
    "Impassable",
    "SelectionResult",
    "StepFailure",
    "StepRecord",
    "TrackResult",
    "TrackState",
]

_UNKNOWN_POINT = (math.nan, math.nan)


@dataclass(frozen=True)
class TrackState:
    """The catheter state s_t between steps (scenario units).

    In a 3D run (method.md section 7) ``base`` has 3 coordinates, ``frame`` is the
    base frame (columns e1 e2 t, the roll included) and ``roll`` the accumulated
    roll angle alpha; ``heading`` is then the azimuth of the base tangent,
    atan2(t_y, t_x), which is the 2D heading for a path in the plane z = 0.
    """

    moments: NDArray[np.float64]  # (n,) N·m
    depth: float  # insertion depth d_t, cm, arc length of the base on the extended path
    base: NDArray[np.float64]  # (2,) or (3,) cm
    heading: float  # rad
    steps_done: int = 0
    last_action: NDArray[np.float64] | None = None  # previous action, a hint for the next step
    roll: float = 0.0  # rad, accumulated roll of the base (3D with roll only)
    frame: NDArray[np.float64] | None = None  # (3, 3) base frame, None in a 2D run


@dataclass(frozen=True)
class StepRecord:
    """One executed step: the plan entry, the pose it reached and the distances it achieved.

    ``base`` and ``base_heading`` are the catheter base point (cm) and base
    heading (rad from +x) after the step, as the tracker computed them: plots
    draw the catheter from them. They are keyword-only with a NaN default only
    so that records read from results files written before the base pose was
    recorded still load; the tracker always sets them.

    Points (``target``, ``base``, ``tip``) have 2 coordinates in a 2D run and 3 in
    a 3D run. A 3D run also records ``base_frame``, the base frame after the step
    (row-major 3x3, columns e1 e2 t, the roll included; None in 2D), the
    accumulated roll ``roll_deg`` and this step's ``roll_change_deg``; headings
    are then the azimuths atan2(t_y, t_x) of the tangents. The fields marked
    ``only_3d`` are left out of the files of a 2D run, which therefore stay as
    they were before 3D existed.
    """

    step: int  # 1-based: step t moves the tip to q_t
    target_arc: float  # cm along the centerline (0 = vessel start)
    target: tuple[float, ...]  # q_t, cm
    moments: tuple[float, ...]  # M_{t+1}, N·m
    moment_change: tuple[float, ...]  # dM_t, N·m
    insertion_step: float  # dd_t, cm
    depth: float  # d_{t+1}, cm
    base: tuple[float, ...] = field(default=_UNKNOWN_POINT, kw_only=True)  # cm
    base_heading: float = field(default=math.nan, kw_only=True)  # rad
    tip: tuple[float, ...]  # cm
    tip_heading: float  # rad
    d_tip: float  # cm
    d_body_mean: float  # cm
    d_body_max: float  # cm
    objective: float
    evaluations: int
    time_s: float
    base_frame: tuple[float, ...] | None = field(
        default=None, kw_only=True, metadata={"only_3d": True}
    )
    roll_deg: float = field(default=0.0, kw_only=True, metadata={"only_3d": True})
    roll_change_deg: float = field(default=0.0, kw_only=True, metadata={"only_3d": True})
    #: Lumen clearance runs only (method.md section 8): the wall excess
    #: w = max_j (b_j + r + m - rho(s*_j)) of the applied action (cm, <= 0); None
    #: otherwise, and then left out of the files.
    wall_excess: float | None = field(default=None, kw_only=True, metadata={"only_lumen": True})

    @property
    def is_3d(self) -> bool:
        """Whether the step comes from a 3D run (3D points and a base frame)."""
        return self.base_frame is not None or len(self.tip) == 3


@dataclass(frozen=True)
class Impassable:
    """Where a branch is too narrow for the catheter (method.md section 8): the
    narrowest vertex of the first run on the path to the last target where the
    lumen radius rho <= r + m (arc lengths along the branch centerline, cm)."""

    start_cm: float  # where the run starts
    end_cm: float  # where it ends
    at_cm: float  # its narrowest vertex
    radius_cm: float  # the lumen radius there
    limit_cm: float  # r + m


@dataclass(frozen=True)
class StepFailure:
    """Why a trajectory stopped: the best the optimiser found at the failing step.

    ``broken`` names the constraints the best action broke: ``"d_tip"``, and
    ``"d_body"`` or, with the lumen clearance, ``"d_wall"`` (its ``wall_excess``,
    cm, is then recorded). A branch too narrow for the catheter fails before any
    step: ``step`` 0, ``broken`` ``("impassable",)``, and ``impassable`` says where;
    its distances are NaN and nothing was evaluated.
    """

    step: int
    target_arc: float
    d_tip: float
    d_body_mean: float
    d_body_max: float
    broken: tuple[str, ...]  # subset of the constraint names ("d_tip", "d_body" / "d_wall")
    action: tuple[float, ...]
    evaluations: int
    time_s: float
    wall_excess: float | None = field(default=None, kw_only=True)
    impassable: Impassable | None = field(default=None, kw_only=True)

    @staticmethod
    def from_impassable(part: Impassable) -> StepFailure:
        """The failure of a branch that is not tracked because it is too narrow."""
        nan = math.nan
        return StepFailure(
            0, part.at_cm, nan, nan, nan, ("impassable",), (), 0, 0.0, impassable=part
        )


@dataclass
class TrackResult:
    """Per-step plan and per-trajectory outcome (method.md section 4).

    ``interrupted`` is True when the run was stopped (Ctrl-C) before reaching
    the end or a failing step: ``steps`` then holds every step finished so far.
    ``pattern`` and ``bending_directions_deg`` name the catheter's design
    (method.md section 7): one direction per section, all 0 for ``"planar"``.
    ``plan_source`` says whether the plan is this design's own search or the
    mapped plan of a smaller design.
    """

    branch: str
    n_actuators: int
    n_targets: int
    steps: list[StepRecord] = field(default_factory=list)
    failure: StepFailure | None = None
    interrupted: bool = False
    pattern: str = PLANAR
    bending_directions_deg: tuple[float, ...] = ()
    #: Where the plan comes from: ``"search"`` (this design's own step search) or
    #: ``"mapped from N"`` (the plan of design N with half the sections, each
    #: moment given to both halves of its section; :mod:`catsim.planning.monotone`)
    #: or ``"beam:K"`` (the look-ahead, :mod:`catsim.planning.beam`) or ``"rescue: ..."``
    #: (the near-miss rescue, naming its attempt, :mod:`catsim.planning.rescue`).
    plan_source: str = "search"
    #: The body constraint: "fixed" (d_body <= body_threshold_cm) or "lumen"
    #: (method.md section 8; the records then carry the wall excess).
    clearance: str = "fixed"

    def __post_init__(self) -> None:
        if not self.bending_directions_deg:  # files of planar runs leave them out
            self.bending_directions_deg = (0.0,) * int(self.n_actuators)

    @property
    def design(self) -> Design:
        """The design of this trajectory: actuator count and bending pattern."""
        return Design(self.n_actuators, self.pattern)

    @property
    def max_moment_Nm(self) -> float:
        """Largest |M_i| over the completed steps (N·m); 0 when no step completed."""
        return max((max(map(abs, s.moments), default=0.0) for s in self.steps), default=0.0)

    def add(self, outcome: StepRecord | StepFailure) -> None:
        """Append one step's outcome: a record extends the plan, a failure ends it."""
        if isinstance(outcome, StepFailure):
            self.failure = outcome
        else:
            self.steps.append(outcome)

    @property
    def success(self) -> bool:
        return self.failure is None and len(self.steps) == self.n_targets

    @property
    def steps_completed(self) -> int:
        return len(self.steps)

    @property
    def total_time_s(self) -> float:
        return float(
            sum(s.time_s for s in self.steps) + (self.failure.time_s if self.failure else 0.0)
        )

    @property
    def evaluations(self) -> int:
        return int(
            sum(s.evaluations for s in self.steps)
            + (self.failure.evaluations if self.failure else 0)
        )

    @property
    def discrepancy(self) -> float:
        """Mean over completed steps of d_body_mean (cm); NaN when no step completed."""
        if not self.steps:
            return float("nan")
        return float(np.mean([s.d_body_mean for s in self.steps]))


@dataclass(frozen=True)
class ActuatorSummary:
    """One row of the selection table: one design (actuator count and bending pattern).

    ``max_moment_Nm`` and ``max_strain`` are the largest |M_i| and surface strain
    r |M_i| / (E I) over every branch's plan (method.md section 9); NaN in rows read
    from files written before they were recorded.
    """

    n: int
    branches_passed: int
    branches_total: int
    # per branch: shared steps' time split equally among the branches sharing them
    mean_time_s: float
    mean_full_time_s: float  # per branch: full time of every step the branch needed
    mean_discrepancy_cm: float  # mean over branches of the per-branch discrepancy
    steps_solved: int  # distinct steps actually computed for this n
    pattern: str = PLANAR
    max_moment_Nm: float = math.nan
    max_strain: float = math.nan

    @property
    def design(self) -> Design:
        return Design(self.n, self.pattern)

    @property
    def success_rate(self) -> float:
        """Percentage of branches completed."""
        return 100.0 * self.branches_passed / self.branches_total if self.branches_total else 0.0


@dataclass
class SelectionResult:
    """Outcome of :func:`catsim.planning.selection.select`: per (design, branch)
    trajectories and the summary table.

    ``tracks``, ``time_share_s`` and ``steps_solved`` are keyed by
    :class:`~catsim.planning.designs.Design`, which is the actuator count itself
    for a planar design (``tracks[2]`` is the planar design with 2 actuators).
    """

    scenario: Scenario
    optimizer: str
    optimizer_options: dict[str, Any]
    seed: int
    actuator_counts: tuple[int, ...]
    shared_prefixes: bool
    workers: int
    tracks: dict[int, dict[str, TrackResult]] = field(default_factory=dict)
    time_share_s: dict[int, dict[str, float]] = field(default_factory=dict)
    steps_solved: dict[int, int] = field(default_factory=dict)
    wall_time_s: float = 0.0
    complete: bool = True
    #: Why the run stopped early: None (it did not), "SIGINT", "SIGTERM", or the
    #: message of a worker process lost twice.
    stopped_by: str | None = None
    #: The bending patterns tried (method.md section 7), in the order of the table.
    patterns: tuple[str, ...] = (PLANAR,)
    #: The designs of the run, in the order of the table; default each count with
    #: each pattern (:func:`~catsim.planning.designs.run_designs` gives a count with
    #: explicit directions its one design, ``"custom"``).
    designs: tuple[Design, ...] = ()
    #: For each design that embeds a smaller one of the run (2n sections halving the
    #: n sections, directions repeated pairwise), that smaller design: its plans are
    #: the hints and the fallback of the larger (:mod:`catsim.planning.monotone`).
    embedded: dict[Design, Design] = field(default_factory=dict)
    #: The planner: ``"greedy"`` or the look-ahead's ``"beam:K"`` (planning.beam).
    plan: str = "greedy"
    #: Per design, the branches the greedy walk failed and the look-ahead tracked.
    look_ahead: dict[Design, list[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.designs:
            self.designs = tuple(Design(n, p) for n in self.actuator_counts for p in self.patterns)
        else:
            self.designs = tuple(Design(d) for d in self.designs)

    def non_monotone(self) -> list[dict[str, Any]]:
        """Pairs of designs of one pattern where a branch tracked with fewer actuators
        is lost with more (:func:`catsim.planning.monotone.non_monotone`)."""
        from catsim.planning.monotone import non_monotone

        return non_monotone(self.tracks, self.designs, self.branch_ids)

    @property
    def branch_ids(self) -> tuple[str, ...]:
        return tuple(b.id for b in self.scenario.vessel.branches)

    @property
    def strain_per_moment(self) -> float:
        """r / (E I) in 1/(N·m): the surface strain of a section per unit moment."""
        spec = self.scenario.catheter
        return strain_per_moment(spec.radius_cm, spec.bending_stiffness_nm2)

    def summary(self) -> list[ActuatorSummary]:
        rows = []
        per_moment = self.strain_per_moment
        for d in self.designs:
            tracks = self.tracks.get(d, {})
            done = [tracks[b] for b in self.branch_ids if b in tracks]
            disc = [t.discrepancy for t in done if t.steps]
            shares = self.time_share_s.get(d, {})
            moment = max((t.max_moment_Nm for t in done), default=math.nan)
            rows.append(
                ActuatorSummary(
                    n=int(d),
                    branches_passed=sum(t.success for t in done),
                    branches_total=len(self.branch_ids),
                    mean_time_s=float(np.mean([shares.get(t.branch, 0.0) for t in done]))
                    if done
                    else math.nan,
                    mean_full_time_s=float(np.mean([t.total_time_s for t in done]))
                    if done
                    else math.nan,
                    mean_discrepancy_cm=float(np.mean(disc)) if disc else math.nan,
                    steps_solved=self.steps_solved.get(d, 0),
                    pattern=d.pattern,
                    max_moment_Nm=moment,
                    max_strain=moment * per_moment,
                )
            )
        return rows

    @property
    def selected_design(self) -> Design | None:
        """The simplest design that tracks every branch (fewest actuators; among equal
        counts the pattern with the lowest mean discrepancy), or None (also None for
        an incomplete run)."""
        if not self.complete:
            return None
        return simplest_design(self.summary())

    @property
    def selected_actuators(self) -> int | None:
        """The selected design (a :class:`Design`, i.e. its actuator count), or None."""
        return self.selected_design


def strain_per_moment(radius_cm: float, bending_stiffness_nm2: float) -> float:
    """r / (E I) in 1/(N·m) (r in metres): the strain epsilon = r |M| / (E I) per N·m
    (method.md section 9)."""
    return (float(radius_cm) / 100.0) / float(bending_stiffness_nm2)
