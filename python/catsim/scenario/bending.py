"""Bending-direction patterns, for the scenario room: the rule lives in :mod:`catsim.bending`."""

from catsim.bending import BENDING_PATTERNS, CUSTOM_PATTERN, pattern_directions

__all__ = ["BENDING_PATTERNS", "CUSTOM_PATTERN", "pattern_directions"]
