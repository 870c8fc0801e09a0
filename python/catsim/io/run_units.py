"""Units of work to and from the JSON the durable store keeps.

A unit of ``select`` is a :class:`~catsim.planning.walk.GroupOutcome` (the steps a
group of branches ran together, the state it ends in, its subgroups); a unit of
``track`` is one step and the state after it. States are stored with every float
exact (JSON written with ``repr`` reads back to the same bits), so a resumed run
continues from exactly where the killed one stopped.

A 3D state adds its roll and base frame, a unit of a non-planar design its pattern;
units of 2D planar runs are stored as before, and old stores read as planar and 2D.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from catsim.io.encoding import json_bytes, raw_record, record_from_dict, record_to_dict
from catsim.io.store import unit_json
from catsim.planning.designs import PLANAR, Design
from catsim.planning.records import StepFailure, StepRecord, TrackState
from catsim.planning.walk import GroupOutcome

__all__ = [
    "decode_outcome",
    "decode_state",
    "decode_step",
    "encode_outcome",
    "encode_outcome_text",
    "encode_state",
    "encode_step",
    "step_key",
]


def encode_state(state: TrackState) -> dict[str, Any]:
    out: dict[str, Any] = {
        "moments": [float(v) for v in state.moments],
        "depth": float(state.depth),
        "base": [float(v) for v in state.base],
        "heading": float(state.heading),
        "steps_done": int(state.steps_done),
        "last_action": None if state.last_action is None else [float(v) for v in state.last_action],
    }
    if state.frame is not None:
        out["roll"] = float(state.roll)
        out["frame"] = [float(v) for v in np.asarray(state.frame).reshape(9)]
    return out


def decode_state(data: Mapping[str, Any]) -> TrackState:
    last = data["last_action"]
    frame = data.get("frame")
    return TrackState(
        moments=np.array(data["moments"], dtype=np.float64),
        depth=float(data["depth"]),
        base=np.array(data["base"], dtype=np.float64),
        heading=float(data["heading"]),
        steps_done=int(data["steps_done"]),
        last_action=None if last is None else np.array(last, dtype=np.float64),
        roll=float(data.get("roll", 0.0)),
        frame=None if frame is None else np.array(frame, dtype=np.float64).reshape(3, 3),
    )


def encode_outcome(out: GroupOutcome) -> dict[str, Any]:
    design = Design(out.n)
    pattern = {} if design.is_planar else {"pattern": design.pattern}
    return {
        "n": int(design),
        **pattern,
        "group": list(out.group),
        "records": [record_to_dict(r) for r in out.records],
        "failure": None if out.failure is None else record_to_dict(out.failure),
        "state": encode_state(out.state),
        "children": [list(c) for c in out.children],
        "solved": [encode_outcome(s) for s in out.solved],
    }


def encode_outcome_text(out: GroupOutcome) -> str:
    """``json.dumps`` of :func:`encode_outcome` as the store writes it (compact), the
    same JSON value, faster: the step records, which :func:`encode_outcome` writes as
    strict JSON anyway, by orjson; the state (NaN kept, as the store keeps it) and the
    rest by the standard library. For :meth:`RunStore.put_text`."""
    design = Design(out.n)
    pattern = "" if design.is_planar else f',"pattern":{unit_json(design.pattern)}'
    records = json_bytes([raw_record(r) for r in out.records]).decode("utf-8")
    failure = "null" if out.failure is None else json_bytes(raw_record(out.failure)).decode()
    solved = ",".join(encode_outcome_text(s) for s in out.solved)
    return (
        f'{{"n":{int(design)}{pattern},"group":{unit_json(list(out.group))},"records":{records},'
        f'"failure":{failure},"state":{unit_json(encode_state(out.state))},'
        f'"children":{unit_json([list(c) for c in out.children])},"solved":[{solved}]}}'
    )


def decode_outcome(data: Mapping[str, Any]) -> GroupOutcome:
    failure = data["failure"]
    return GroupOutcome(
        n=Design(int(data["n"]), str(data.get("pattern", PLANAR))),
        group=tuple(int(b) for b in data["group"]),
        records=[record_from_dict(StepRecord, r) for r in data["records"]],
        failure=None if failure is None else record_from_dict(StepFailure, failure),
        state=decode_state(data["state"]),
        children=[tuple(int(b) for b in c) for c in data["children"]],
        solved=[decode_outcome(s) for s in data["solved"]],
    )


def step_key(step: int) -> str:
    """Store key of step ``step`` of a trajectory (zero-padded: keys sort as steps)."""
    return f"{int(step):06d}"


def encode_step(outcome: StepRecord | StepFailure, state: TrackState) -> dict[str, Any]:
    kind = "failure" if isinstance(outcome, StepFailure) else "record"
    return {kind: record_to_dict(outcome), "state": encode_state(state)}


def decode_step(data: Mapping[str, Any]) -> tuple[StepRecord | StepFailure, TrackState]:
    state = decode_state(data["state"])
    if "failure" in data:
        return record_from_dict(StepFailure, data["failure"]), state
    return record_from_dict(StepRecord, data["record"]), state
