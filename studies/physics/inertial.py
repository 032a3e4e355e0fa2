"""Inertial number (thesis Eq. 3.32 and 3.33) and the quasi-static rate limits the studies
run under.

    Eq. 3.32:  I = |gamma_dot| d sqrt(rho / p')
    Eq. 3.33:  I = |gamma_dot| sqrt(m / (p' d)),  m = rho pi d^3 / 6, i.e. sqrt(pi/6) x Eq. 3.32

Eq. 3.32 is the one used (the stricter: a rate that passes it passes Eq. 3.33). I grows as
1/sqrt(p'), so a rate that is quasi-static at the start of an undrained test stops being so
as p' falls. verify/inertial.py checks these numbers by its own derivation.
"""
from __future__ import annotations

import math

I_LIMIT_QUASISTATIC = 1e-3   # the usual quasi-static criterion (campaign rates are chosen below it)
I_LIMIT_PT = 2.5e-3          # the thesis's limit at phase transformation
FORMS = {"3.32": 1.0, "3.33": math.sqrt(math.pi / 6.0)}   # I = factor * |rate| d sqrt(rho / p')


def _positive(name, value, unit):
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0 {unit}, got {value!r}")
    return v


def _factor(form):
    if str(form) not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)} (thesis equation), got {form!r}")
    return FORMS[str(form)]


def inertial_number(strain_rate_per_s, diameter_m, density_kg_m3, p_Pa, form="3.32"):
    """I of a strain rate (1/s, its absolute value) at mean effective stress p_Pa."""
    g = abs(float(strain_rate_per_s))
    if not math.isfinite(g):
        raise ValueError(f"strain_rate_per_s must be finite, got {strain_rate_per_s!r}")
    d = _positive("diameter_m", diameter_m, "m")
    rho = _positive("density_kg_m3", density_kg_m3, "kg/m3")
    p = _positive("p_Pa", p_Pa, "Pa")
    if str(form) == "3.32":
        return g * d * math.sqrt(rho / p)
    return _factor(form) * g * d * math.sqrt(rho / p)


def max_strain_rate_per_s(diameter_m, density_kg_m3, p_Pa, limit=I_LIMIT_QUASISTATIC, form="3.32"):
    """Largest |gamma_dot| (1/s) with I <= limit at p_Pa."""
    factor = _factor(form)
    lim = _positive("limit", limit, "(inertial number)")
    d = _positive("diameter_m", diameter_m, "m")
    rho = _positive("density_kg_m3", density_kg_m3, "kg/m3")
    p = _positive("p_Pa", p_Pa, "Pa")
    return lim / (factor * d * math.sqrt(rho / p))
