"""The catheter and centerline geometry API (scenario units) over the C++ core."""

from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline

__all__ = ["Catheter", "Centerline"]
