"""Wave-induced strain paths of campaign 1 (thesis ch. 4): path keys, unit shapes, phases,
and the equal-eps*_eqv amplitude rule (Eq. 4.18).

A path is four amplitudes (fractions) {eps, gxy, gyz, gzx} and their phases: eps is the
pure-shear strain (eps_z = -eps_x, compression-positive), gxy, gyz, gzx the shear strains
(docs/CONVENTIONS.md). Love: AR = max gamma_yz / max gamma_xy, the smaller of the two takes
the cosine (gamma_yz at AR = 1); Rayleigh: RSN = max gamma_zx / max eps_z, gamma_zx takes the
cosine (a quarter period after eps); SH: one shear strain. The rule scales every path so that
its eps*_eqv increment per steady cycle equals SH's at gamma_sh.

The verification suite derives the same numbers independently (verify/wavepaths.py: its own
path definition, numerical and closed-form integrals) and checks these.
"""
from __future__ import annotations

import math
import re

import numpy as np

PATH_KEYS = ("SHH", "SHV", "Love_AR0.25", "Love_AR1", "Love_AR4", "Rayleigh_RSN0",
             "Rayleigh_RSN0.25", "Rayleigh_RSN1", "Rayleigh_RSN4")
COMPONENTS = ("ex", "ey", "ez", "gxy", "gyz", "gzx")
N_SAMPLES = 20000          # intervals per cycle of the amplitude rule's sum (rel. error ~1e-9)


def canonical_path(name):
    """'SHH', 'shv', 'Love_AR1', 'love-ar0.25', 'Rayleigh_RSN4' -> canonical key. Raises
    ValueError for an unknown name (or a non-numeric AR/RSN)."""
    s = str(name).strip()
    u = s.upper()
    if u in ("SHH", "SHV"):
        return u
    m = re.fullmatch(r"(LOVE|RAYLEIGH)[ _\-]?(AR|RSN)\s*=?\s*([-+]?[0-9.]+(?:E[-+]?[0-9]+)?)", u)
    if m and (m.group(1), m.group(2)) in (("LOVE", "AR"), ("RAYLEIGH", "RSN")):
        try:
            v = float(m.group(3))
        except ValueError:
            v = float("nan")
        if math.isfinite(v):
            return f"{'Love_AR' if m.group(1) == 'LOVE' else 'Rayleigh_RSN'}{v:g}"
    raise ValueError(f"unknown path name {name!r}: allowed are {', '.join(PATH_KEYS)} "
                     f"(or Love_AR<x>, Rayleigh_RSN<x> with a number x)")


def path_family(key):
    return "rayleigh" if key.startswith("Rayleigh") else ("love" if key.startswith("Love") else "sh")


def path_shape(key):
    """Unit shape of a canonical path key (to be scaled): Love AR = max gamma_yz / max gamma_xy;
    Rayleigh RSN = max gamma_zx / max eps_z."""
    z = {"eps": 0.0, "gxy": 0.0, "gyz": 0.0, "gzx": 0.0}
    if key == "SHH":
        z["gxy"] = 1.0
    elif key == "SHV":
        z["gyz"] = 1.0
    elif key.startswith("Love_AR"):
        z["gxy"], z["gyz"] = 1.0, float(key[len("Love_AR"):])
    elif key.startswith("Rayleigh_RSN"):
        z["eps"], z["gzx"] = 1.0, float(key[len("Rayleigh_RSN"):])
    else:
        raise ValueError(f"path key must be one of {', '.join(PATH_KEYS)} (or Love_AR<x>, Rayleigh_RSN<x>), "
                         f"got {key!r}")
    return z


def path_phases(amp):
    """Phases (rad) of the components that lead by a quarter period (take the cosine):
    Rayleigh gamma_zx; Love the smaller of gamma_xy, gamma_yz (gamma_yz at equality)."""
    ph = {}
    e, gxy, gyz, gzx = amp["eps"], amp["gxy"], amp["gyz"], amp["gzx"]
    if e != 0.0 and gzx != 0.0:
        ph["gzx"] = math.pi / 2
    if gxy != 0.0 and gyz != 0.0:
        if gyz <= gxy:
            ph["gyz"] = math.pi / 2
        else:
            ph["gxy"] = math.pi / 2
    return ph


def path_series(amp, n_samples=N_SAMPLES):
    """One steady cycle (omega t from 0 to 2 pi, n_samples intervals) of the path: each
    component A sin(omega t), or A cos(omega t) where path_phases gives it a quarter period."""
    n = int(n_samples)
    if n < 8:
        raise ValueError(f"n_samples must be >= 8, got {n_samples!r}")
    th = np.linspace(0.0, 2.0 * math.pi, n + 1)
    s, c = np.sin(th), np.cos(th)
    ph = path_phases(amp)
    wave = {name: (c if name in ph else s) for name in ("gxy", "gyz", "gzx")}
    e = float(amp["eps"])
    return {"ex": -e * s, "ey": np.zeros_like(th), "ez": e * s,
            "gxy": float(amp["gxy"]) * wave["gxy"], "gyz": float(amp["gyz"]) * wave["gyz"],
            "gzx": float(amp["gzx"]) * wave["gzx"]}


def eqv_increment(series):
    """Eq. 4.18 summed over consecutive samples: sum of sqrt((2/9)[(dex-dey)^2 + (dey-dez)^2 +
    (dez-dex)^2] + (1/3)(dgxy^2 + dgyz^2 + dgzx^2))."""
    d = {c: np.diff(np.asarray(series[c], dtype=float)) for c in COMPONENTS}
    q = (2.0 / 9.0) * ((d["ex"] - d["ey"]) ** 2 + (d["ey"] - d["ez"]) ** 2 + (d["ez"] - d["ex"]) ** 2) \
        + (1.0 / 3.0) * (d["gxy"] ** 2 + d["gyz"] ** 2 + d["gzx"] ** 2)
    return float(np.sum(np.sqrt(q)))


def equal_strain_amplitudes(gamma_sh=0.01, n_samples=N_SAMPLES, keys=PATH_KEYS):
    """{key: {eps, gxy, gyz, gzx}} (fractions): each path's unit shape scaled so that its
    per-cycle eps*_eqv increment equals SH's at gamma_sh. The increment is homogeneous of
    degree 1 in the amplitudes, so one sum per shape gives the exact scale factor."""
    g = float(gamma_sh)
    if not math.isfinite(g) or g <= 0:
        raise ValueError(f"gamma_sh (SH reference shear strain amplitude) must be a finite number > 0, "
                         f"got {gamma_sh!r}")
    ref = eqv_increment(path_series({"eps": 0.0, "gxy": g, "gyz": 0.0, "gzx": 0.0}, n_samples))
    out = {}
    for k in keys:
        shape = path_shape(k)
        s = ref / eqv_increment(path_series(shape, n_samples))
        out[k] = {c: s * v for c, v in shape.items()}
    return out
