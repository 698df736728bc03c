"""Vehicles: the common ``VehicleState``, the JSBSim adapter, prescribed motion, pilots, and
the adapters that turn a scenario's vehicle table into a vehicle the simulator steps
(:mod:`dualdome.vehicle.adapters`)."""

from .state import VehicleState

__all__ = ["VehicleState"]
