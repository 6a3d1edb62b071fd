"""Vehicle models (§4.1, §4.3, Table 1): data files, static loads, modes and simulation.

>>> from roadviz.vehicle import default_vehicle
>>> v = default_vehicle()
>>> v.n_axles, round(float(v.axle_offsets_m[0] - v.axle_offsets_m[1]), 2)
(2, 1.4)
"""

from roadviz.vehicle.model import SHIPPED, Vehicle, default_vehicle, load_vehicle, vehicle_path
from roadviz.vehicle.modes import Mode
from roadviz.vehicle.simulate import Liftoff, Simulation, envelope, simulate, simulate_many

__all__ = [
    "SHIPPED",
    "Liftoff",
    "Mode",
    "Simulation",
    "Vehicle",
    "default_vehicle",
    "envelope",
    "load_vehicle",
    "simulate",
    "simulate_many",
    "vehicle_path",
]
