"""Comparing selection runs in tests: every number of every trajectory but times.
Imported by the test modules (not a test module itself)."""

from __future__ import annotations

import dataclasses

from catsim.planning.selection import SelectionResult


def plan(result: SelectionResult) -> dict:
    """Every number of every trajectory except wall-clock times."""
    out = {}
    for n, tracks in result.tracks.items():
        for branch, t in tracks.items():
            steps = [dataclasses.replace(s, time_s=0.0) for s in t.steps]
            failure = dataclasses.replace(t.failure, time_s=0.0) if t.failure else None
            out[(n, branch)] = (steps, failure, t.n_targets)
    return out
