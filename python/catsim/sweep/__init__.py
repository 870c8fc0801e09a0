"""Design studies: ``catsim sweep`` over designs x vessels x seeds (issue 13).

:mod:`.study` reads and validates a study file into its cases; :mod:`.run` runs
them (in this process, or on a Dask cluster through
:mod:`catsim.planning.dask_runner`) streaming every finished unit into one durable
store; :mod:`.summary` is the record of a finished case and the design x vessel
table; :mod:`.folder` reads a sweep folder back and writes its views (table and
:mod:`.figures`). Robustness under uncertainty: :mod:`.uncertainty` (the
``[uncertainty]`` table, the sampling rule, a sample's perturbed catheter and vessel,
the Wilson interval) and :mod:`.uncertainty_reading` (the open-loop and re-planned
readings). Design optimisation (``catsim design``): :mod:`.design_space` (what varies
and how a CMA-ES vector maps to a design) and :mod:`.design` (the CMA-ES run whose
evaluations are sweep cases, ranked by branches tracked, robust success, strain).
"""

from __future__ import annotations

from catsim.sweep.study import Case, Design, Study, StudyError, VesselEntry, load_study

__all__ = ["Case", "Design", "Study", "StudyError", "VesselEntry", "load_study"]
