"""Quarter-vehicle / wheel longitudinal model that drives the DiscBrake7DOF FMU.

Standard library only (the FMU runs inside the host's Python; see the brake FMU).

Model (documented simplifications):

* One wheel carrying a quarter of the vehicle, straight level road, no drive
  torque. The tyre rolls without slip (rigid rolling: v = omega * r), so wheel
  and vehicle form one degree of freedom with the equivalent inertia
  J_eq = J_w + m r^2 about the axle::

      J_eq domega/dt = -(T_b + T_rr),   T_rr = f_r m g r   (while rolling)

  T_b is the brake FMU's ``brake_torque`` (linings on the disc, opposing the
  rotation); the disc turns with the wheel, so ``disc_speed`` = omega.
* Tyre force (road on tyre, along the direction of travel) from the vehicle's
  equation m dv/dt = F_x: F_x = m r domega/dt. The model does not let the wheel
  lock: ``adhesion_utilization`` = |F_x| / (mu_road m g) reports how much of the
  road adhesion is used; above 1 the rigid-rolling assumption is invalid and the
  FMU logs a warning (once).
* Once omega reaches 0 the vehicle stays at rest (no drive torque; the applied
  brake holds the wheel).
* Hydraulics: the line pressure follows the driver's pressure demand through a
  first-order lag, tau dp/dt = p_driver - p (tau = 0: no lag).

Inputs are held constant over a communication step (zero-order hold, as every
co-simulation master does) and the step is integrated exactly (the equations
are linear in time for a constant torque), so the model adds no integration
error of its own and its result does not depend on substeps.

The default mass is NOT a passenger-car quarter mass: the paper's clamp forces
are dynamometer-scale (720 N at 2 MPa with the brake FMU's A_piston), giving a
brake torque of about 50-70 N.m, some 1/15 of a real front brake at 2 MPa. With
m = 30 kg and J_w = 1 kg m^2 that torque stops the wheel from 50 km/h in about
3 s, the SAE J2521-like stop of the harness. Set ``mass`` to a real quarter mass
(about 400 kg) and the stop lasts about 40 s.
"""
from __future__ import annotations

import math

G = 9.80665

#: unit name -> (SI base-unit exponents, {display unit: factor}) with display = factor * value
UNITS = {
    "Pa": ({"kg": 1, "m": -1, "s": -2}, {"MPa": 1e-6, "bar": 1e-5}),
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": 60.0 / (2.0 * math.pi)}),
    "m": ({"m": 1}, {"mm": 1e3}),
    "m/s": ({"m": 1, "s": -1}, {"km/h": 3.6}),
    "m/s2": ({"m": 1, "s": -2}, {"g": 1.0 / G}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {"kN": 1e-3}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "kg": ({"kg": 1}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "s": ({"s": 1}, {"ms": 1e3}),
    "1": ({}, {}),
}

#: inputs: name -> (unit, displayUnit, start, description)
INPUTS = {
    "brake_torque": ("N.m", None, 0.0,
                     "T_b: brake torque on the disc opposing its rotation (the brake FMU's "
                     "brake_torque output)"),
    "driver_pressure": ("Pa", "MPa", 2.0e6,
                        "p_driver: brake line pressure demanded by the driver (default 2 MPa, the "
                        "SAE J2521-like stop)"),
}

#: real outputs: name -> (unit, displayUnit, description, depends on inputs)
OUTPUTS = {
    "disc_speed": ("rad/s", "rpm", "omega: wheel = disc angular speed (feed to the brake FMU's "
                                   "disc_speed)", ()),
    "brake_pressure": ("Pa", "MPa", "p: brake line pressure (feed to the brake FMU's "
                                    "brake_pressure); lags driver_pressure by tau_hydraulic",
                       ("driver_pressure",)),
    "vehicle_speed": ("m/s", "km/h", "v = omega r: vehicle speed (rigid rolling)", ()),
    "distance": ("m", None, "distance travelled since the start", ()),
    "deceleration": ("m/s2", "g", "-dv/dt averaged over the last communication step", ()),
    "tyre_force": ("N", "kN", "F_x = m dv/dt: road force on the tyre along the direction of "
                              "travel, averaged over the last communication step (negative "
                              "when braking)", ()),
    "adhesion_utilization": ("1", None, "|F_x| / (mu_road m g); above 1 the wheel would lock and "
                                        "the rigid-rolling model is invalid", ()),
}

#: integer outputs: name -> description
INTEGER_OUTPUTS = {"stopped": "1 once the vehicle has come to rest, else 0"}

#: parameters: name -> (unit, displayUnit, start, minimum, description)
PARAMETERS = {
    "mass": ("kg", None, 30.0, 0.0,
             "m: mass carried by the wheel. Default scaled to the brake model's "
             "dynamometer-scale torque (a 50 km/h stop at 2 MPa in about 3 s); a passenger-car "
             "quarter mass is about 400 kg"),
    "wheel_inertia": ("kg.m2", None, 1.0, 0.0, "J_w: wheel, disc and hub inertia about the axle"),
    "rolling_radius": ("m", "mm", 0.318, 0.0,
                       "r: tyre rolling radius (0.318 m: 25 rpm = 3 km/h as in the paper)"),
    "rolling_resistance": ("1", None, 0.01, 0.0, "f_r: rolling-resistance coefficient"),
    "mu_road": ("1", None, 1.0, 0.0, "mu_road: tyre-road adhesion coefficient (only checked)"),
    "v0": ("m/s", "km/h", 50.0 / 3.6, 0.0, "v0: vehicle speed at the start"),
    "tau_hydraulic": ("s", "ms", 0.01, 0.0,
                      "tau: time constant of the line-pressure response (0: no lag)"),
    "p_start": ("Pa", "MPa", 0.0, 0.0,
                "p(0): line pressure at the start (ignored when tau_hydraulic = 0)"),
}


class QuarterVehicleModel:
    """State and exact step of the quarter-vehicle model (see module docstring)."""

    def __init__(self, mass=30.0, wheel_inertia=1.0, rolling_radius=0.318,
                 rolling_resistance=0.01, mu_road=1.0, v0=50.0 / 3.6, tau_hydraulic=0.01,
                 p_start=0.0):
        values = dict(mass=mass, wheel_inertia=wheel_inertia, rolling_radius=rolling_radius,
                      rolling_resistance=rolling_resistance, mu_road=mu_road, v0=v0,
                      tau_hydraulic=tau_hydraulic, p_start=p_start)
        for name, value in values.items():
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f"parameter {name} must be finite, got {value!r}")
            if value < 0.0:
                raise ValueError(f"parameter {name} must be >= 0, got {value!r}")
            setattr(self, name, value)
        if self.rolling_radius <= 0.0:
            raise ValueError(f"parameter rolling_radius must be > 0, got {self.rolling_radius!r}")
        self.J_eq = self.wheel_inertia + self.mass * self.rolling_radius ** 2
        if self.J_eq <= 0.0:
            raise ValueError("wheel_inertia + mass * rolling_radius^2 must be > 0")
        self.reset()

    def reset(self, driver_pressure: float = 0.0):
        self.omega = self.v0 / self.rolling_radius
        self.distance = 0.0
        self.pressure = max(driver_pressure, 0.0) if self.tau_hydraulic == 0.0 else self.p_start
        self.deceleration = 0.0
        self.tyre_force = 0.0
        self.stopped = self.omega <= 0.0

    def line_pressure(self, driver_pressure: float) -> float:
        """Line pressure output: the lag state, or the demand itself when tau = 0."""
        return max(driver_pressure, 0.0) if self.tau_hydraulic == 0.0 else self.pressure

    def step(self, h: float, brake_torque: float, driver_pressure: float):
        """Advance by h [s] with the inputs held constant; exact for this model."""
        demand = max(driver_pressure, 0.0)
        if self.tau_hydraulic > 0.0:
            self.pressure = demand + (self.pressure - demand) * math.exp(-h / self.tau_hydraulic)
        else:
            self.pressure = demand
        omega0 = self.omega
        if self.stopped:
            self.deceleration = 0.0
            self.tyre_force = 0.0
            return
        r = self.rolling_radius
        torque = brake_torque + self.rolling_resistance * self.mass * G * r
        alpha = -torque / self.J_eq  # domega/dt
        omega1 = omega0 + alpha * h
        if omega1 <= 0.0 and alpha < 0.0:
            t_stop = -omega0 / alpha
            self.distance += 0.5 * omega0 * r * t_stop
            self.omega = 0.0
            self.stopped = True
        else:
            self.distance += 0.5 * (omega0 + omega1) * r * h
            self.omega = omega1
        dv = (self.omega - omega0) * r
        self.deceleration = -dv / h
        self.tyre_force = self.mass * dv / h

    def adhesion_utilization(self) -> float:
        limit = self.mu_road * self.mass * G
        return abs(self.tyre_force) / limit if limit > 0.0 else (math.inf if self.tyre_force else 0.0)
