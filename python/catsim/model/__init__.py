"""The catheter and centerline geometry API (scenario units) over the C++ core,
and the step models that evaluate tracking steps in those units (2D and 3D)."""

from catsim.model.catheter import Catheter, bending_directions
from catsim.model.centerline import Centerline
from catsim.model.step_model import StepModel, StepModel3, needs_3d

__all__ = ["Catheter", "Centerline", "StepModel", "StepModel3", "bending_directions", "needs_3d"]
