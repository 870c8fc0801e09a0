"""Ranking candidates by Deb's feasible-first rules, and the incumbent that applies them.

Constraint values are signed as in :mod:`catsim.optimizers.problem` (``c_j <= 0`` is
satisfied). Candidates are ranked by the pair ``(violation, objective)``:

* a feasible point (all constraints ``<= 0``, violation 0) beats any infeasible one;
* among infeasible points the smaller total violation ``sum_j max(c_j, 0)`` wins;
* among feasible points the smaller objective wins.

Violations are summed in the constraints' own units (catsim's are both distances in
the scenario's length unit). A NaN objective counts as ``+inf`` and a NaN constraint
as an infinite violation, so a broken candidate never wins. Each built-in optimiser
documents how it uses this ranking in its module docstring.
"""

from __future__ import annotations

import math

import numpy as np

from catsim.optimizers.problem import OptimizerResult, StepProblem

__all__ = ["Incumbent", "feasible_first_order", "reflect_into_unit_box", "total_violation"]


def total_violation(constraints: np.ndarray) -> np.ndarray:
    """Total violation ``sum_j max(c_j, 0)`` per row of a ``(K, m)`` array.

    NaN constraint values give ``inf``, so a broken candidate ranks last.
    """
    viol = np.maximum(constraints, 0.0).sum(axis=1)
    viol[np.isnan(viol)] = np.inf
    return viol


def feasible_first_order(objective: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """Indices that sort candidates best first by Deb's feasible-first rules.

    Parameters
    ----------
    objective : numpy.ndarray
        ``(K,)`` objective values (NaN counts as ``+inf``).
    violation : numpy.ndarray
        ``(K,)`` total violations from :func:`total_violation`.

    Returns
    -------
    numpy.ndarray
        ``(K,)`` stable ordering: by violation, then by objective.
    """
    obj = np.where(np.isnan(objective), np.inf, objective)
    return np.lexsort((obj, violation))


def reflect_into_unit_box(z: np.ndarray) -> np.ndarray:
    """Fold points into ``[0, 1]`` by mirroring at the faces (a triangle wave).

    Unlike clipping, mirroring keeps a distribution's mass inside the box instead of
    piling it on the faces, and it is the identity inside the box.
    """
    t = np.mod(z, 2.0)
    return np.where(t > 1.0, 2.0 - t, t)


class Incumbent:
    """Evaluate batches through a problem, count the budget and keep the best point.

    "Best" follows Deb's rules (see the module docstring). Plugins use one instance
    per :meth:`Optimizer.minimize` call and return :meth:`result`.

    Parameters
    ----------
    problem : StepProblem
        The problem whose :attr:`StepProblem.evaluate` is called.
    max_evaluations : int, optional
        A budget below the problem's own (the smaller of the two applies).
    """

    def __init__(self, problem: StepProblem, max_evaluations: int | None = None) -> None:
        self.problem = problem
        self.budget = problem.max_evaluations
        if max_evaluations is not None:
            self.budget = min(self.budget, int(max_evaluations))
        self.evaluations = 0
        self.batches = 0
        self._m = len(problem.constraint_names)
        self.x: np.ndarray | None = None
        self.objective = math.inf
        self.violation = math.inf
        self.constraints = np.full(self._m, np.inf)

    @property
    def remaining(self) -> int:
        """Evaluations left in the budget."""
        return self.budget - self.evaluations

    @property
    def feasible(self) -> bool:
        """True once a feasible point has been evaluated."""
        return self.violation == 0.0

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the rows of ``X`` (actions, inside the bounds) as one batch.

        Parameters
        ----------
        X : numpy.ndarray
            ``(K, nvars)`` candidates, ``1 <= K <= remaining``.

        Returns
        -------
        objective, constraints, violation : numpy.ndarray
            ``(K,)``, ``(K, m)`` and ``(K,)`` arrays (objective NaN replaced by inf).

        Raises
        ------
        RuntimeError
            If the batch would exceed the budget, or ``problem.evaluate`` returns
            arrays of the wrong shape.
        """
        X = np.ascontiguousarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[0] < 1 or X.shape[1] != self.problem.nvars:
            raise RuntimeError(
                f"optimiser bug: batch of shape {X.shape}, expected (K>=1, {self.problem.nvars})"
            )
        k = X.shape[0]
        if k > self.budget - self.evaluations:
            raise RuntimeError(
                f"optimiser bug: batch of {k} exceeds the remaining budget of "
                f"{self.budget - self.evaluations} evaluations"
            )
        ev = self.problem.evaluate(X)
        # Copies: the evaluator may reuse its output buffers on the next call.
        obj = np.array(ev.objective, dtype=np.float64)
        cons = np.array(ev.constraints, dtype=np.float64)
        if obj.shape != (k,) or cons.shape != (k, self._m):
            raise RuntimeError(
                f"StepProblem.evaluate returned objective {obj.shape} and constraints "
                f"{cons.shape} for {k} candidates; expected ({k},) and ({k}, {self._m}) "
                f"for constraints {self.problem.constraint_names}"
            )
        self.evaluations += k
        self.batches += 1
        if k == 1:
            # Fast path for one-at-a-time optimisers (COBYLA): plain floats.
            f0 = float(obj[0])
            if f0 != f0:
                f0 = math.inf
                obj[0] = f0
            v0 = 0.0
            for c in cons[0].tolist():
                if c > 0.0:
                    v0 += c
                elif c != c:
                    v0 = math.inf
            if v0 < self.violation or (
                v0 == self.violation and (f0 < self.objective or self.x is None)
            ):
                self.x = X[0].copy()
                self.objective = f0
                self.violation = v0
                self.constraints = cons[0].copy()
            return obj, cons, np.array([v0])
        nan = np.isnan(obj)
        if nan.any():
            obj[nan] = np.inf
        viol = total_violation(cons)
        # Best of the batch by (violation, objective), then compare with the incumbent.
        vmin = viol.min()
        if vmin <= self.violation:
            cand = np.flatnonzero(viol == vmin)
            i = int(cand[np.argmin(obj[cand])]) if cand.size > 1 else int(cand[0])
            if vmin < self.violation or obj[i] < self.objective or self.x is None:
                self.x = X[i].copy()
                self.objective = float(obj[i])
                self.violation = float(vmin)
                self.constraints = cons[i].copy()
        return obj, cons, viol

    def record(
        self, x: np.ndarray, objective: float, constraints: np.ndarray, evaluations: int
    ) -> None:
        """Count ``evaluations`` made outside :meth:`evaluate` and offer their best point.

        For the core's local problem (``StepProblem.local``), which evaluates points
        itself: ``x`` is its best point, with the objective and ``(m,)`` constraint
        values its evaluation returned.

        Raises
        ------
        RuntimeError
            If the evaluations exceed the remaining budget.
        """
        k = int(evaluations)
        if k < 0 or k > self.budget - self.evaluations:
            raise RuntimeError(
                f"optimiser bug: {k} evaluations exceed the remaining budget of "
                f"{self.budget - self.evaluations} evaluations"
            )
        self.evaluations += k
        cons = np.array(constraints, dtype=np.float64).reshape(self._m)
        f0 = float(objective)
        if f0 != f0:
            f0 = math.inf
        v0 = float(total_violation(cons[None, :])[0])
        if v0 < self.violation or (
            v0 == self.violation and (f0 < self.objective or self.x is None)
        ):
            self.x = np.array(x, dtype=np.float64)
            self.objective = f0
            self.violation = v0
            self.constraints = cons

    def result(self, iterations: int) -> OptimizerResult:
        """The best point so far as an :class:`OptimizerResult`."""
        if self.x is None:
            raise RuntimeError("optimiser bug: result() before any evaluation")
        return OptimizerResult(
            x=self.x.copy(),
            objective=self.objective,
            constraints=self.constraints.copy(),
            evaluations=self.evaluations,
            iterations=int(iterations),
        )
