"""The FMU's variable interface: names, units and descriptions, in one table.

The slave registers its variables from these tables and the build routine
(harness.building, behind build_fmu.py) writes the units, display units and
bounds into modelDescription.xml from them, so the two cannot drift apart. Names are an interface that users' scripts and CI depend on.
"""
from __future__ import annotations

from .physics import COORDINATES

#: unit name -> (SI base-unit exponents, {display unit: factor}) with display = factor * value
UNITS = {
    "Pa": ({"kg": 1, "m": -1, "s": -2}, {"MPa": 1e-6, "bar": 1e-5}),
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": 60.0 / (2.0 * 3.141592653589793)}),
    "m": ({"m": 1}, {"mm": 1e3, "um": 1e6}),
    "m/s": ({"m": 1, "s": -1}, {"mm/s": 1e3}),
    "m/s2": ({"m": 1, "s": -2}, {"g": 1.0 / 9.80665}),
    "N": ({"kg": 1, "m": 1, "s": -2}, {"kN": 1e-3}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "kg": ({"kg": 1}, {"g": 1e3}),
    "N/m": ({"kg": 1, "s": -2}, {"N/mm": 1e-3}),
    "N.s/m": ({"kg": 1, "s": -1}, {}),
    "m2": ({"m": 2}, {"mm2": 1e6, "cm2": 1e4}),
    "s": ({"s": 1}, {"ms": 1e3}),
    "1/s": ({"s": -1}, {}),
    "Hz": ({"s": -1}, {}),
    "1": ({}, {}),
}

#: inputs: name -> (unit, displayUnit, start, description)
INPUTS = {
    "brake_pressure": ("Pa", "MPa", 0.0,
                       "p: hydraulic brake line pressure; clamp force F = p * A_piston on each lining "
                       "(negative values count as 0, brake released)"),
    "disc_speed": ("rad/s", "rpm", 0.0,
                   "Omega: disc angular speed (paper v0 in rpm); negative is reverse rotation"),
}

_NAMES = {"y1": "inner lining, tangential y1", "y2": "outer lining, tangential y2",
          "yc": "caliper, tangential yc", "x1": "inner lining, normal x1",
          "x2": "outer lining, normal x2", "xc": "caliper, normal xc", "xd": "disc, normal xd"}

#: outputs: name -> (unit, displayUnit or None, description); order is the output order
OUTPUTS = {}
for _q in COORDINATES:
    OUTPUTS[f"a_{_q}"] = ("m/s2", None, f"{_q}'': acceleration of the {_NAMES[_q]} (eq. 1)")
for _q in COORDINATES:
    OUTPUTS[_q] = ("m", "mm", f"{_q}: displacement of the {_NAMES[_q]}")
for _q in COORDINATES:
    OUTPUTS[f"v_{_q}"] = ("m/s", None, f"{_q}': velocity of the {_NAMES[_q]}")
OUTPUTS.update({
    "Ff1": ("N", None, "Ff1: friction force of the disc on the inner lining along +y (eq. 7; "
                       "the sticking force while stuck)"),
    "Ff2": ("N", None, "Ff2: friction force of the disc on the outer lining along +y (eq. 7; "
                       "the sticking force while stuck)"),
    "mu1": ("1", None, "mu1 = |Ff1| / F: friction coefficient mobilized at the inner lining "
                       "(Stribeck mu at the slip speed when F = 0)"),
    "mu2": ("1", None, "mu2 = |Ff2| / F: friction coefficient mobilized at the outer lining"),
    "clamp_force": ("N", "kN", "F = max(p, 0) * A_piston: clamp force on each lining (paper's "
                               "'brake pressure' F in N)"),
    "brake_torque": ("N.m", None, "(Ff1 + Ff2) * R_E: torque of the linings on the disc, "
                                  "opposing its rotation"),
    "growth_rate": ("1/s", None, "largest real part of the eigenvalues of the linearization at "
                                 "the current inputs (> 0: the sliding equilibrium is unstable, "
                                 "squeal propensity); at zero disc speed with F > 0 the linings "
                                 "stick and it is that of the stuck system (caliper y with the "
                                 "linings held, and the x-motion): negative"),
    "unstable_frequency": ("Hz", None, "|Im| / (2 pi) of the unstable eigenvalue with the "
                                       "largest real part; 0 when n_unstable = 0 (no mode "
                                       "grows)"),
})

#: integer outputs: name -> description
INTEGER_OUTPUTS = {
    "stuck1": "1 while the inner lining sticks to the disc, else 0",
    "stuck2": "1 while the outer lining sticks to the disc, else 0",
    "n_unstable": "number of eigenvalues of the linearization at the current inputs with a positive "
                  "real part (0, 2, 4, 6; paper Table 3); 0 at zero disc speed with F > 0, where "
                  "the linings stick and there is no sliding equilibrium",
}

_PAR_DOC = {
    "m1": ("kg", "g", "m1: inner lining mass"), "m2": ("kg", "g", "m2: outer lining mass"),
    "mc": ("kg", None, "mc: caliper mass"), "md": ("kg", None, "md: disc mass"),
    "k1": ("N/m", "N/mm", "k1 = k1dx = k2dx: lining-disc contact stiffness, x"),
    "k2": ("N/m", "N/mm", "k2 = k1cy = k2cy: lining-caliper stiffness, y"),
    "k3": ("N/m", "N/mm", "k3 = k1cx = k2cx: lining-caliper stiffness, x"),
    "k4": ("N/m", "N/mm", "k4: disc support stiffness, x"),
    "k5": ("N/m", "N/mm", "k5: caliper support stiffness, x"),
    "k6": ("N/m", "N/mm", "k6: caliper support stiffness, y"),
    "c1": ("N.s/m", None, "c1: lining-disc damping, x"), "c2": ("N.s/m", None, "c2: lining-caliper damping, y"),
    "c3": ("N.s/m", None, "c3: lining-caliper damping, x"), "c4": ("N.s/m", None, "c4: disc support damping, x"),
    "c5": ("N.s/m", None, "c5: caliper support damping, x"), "c6": ("N.s/m", None, "c6: caliper support damping, y"),
    "mu_c": ("1", None, "mu_c: Coulomb friction level of the Stribeck curve (fit 0.27090 +- 0.00278)"),
    "delta_mu": ("1", None, "Delta mu = mu_s - mu_c: static minus Coulomb friction (fit 0.14479 +- 0.00230)"),
    "omega_s": ("rad/s", "rpm", "v_s: Stribeck speed as disc speed (fit 257.75876 +- 10.03653 rpm)"),
    "delta": ("1", None, "delta: Stribeck exponent (paper: 1)"),
    "R_E": ("m", "mm", "R_E: effective friction radius (0.118 m reproduces 68 of 72 Table 3 cells)"),
    "A_piston": ("m2", "cm2", "A_piston: effective piston area, F = p * A_piston"),
}

#: model parameters: name -> (unit, displayUnit, description); defaults come from physics.Parameters
PARAMETERS = dict(_PAR_DOC)

#: numerical settings and options: name -> (type, unit, start, description)
SETTINGS = {
    "max_step": ("Real", "s", 1e-4,
                 "Longest internal RK4 substep of the tangential (friction) motion; communication "
                 "steps are split into equal substeps no longer than this. Stick/slip switches are "
                 "located as events inside substeps. 1e-4 s keeps the limit-cycle RMS within 0.1 %."),
    "start_at_equilibrium": ("Boolean", None, False,
                             "false: start at rest, unloaded (the paper's Figures 4-9); true: start at "
                             "the sliding equilibrium of eq. 9 for the inputs at initialization"),
}
