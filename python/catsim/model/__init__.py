"""The catheter and centerline geometry API (scenario units) over the C++ core,
and the step model that evaluates tracking steps in those units."""

from catsim.model.catheter import Catheter
from catsim.model.centerline import Centerline
from catsim.model.step_model import StepModel

__all__ = ["Catheter", "Centerline", "StepModel"]
