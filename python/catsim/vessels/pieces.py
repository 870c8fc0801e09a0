"""Vessel pieces: centerlines written as straight lines and circular arcs.

A vessel can be written as a list of pieces (method.md, section 6), starting at a
point with a heading (default: the origin, heading +90°, i.e. along +y):

- ``"line L"``: straight, length ``L`` cm;
- ``"arc R THETA"``: circular, radius ``R`` cm, turning by ``THETA`` degrees
  (positive = counter-clockwise).

:func:`pieces_to_polyline` turns such a list into a dense polyline (cm): a line
contributes its end vertex, an arc is sampled finely enough that the polyline
never deviates from the true arc by more than ``max_sagitta_cm``. Every vertex of
an arc is computed in closed form from the arc's start, so error does not
accumulate along the arc.

Pure Python + numpy: this module does not need the compiled core.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from catsim._checks import is_number, number_fault
from catsim.errors import CatsimError

__all__ = [
    "ArcPiece",
    "LinePiece",
    "Piece",
    "PieceError",
    "parse_piece",
    "parse_pieces",
    "pieces_to_polyline",
]

#: Largest turn of one arc piece, in degrees (a full circle).
MAX_ARC_TURN_DEG = 360.0


class PieceError(CatsimError):
    """A vessel piece that cannot be parsed or is geometrically invalid.

    ``str()`` reads ``"piece 2 ('arc 5'): REASON"`` (just the reason when the
    position is unknown).

    Attributes
    ----------
    index : int or None
        Position of the offending piece in the list (0-based), when known.
    piece : object
        The piece as given by the user.
    reason : str
        What is wrong and what is allowed, without the position prefix.
    """

    def __init__(self, reason: str, *, index: int | None = None, piece: object = None) -> None:
        self.index = index
        self.piece = piece
        where = None if index is None else f"piece {index} ({piece!r})"
        super().__init__(reason, display=where)


def _exact(value: float) -> str:
    """Shortest text that reads back as the same float ("8" rather than "8.0")."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


@dataclass(frozen=True)
class LinePiece:
    """A straight vessel piece of length ``length_cm`` (cm).

    ``str()`` gives the piece string (``"line 8"``) that parses back to the same piece.
    """

    length_cm: float

    def __str__(self) -> str:
        return f"line {_exact(self.length_cm)}"


@dataclass(frozen=True)
class ArcPiece:
    """A circular vessel piece: radius ``radius_cm`` (cm), signed turn ``angle_deg`` (degrees).

    A positive angle turns counter-clockwise (to the left when walking along it).
    ``str()`` gives the piece string (``"arc 10 +40"``) that parses back exactly.
    """

    radius_cm: float
    angle_deg: float

    @property
    def length_cm(self) -> float:
        """Arc length R·|θ| in cm."""
        return self.radius_cm * math.radians(abs(self.angle_deg))

    def __str__(self) -> str:
        sign = "+" if self.angle_deg > 0 else ""
        return f"arc {_exact(self.radius_cm)} {sign}{_exact(self.angle_deg)}"


Piece = LinePiece | ArcPiece

_PIECE_SYNTAX = "expected 'line L' or 'arc R THETA' (L, R in cm; THETA in degrees, + = CCW)"


def _to_float(token: object, what: str) -> float:
    """Parse one numeric token of a piece; bool is not a number."""
    if isinstance(token, bool):
        raise PieceError(f"{what} must be a number, got {token!r}")
    if is_number(token):
        value = float(token)  # type: ignore[arg-type]
    elif isinstance(token, str):
        # method.md writes minus signs as U+2212; accept them in files too.
        text = token.strip().replace("\u2212", "-")
        try:
            value = float(text)
        except ValueError:
            raise PieceError(f"{what} must be a number, got {token!r}; {_PIECE_SYNTAX}") from None
    else:
        raise PieceError(f"{what} must be a number, got {type(token).__name__} {token!r}")
    if not math.isfinite(value):
        raise PieceError(f"{what} must be finite, got {value!r}")
    return value


def parse_piece(spec: str | Sequence[object] | Piece) -> Piece:
    """Parse one vessel piece.

    Parameters
    ----------
    spec : str, tuple or Piece
        ``"line 8"``, ``"arc 10 +40"``, ``("line", 8)``, ``("arc", 10, 40)`` or an
        already built :class:`LinePiece` / :class:`ArcPiece` (validated again).

    Returns
    -------
    LinePiece or ArcPiece

    Raises
    ------
    PieceError
        If the piece is malformed: unknown kind, wrong number of values,
        non-numeric, non-finite or non-positive length/radius, a zero turn or a turn
        larger than 360°.
    """
    if isinstance(spec, LinePiece):
        tokens: list[object] = ["line", spec.length_cm]
    elif isinstance(spec, ArcPiece):
        tokens = ["arc", spec.radius_cm, spec.angle_deg]
    elif isinstance(spec, str):
        tokens = [t for t in re.split(r"[\s,]+", spec.strip()) if t]
    elif isinstance(spec, Sequence):
        tokens = list(spec)
    else:
        raise PieceError(f"a piece must be a string or a tuple, got {type(spec).__name__}")
    if not tokens:
        raise PieceError(f"empty piece; {_PIECE_SYNTAX}")
    kind = tokens[0]
    if not isinstance(kind, str) or kind.lower() not in ("line", "arc"):
        raise PieceError(f"unknown piece kind {kind!r}; {_PIECE_SYNTAX}")
    kind = kind.lower()
    if kind == "line":
        if len(tokens) != 2:
            raise PieceError(
                f"a line takes exactly one value, its length: 'line L' (cm); got {len(tokens) - 1}"
            )
        length = _to_float(tokens[1], "line length (cm)")
        if length <= 0.0:
            raise PieceError(f"line length must be positive (cm), got {length!r}")
        return LinePiece(length)
    if len(tokens) != 3:
        raise PieceError(
            f"an arc takes exactly two values: 'arc R THETA' (R in cm, THETA in "
            f"degrees, + = CCW); got {len(tokens) - 1}"
        )
    radius = _to_float(tokens[1], "arc radius (cm)")
    angle = _to_float(tokens[2], "arc angle (degrees)")
    if radius <= 0.0:
        raise PieceError(f"arc radius must be positive (cm), got {radius!r}")
    if angle == 0.0 or abs(angle) > MAX_ARC_TURN_DEG:
        raise PieceError(
            f"arc angle must be non-zero and at most {MAX_ARC_TURN_DEG:g} degrees "
            f"in magnitude, got {angle!r}"
        )
    return ArcPiece(radius, angle)


def parse_pieces(pieces: Sequence[str | Sequence[object] | Piece]) -> list[Piece]:
    """Parse a list of pieces; errors carry the index of the bad piece.

    Raises
    ------
    PieceError
        With ``index`` set, if any piece is malformed or the list is empty.
    """
    if isinstance(pieces, str) or not isinstance(pieces, Sequence):
        raise PieceError("pieces must be a list of pieces such as ['line 8', 'arc 10 +40']")
    if len(pieces) == 0:
        raise PieceError("a vessel needs at least one piece")
    out: list[Piece] = []
    for i, spec in enumerate(pieces):
        try:
            out.append(parse_piece(spec))
        except PieceError as exc:
            raise PieceError(exc.reason, index=i, piece=spec) from None
    return out


def _arc_step_rad(radius_cm: float, max_sagitta_cm: float) -> float:
    """Largest turn per polyline chord with sagitta R(1 - cos(dθ/2)) <= max_sagitta_cm."""
    if max_sagitta_cm >= radius_cm:
        return math.pi / 4.0  # tiny arc: a few chords still keep its shape recognisable
    return min(math.pi / 4.0, 2.0 * math.acos(1.0 - max_sagitta_cm / radius_cm))


def pieces_to_polyline(
    pieces: Sequence[str | tuple | Piece],
    *,
    start: Sequence[float] = (0.0, 0.0),
    heading_deg: float = 90.0,
    max_sagitta_cm: float = 1e-5,
) -> NDArray[np.float64]:
    """Turn a list of vessel pieces into a polyline.

    Parameters
    ----------
    pieces : sequence of str, tuple or Piece
        For example ``["line 8", "arc 10 +40", ("line", 4)]``; see :func:`parse_piece`.
    start : (2,) sequence of float, optional
        First point in cm (default the origin).
    heading_deg : float, optional
        Initial heading in degrees from +x (default 90: along +y).
    max_sagitta_cm : float, optional
        Largest distance allowed between an arc and its polyline chords, in cm
        (default 1e-5 cm).

    Returns
    -------
    ndarray of shape (N, 2)
        Vertices in cm, starting at ``start``; a line adds its end vertex, an arc
        adds ``ceil(|θ| / dθ)`` vertices with every chord's sagitta below
        ``max_sagitta_cm``. No two consecutive vertices coincide.

    Raises
    ------
    PieceError
        If a piece is malformed (see :func:`parse_piece`).
    ValueError
        If ``start``, ``heading_deg`` or ``max_sagitta_cm`` is invalid.
    """
    parsed = parse_pieces(pieces)
    start_arr = np.asarray(start, dtype=np.float64)
    if start_arr.shape != (2,) or not np.all(np.isfinite(start_arr)):
        raise ValueError(f"start must be two finite numbers (cm), got {start!r}")
    if number_fault(heading_deg) is not None:
        raise ValueError(f"heading_deg must be finite, got {heading_deg!r}")
    if number_fault(max_sagitta_cm, "positive") is not None:
        raise ValueError(f"max_sagitta_cm must be a positive number (cm), got {max_sagitta_cm!r}")

    x, y = float(start_arr[0]), float(start_arr[1])
    # Headings are summed in degrees so that e.g. 90 + 40 - 60 stays exact.
    heading = float(heading_deg)
    chunks: list[NDArray[np.float64]] = [np.array([[x, y]])]
    for piece in parsed:
        theta0 = math.radians(heading)
        if isinstance(piece, LinePiece):
            x_end = x + piece.length_cm * math.cos(theta0)
            y_end = y + piece.length_cm * math.sin(theta0)
            chunks.append(np.array([[x_end, y_end]]))
        else:
            total = math.radians(piece.angle_deg)
            n_chords = max(
                1, math.ceil(abs(total) / _arc_step_rad(piece.radius_cm, max_sagitta_cm))
            )
            phi = total * np.arange(1, n_chords + 1) / n_chords
            # Chord from the arc start to the point after turning phi: length
            # 2R sin(|phi|/2), direction theta0 + phi/2 (closed form, no drift).
            chord = 2.0 * piece.radius_cm * np.sin(np.abs(phi) / 2.0)
            direction = theta0 + phi / 2.0
            pts = np.column_stack((x + chord * np.cos(direction), y + chord * np.sin(direction)))
            chunks.append(pts)
            heading += piece.angle_deg
            x_end, y_end = float(pts[-1, 0]), float(pts[-1, 1])
        x, y = x_end, y_end
    return np.vstack(chunks)
