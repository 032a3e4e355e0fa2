"""The exported LAMMPS run's layout, shared by the deck writer (studies.interop.lammps_path) and
its reader (studies.interop.lammps_readback): the file names, the axis map and the path's
velocity gradient."""
from __future__ import annotations

import math

import numpy as np

PERM = (1, 0, 2)          # LAMMPS axis k holds engine axis PERM[k] (a swap: det -1)
DECK = "in.path"
DATA = "specimen.data"
MANIFEST = "export.json"
CONTACTS = "contacts.dump"
CONTACTS_FINAL = "contacts_final.dump"
THERMO = ("step", "time", "c_stress[1]", "c_stress[2]", "c_stress[3]", "c_stress[4]", "c_stress[5]",
          "c_stress[6]", "lx", "ly", "lz", "xy", "xz", "yz", "f_acc[1]", "f_acc[2]", "v_Wr", "v_er", "c_ncont")


def velocity_gradient(amp, phases, f, ramp_cycles, t, ramp_rate=None):
    """L = dF/dt F^-1 (engine axes, 1/s) of the path at time t. ramp_rate overrides dr/dt (the
    two sides of the ramp's end)."""
    w = 2.0 * math.pi * f
    c = t * f
    r = 1.0 if ramp_cycles <= 0 else min(c / ramp_cycles, 1.0)
    rd = (0.0 if ramp_cycles <= 0 or c >= ramp_cycles else f / ramp_cycles) if ramp_rate is None else ramp_rate

    def comp(name, key):
        A, ph = float(amp[name]), float(phases.get(key, 0.0))
        return A * r * math.sin(w * t + ph), A * (rd * math.sin(w * t + ph) + r * w * math.cos(w * t + ph))
    a, ad = comp("eps", "pure_shear")
    G, Gd = comp("gxy", "gxy")
    Y, Yd = comp("gyz", "gyz")
    C, Cd = comp("gzx", "gzx")
    eA, eB = math.exp(a), math.exp(-a)
    L = np.zeros((3, 3))
    L[0, 0], L[2, 2] = ad, -ad
    L[0, 2] = eA * (Cd - ad * C)
    L[1, 0] = Gd * eB
    L[1, 2] = eA * Yd - Gd * C
    return L
