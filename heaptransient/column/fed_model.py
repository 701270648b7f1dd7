"""Former home of the fed column; it is :class:`heaptransient.column.model.FedColumnPDE` now (names kept for importers)."""

from heaptransient.column.effects.stress import stress_pressure_derivative
from heaptransient.column.model import FedColumnPDE
from heaptransient.column.surface import HeapGeometry, InclineGeometry

__all__ = ["FedColumnPDE", "HeapGeometry", "InclineGeometry", "stress_pressure_derivative"]
