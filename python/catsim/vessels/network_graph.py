"""The graph of centerline pieces: nodes where lines meet, orientation from the inlet.

Used by :mod:`catsim.vessels.network`. Lines meet where an end point of one lies
within ``join_tolerance_cm`` of an end point or a vertex of another (Slicer pieces
meet at end points; a piece may also start at an inner vertex of another, which
then is cut there). From the inlet node a breadth-first walk orients every piece
away from the inlet; a second way to a node is a loop, a line that meets no other
line joins nothing, and with named outlets the walk stops at each outlet's far end
(pieces beyond it are dropped).
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from catsim._checks import did_you_mean
from catsim.errors import CatsimError

from .readers.lines import CenterlineLines

__all__ = ["NetworkError", "OrientedPiece", "PieceGraph", "Walk", "end_points"]


class NetworkError(CatsimError):
    """Centerline lines that do not make one rooted tree (loop, gap, two inlets, ...)."""


@dataclass(frozen=True)
class OrientedPiece:
    """A piece of one input line, oriented away from the inlet.

    Attributes
    ----------
    name : str
        The line's name.
    line : int
        Index of the line in the input.
    first_vertex, last_vertex : int
        The piece's vertex range in the line (inclusive, ``first < last``), as stored.
    reversed : bool
        True when the piece runs from ``last_vertex`` to ``first_vertex`` away from
        the inlet (the file has it against the direction of insertion).
    parent : int or None
        Index (in :attr:`Walk.pieces`) of the piece it continues, None at the inlet.
    """

    name: str
    line: int
    first_vertex: int
    last_vertex: int
    reversed: bool
    parent: int | None


def end_points(lines: CenterlineLines) -> list[tuple[str, str, NDArray[np.float64]]]:
    """The end points an integer ``inlet`` indexes: ``2*i`` = start of line i, ``2*i+1`` = end."""
    return [
        (name, end, pts[0] if end == "start" else pts[-1])
        for name, pts in zip(lines.names, lines.lines, strict=True)
        for end in ("start", "end")
    ]


@dataclass
class _Piece:
    line: int
    first: int
    last: int
    start_node: int
    end_node: int


@dataclass(frozen=True)
class Walk:
    """The oriented pieces from the inlet and the root-to-outlet piece chains."""

    pieces: tuple[OrientedPiece, ...]
    outlets: tuple[tuple[str, tuple[int, ...]], ...]  # (line name, piece chain)
    dropped: tuple[str, ...]
    inlet_cm: NDArray[np.float64]


class PieceGraph:
    """Lines cut into pieces at their meeting points, with the nodes they join."""

    def __init__(self, lines: CenterlineLines, join_tolerance_cm: float) -> None:
        self.lines = lines
        self.tol = join_tolerance_cm
        self.node_xyz: list[NDArray[np.float64]] = []
        ends = [self._node(p) for pts in lines.lines for p in (pts[0], pts[-1])]
        self.line_ends = [(ends[2 * i], ends[2 * i + 1]) for i in range(len(lines))]
        cuts: list[dict[int, int]] = [{} for _ in lines.lines]
        for node, q in enumerate(list(self.node_xyz)):
            for i, pts in enumerate(lines.lines):
                if node in self.line_ends[i] or pts.shape[0] < 3:
                    continue
                d = np.linalg.norm(pts[1:-1] - q, axis=1)
                k = int(np.argmin(d))
                if d[k] <= self.tol:
                    cuts[i][k + 1] = node
        self.pieces: list[_Piece] = []
        for i, pts in enumerate(lines.lines):
            marks = [(0, self.line_ends[i][0]), *sorted(cuts[i].items())]
            marks.append((pts.shape[0] - 1, self.line_ends[i][1]))
            for (a, na), (b, nb) in itertools.pairwise(marks):
                self.pieces.append(_Piece(i, a, b, na, nb))
        self.at_node: list[list[int]] = [[] for _ in self.node_xyz]
        for k, piece in enumerate(self.pieces):
            if piece.start_node == piece.end_node:
                self._fail(
                    piece.line,
                    "the line closes on itself (its ends meet): a loop, not a vessel path",
                )
            self.at_node[piece.start_node].append(k)
            self.at_node[piece.end_node].append(k)
        self._check_joined()

    def _node(self, p: NDArray[np.float64]) -> int:
        for k, q in enumerate(self.node_xyz):
            if float(np.linalg.norm(p - q)) <= self.tol:
                return k
        self.node_xyz.append(p)
        return len(self.node_xyz) - 1

    def _fail(self, line: int, reason: str) -> None:
        raise NetworkError(
            f"line {self.lines.names[line]!r}: {reason}",
            file=self.lines.files[line],
            field=self.lines.fields[line],
        )

    def _check_joined(self) -> None:
        if len(self.lines) < 2:
            return
        nodes_of = [set() for _ in self.lines.lines]
        for piece in self.pieces:
            nodes_of[piece.line] |= {piece.start_node, piece.end_node}
        for i, own in enumerate(nodes_of):
            if any(own & other for j, other in enumerate(nodes_of) if j != i):
                continue
            others = np.vstack([p for j, p in enumerate(self.lines.lines) if j != i])
            gaps = [float(np.min(np.linalg.norm(others - e, axis=1))) for e in self._ends(i)]
            self._fail(
                i,
                f"joins no other line: its start and end are {gaps[0]:.4g} cm and "
                f"{gaps[1]:.4g} cm from the nearest other line (join_tolerance_cm = "
                f"{self.tol:g}); the lines of a network start at one inlet (VMTK) or meet "
                "at end points (Slicer)",
            )

    def _ends(self, line: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        pts = self.lines.lines[line]
        return pts[0], pts[-1]

    # ------------------------------------------------------------------ inlet

    def inlet_node(self, inlet: object) -> int:
        """The node of ``inlet``: "auto", an end index, (name, "start"|"end") or (x, y, z) cm."""
        lines = self.lines
        where = {"file": lines.file if len(set(lines.files)) == 1 else None, "field": "inlet"}
        if isinstance(inlet, str):
            if inlet != "auto":
                raise NetworkError(
                    'must be "auto", an end point index, (line name, "start" or "end") '
                    "or (x, y, z) in cm",
                    value=inlet,
                    **where,
                )
            return self._auto_inlet(where)
        if isinstance(inlet, (int, np.integer)) and not isinstance(inlet, bool):
            n = 2 * len(lines)
            if not 0 <= int(inlet) < n:
                raise NetworkError(
                    f"end point index out of range: 0 to {n - 1} (2*i = start of line i, "
                    "2*i+1 = its end)",
                    value=int(inlet),
                    **where,
                )
            return self.line_ends[int(inlet) // 2][int(inlet) % 2]
        if isinstance(inlet, Sequence) and len(inlet) == 2 and isinstance(inlet[0], str):
            name, end = inlet
            if name not in lines.names:
                hint = did_you_mean(name, lines.names)
                raise NetworkError(
                    f"no line named {name!r}" + (f"; did you mean {hint!r}?" if hint else ""),
                    value=list(inlet),
                    **where,
                )
            if end not in ("start", "end"):
                raise NetworkError('the end must be "start" or "end"', value=list(inlet), **where)
            return self.line_ends[lines.names.index(name)][0 if end == "start" else 1]
        try:
            q = np.asarray(inlet, dtype=np.float64)
        except (TypeError, ValueError):
            q = np.empty(0)
        if q.shape != (3,) or not np.all(np.isfinite(q)):
            raise NetworkError(
                'must be "auto", an end point index, (line name, "start" or "end") or '
                "(x, y, z) in cm",
                value=inlet,
                **where,
            )
        return int(np.argmin([np.linalg.norm(p - q) for p in self.node_xyz]))

    def _auto_inlet(self, where: dict[str, object]) -> int:
        starts = np.zeros(len(self.node_xyz), dtype=np.int64)
        for a, _ in self.line_ends:
            starts[a] += 1
        open_end = np.array([len(pieces) == 1 for pieces in self.at_node])
        # Most line starts; among equals, an open end (a node only one piece touches).
        score = starts * 2 + open_end
        best = np.flatnonzero(score == score.max())
        if best.size > 1:
            shown = "; ".join(
                f"({', '.join(f'{v:.4g}' for v in self.node_xyz[k])}) cm, start of "
                + ", ".join(
                    repr(self.lines.names[i]) for i, (a, _) in enumerate(self.line_ends) if a == k
                )
                for k in best[:4]
            )
            raise NetworkError(
                f'"auto" finds {best.size} inlets, each the start of {int(starts[best[0]])} '
                f"line(s): {shown}; give inlet = an end point index, (line name, "
                '"start" or "end") or (x, y, z) in cm',
                value="auto",
                **where,
            )
        return int(best[0])

    # ------------------------------------------------------------------ walk

    def walk(self, root: int, outlets: Sequence[str] | None) -> Walk:
        """Orient the pieces from ``root``; chains to each outlet (all leaves if None)."""
        lines = self.lines
        outlet_lines = self._outlet_lines(outlets)
        visited = {root}
        via: dict[int, int] = {}  # node -> index of the oriented piece reaching it
        used = [False] * len(self.pieces)
        oriented: list[OrientedPiece] = []
        leaf_of: list[int] = []  # oriented pieces ending in a terminal outlet node
        children: dict[int | None, list[int]] = {None: []}
        queue = deque([root])
        while queue:
            u = queue.popleft()
            for k in self.at_node[u]:
                if used[k]:
                    continue
                used[k] = True
                piece = self.pieces[k]
                backwards = piece.start_node != u
                v = piece.start_node if backwards else piece.end_node
                parent = via.get(u)
                index = len(oriented)
                oriented.append(
                    OrientedPiece(
                        lines.names[piece.line],
                        piece.line,
                        piece.first,
                        piece.last,
                        backwards,
                        parent,
                    )
                )
                children.setdefault(parent, []).append(index)
                children[index] = []
                if piece.line in outlet_lines and v in self.line_ends[piece.line]:
                    leaf_of.append(index)
                    continue
                if v in visited:
                    self._loop(oriented, via, u, v, index)
                visited.add(v)
                via[v] = index
                queue.append(v)
        unreached = sorted({p.line for k, p in enumerate(self.pieces) if not used[k]})
        if outlets is None:
            if unreached:
                i = unreached[0]
                self._fail(i, "is not connected to the inlet (it meets only lines that do not)")
            leaves = [k for k in _preorder(children) if not children[k]]
            chains = [(oriented[k].name, _chain(oriented, k)) for k in leaves]
        else:
            by_line = {oriented[k].line: k for k in leaf_of}
            chains = []
            for name in outlets:
                line = lines.names.index(name)
                if line not in by_line:
                    self._fail(
                        line,
                        "is a named outlet the walk from the inlet does not reach (beyond another "
                        "outlet, or not connected)",
                    )
                chains.append((name, _chain(oriented, by_line[line])))
        kept = sorted({k for _, chain in chains for k in chain})
        renumber = {old: new for new, old in enumerate(kept)}
        pieces = tuple(
            OrientedPiece(
                p.name,
                p.line,
                p.first_vertex,
                p.last_vertex,
                p.reversed,
                None if p.parent is None else renumber[p.parent],
            )
            for p in (oriented[k] for k in kept)
        )
        kept_lines = {p.line for p in pieces}
        dropped = tuple(n for i, n in enumerate(lines.names) if i not in kept_lines)
        chains_new = tuple((name, tuple(renumber[k] for k in chain)) for name, chain in chains)
        return Walk(pieces, chains_new, dropped, np.array(self.node_xyz[root]))

    def _outlet_lines(self, outlets: Sequence[str] | None) -> set[int]:
        if outlets is None:
            return set()
        if isinstance(outlets, str) or not outlets:
            raise NetworkError(
                "must be a non-empty list of line names", field="outlets", value=outlets
            )
        for name in outlets:
            if name not in self.lines.names:
                hint = did_you_mean(name, self.lines.names)
                raise NetworkError(
                    f"no line named {name!r}"
                    + (f"; did you mean {hint!r}?" if hint else "")
                    + f" (lines: {', '.join(self.lines.names[:12])})",
                    field="outlets",
                    value=name,
                )
        if len(set(outlets)) != len(outlets):
            raise NetworkError("names an outlet twice", field="outlets", value=list(outlets))
        return {self.lines.names.index(name) for name in outlets}

    def _loop(
        self, oriented: list[OrientedPiece], via: dict[int, int], u: int, v: int, closing: int
    ) -> None:
        """Raise the loop error: the pieces from the two ways to ``v`` back to where they part."""
        up_u, up_v = _chain(oriented, via[u]) if u in via else (), _chain(oriented, via[v])
        common = 0
        while common < min(len(up_u), len(up_v)) and up_u[common] == up_v[common]:
            common += 1
        cycle = [*up_v[common:], *reversed(up_u[common:]), closing]
        names = list(dict.fromkeys(oriented[k].name for k in cycle))
        xyz = ", ".join(f"{c:.4g}" for c in self.node_xyz[v])
        line = oriented[closing].line
        raise NetworkError(
            f"the lines {', '.join(repr(n) for n in names)} form a loop (two ways from the "
            f"inlet meet at ({xyz}) cm): a tree has one way to each outlet; leave a line out, "
            "or name the outlets (outlets = [...]) so that the walk stops at them",
            file=self.lines.files[line],
            field=self.lines.fields[line],
        )


def _chain(oriented: list[OrientedPiece] | tuple[OrientedPiece, ...], k: int) -> tuple[int, ...]:
    chain = []
    at: int | None = k
    while at is not None:
        chain.append(at)
        at = oriented[at].parent
    return tuple(reversed(chain))


def _preorder(children: dict[int | None, list[int]]) -> list[int]:
    order: list[int] = []
    stack = list(reversed(children[None]))
    while stack:
        k = stack.pop()
        order.append(k)
        stack.extend(reversed(children[k]))
    return order
