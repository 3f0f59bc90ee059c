"""Plants: the true system (1) and the designer's approximate model (3)."""

from nacgen.plant.model import ApproximateModel, Plant, Signal, relative_degree

__all__ = ["ApproximateModel", "Plant", "Signal", "relative_degree"]
