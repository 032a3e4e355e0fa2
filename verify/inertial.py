"""Inertial number (thesis Eq. 3.32 and 3.33) and the quasi-static rate limit.

    Eq. 3.32:  I = γ̇ · d · sqrt(ρ/p')
    Eq. 3.33:  I = |γ̇| · sqrt(m/(p'·d)),   m = ρ π d³/6 (sphere)

Substituting m: sqrt(m/(p d)) = d sqrt(ρ/p) · sqrt(π/6), so I_3.33 = sqrt(π/6) · I_3.32
(≈ 0.7236 I_3.32).  The two forms are *not* numerically equal for spheres; Eq. 3.32
is the default here (it is the stricter one: a rate that passes Eq. 3.32 passes 3.33).

Limits: I < 1e-3 is the usual quasi-static criterion; the thesis also cites I < 2.5e-3 at
phase transformation.  I grows as 1/sqrt(p'), so a rate that is quasi-static at the start
of an undrained test stops being so as p' falls towards liquefaction.
"""
from __future__ import annotations

import math

import numpy as np

I_LIMIT_PT = 2.5e-3          # thesis, at phase transformation
I_LIMIT_QUASISTATIC = 1e-3   # common quasi-static criterion
SQRT_PI_OVER_6 = math.sqrt(math.pi / 6.0)


def _pos(name, value, allow_zero=False):
    v = float(value)
    bad = (not math.isfinite(v)) or (v < 0.0 if allow_zero else v <= 0.0)
    if bad:
        cond = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {cond}, got {value!r}")
    return v


def _inertial_inputs(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa):
    g = abs(float(strain_rate_per_s))
    if not math.isfinite(g):
        raise ValueError(f"strain_rate_per_s must be finite, got {strain_rate_per_s!r}")
    return g, _pos("d_m", d_m), _pos("rho_kg_per_m3", rho_kg_per_m3), _pos("p_Pa", p_Pa)


def inertial_number_eq332(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa):
    """Eq. 3.32: I = |γ̇| d sqrt(ρ/p')."""
    g, d, rho, p = _inertial_inputs(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa)
    return g * d * math.sqrt(rho / p)


def inertial_number_eq333(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa):
    """Eq. 3.33: I = |γ̇| sqrt(m/(p' d)) with the sphere mass m = ρπd³/6."""
    g, d, rho, p = _inertial_inputs(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa)
    m = rho * math.pi * d**3 / 6.0
    return g * math.sqrt(m / (p * d))


def _form_fn(form):
    if form in ("3.32", 3.32):
        return inertial_number_eq332, 1.0
    if form in ("3.33", 3.33):
        return inertial_number_eq333, SQRT_PI_OVER_6
    raise ValueError(f"form must be '3.32' or '3.33', got {form!r}")


def max_strain_rate_per_s(d_m, rho_kg_per_m3, p_Pa, limit=I_LIMIT_PT, form="3.32"):
    """Largest |γ̇| with I <= limit at mean effective stress p_Pa."""
    _, factor = _form_fn(form)
    lim = _pos("limit", limit)
    d = _pos("d_m", d_m)
    rho = _pos("rho_kg_per_m3", rho_kg_per_m3)
    p = _pos("p_Pa", p_Pa)
    return lim / (factor * d * math.sqrt(rho / p))


def min_pressure_Pa(strain_rate_per_s, d_m, rho_kg_per_m3, limit=I_LIMIT_PT, form="3.32"):
    """Smallest p' at which a rate is still below the limit: p = ρ (factor γ̇ d / I)²."""
    _, factor = _form_fn(form)
    lim = _pos("limit", limit)
    g = _pos("strain_rate_per_s (absolute value)", abs(float(strain_rate_per_s)),
             allow_zero=True)
    return _pos("rho_kg_per_m3", rho_kg_per_m3) * (factor * g * _pos("d_m", d_m) / lim) ** 2


def peak_rate_cyclic_per_s(amplitude, frequency_Hz):
    """Peak |γ̇| of γ = A sin(2πft): 2π f A (A as a fraction, not %)."""
    return 2.0 * math.pi * _pos("frequency_Hz", frequency_Hz) * _pos("amplitude", amplitude)


def check_rate(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa, limit=I_LIMIT_PT, form="3.32"):
    """Returns (ok, I, message).  ok is I <= limit."""
    fn, _ = _form_fn(form)
    I = fn(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa)
    lim = _pos("limit", limit)
    gmax = max_strain_rate_per_s(d_m, rho_kg_per_m3, p_Pa, lim, form)
    ok = I <= lim
    msg = (f"I = {I:.3e} (Eq. {form}) for strain rate {abs(float(strain_rate_per_s)):.4g} 1/s, "
           f"d = {d_m:.4g} m, rho = {rho_kg_per_m3:.4g} kg/m3, p' = {p_Pa:.4g} Pa: "
           f"{'within' if ok else 'OVER'} the limit {lim:.3g} "
           f"(max strain rate {gmax:.4g} 1/s at this p')")
    return ok, I, msg


def require_quasistatic(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa, limit=I_LIMIT_PT,
                        form="3.32"):
    """Raise ValueError (with the numbers) if the rate is over the inertial-number limit;
    otherwise return I."""
    ok, I, msg = check_rate(strain_rate_per_s, d_m, rho_kg_per_m3, p_Pa, limit, form)
    if not ok:
        raise ValueError("strain_rate_per_s not quasi-static: " + msg)
    return I


# Campaign parameters (spec/campaigns.md)
C1 = dict(d_m=0.4e-3, rho=2667.0)
C2 = dict(d_m=1.8e-3, rho=2650.0)


def summary():
    p0 = 100e3
    out = {
        "ratio_eq333_over_eq332": SQRT_PI_OVER_6,
        "campaign2_max_strain_rate_per_s": max_strain_rate_per_s(C2["d_m"], C2["rho"], p0,
                                                                 I_LIMIT_PT),
        "campaign2_max_strain_rate_I1e-3_per_s": max_strain_rate_per_s(
            C2["d_m"], C2["rho"], p0, I_LIMIT_QUASISTATIC),
        "campaign1_max_strain_rate_per_s": max_strain_rate_per_s(C1["d_m"], C1["rho"], p0,
                                                                 I_LIMIT_PT),
        "campaign1_max_strain_rate_I1e-3_per_s": max_strain_rate_per_s(
            C1["d_m"], C1["rho"], p0, I_LIMIT_QUASISTATIC),
        "p_Pa": p0,
    }
    # Campaign 1: SH 1 % at 5 Hz.
    g1 = peak_rate_cyclic_per_s(0.01, 5.0)
    out["campaign1_SH_peak_rate_per_s"] = g1
    out["campaign1_SH_I_at_100kPa"] = inertial_number_eq332(g1, C1["d_m"], C1["rho"], p0)
    out["campaign1_SH_p_min_Pa_for_I2.5e-3"] = min_pressure_Pa(g1, C1["d_m"], C1["rho"])
    # Campaign 2: monotonic 0.1/s and cyclic amplitudes at 2, 5, 10, 50 Hz, at p' = 100 kPa.
    out["campaign2_monotonic_I_at_100kPa"] = inertial_number_eq332(0.1, C2["d_m"], C2["rho"], p0)
    rows = []
    for f in (2.0, 5.0, 10.0, 50.0):
        for a in (0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1.0):
            g = peak_rate_cyclic_per_s(a, f)
            I = inertial_number_eq332(g, C2["d_m"], C2["rho"], p0)
            rows.append({"frequency_Hz": f, "amplitude": a, "peak_rate_per_s": g,
                         "I_at_100kPa": I, "ok_2.5e-3": I <= I_LIMIT_PT,
                         "p_min_Pa": min_pressure_Pa(g, C2["d_m"], C2["rho"])})
    out["campaign2_cyclic"] = rows
    return out


# --------------------------------------------------------------------------------------
# Registered check
# --------------------------------------------------------------------------------------
from .registry import assertion, register  # noqa: E402


@register("inertial", part="theory", description="inertial number and rate limits")
def check_theory(quick=False):
    s = summary()
    r = inertial_number_eq333(1.0, 1.8e-3, 2650, 1e5) / inertial_number_eq332(1.0, 1.8e-3, 2650, 1e5)
    g = s["campaign2_max_strain_rate_per_s"]
    used_I, used_rate, used_limits = studies_inertial_check()
    asserts = [
        assertion("I(Eq. 3.33)/I(Eq. 3.32) - sqrt(π/6)", r - SQRT_PI_OVER_6, 1e-14),
        assertion("campaign I, Eq. 3.32 and 3.33 (studies.physics.inertial) vs this derivation (max rel.)", used_I, 1e-14),
        assertion("campaign max strain rates (studies.physics.inertial) vs this derivation (max rel.)", used_rate, 1e-14),
        assertion("campaign limits (studies.physics.inertial) - (1e-3, 2.5e-3) (max abs.)", used_limits, 0.0),
        assertion("I at the campaign-2 max rate - 2.5e-3",
                  inertial_number_eq332(g, C2["d_m"], C2["rho"], 1e5) - I_LIMIT_PT, 1e-15),
    ]
    rows = [x for x in s["campaign2_cyclic"] if x["frequency_Hz"] in (2.0, 5.0, 10.0, 50.0)
            and x["amplitude"] in (0.01, 0.1, 0.5, 1.0)]
    tab = "\n".join(f"| {x['frequency_Hz']:g} | {100 * x['amplitude']:g} % | "
                    f"{x['peak_rate_per_s']:.3g} | {x['I_at_100kPa']:.2e} | "
                    f"{'yes' if x['ok_2.5e-3'] else '**no**'} | {x['p_min_Pa'] / 1e3:.3g} |"
                    for x in rows)
    md = f"""**What is checked.** A DEM element test is quasi-static only while the inertial
number I = γ̇·d·√(ρ/p') (Eq. 3.32) stays small: I < 1e-3 usually, I < 2.5e-3 as the thesis
cites at phase transformation. The thesis also writes I = |γ̇|·√(m/(p·d)) (Eq. 3.33); for
spheres (m = ρπd³/6) that is √(π/6) = {SQRT_PI_OVER_6:.4f} times Eq. 3.32, so the two forms
are not interchangeable; Eq. 3.32 (the stricter) is used here. Because I ∝ 1/√p', a rate
that is quasi-static at p' = 100 kPa is not as p' falls towards liquefaction.

Key figure, campaign 2 (d = 1.8 mm, ρ = 2650 kg/m³) at p' = 100 kPa: max strain rate
**{g:.4g} 1/s** for I = 2.5e-3 ({s['campaign2_max_strain_rate_I1e-3_per_s']:.4g} 1/s for
I = 1e-3). Campaign 1 (d = 0.4 mm): {s['campaign1_max_strain_rate_per_s']:.4g} 1/s
(I = 2.5e-3). Campaign 1 SH at 1 %, 5 Hz: peak rate {s['campaign1_SH_peak_rate_per_s']:.4g} 1/s,
I = {s['campaign1_SH_I_at_100kPa']:.2e} at 100 kPa, reaching 2.5e-3 only below
p' = {s['campaign1_SH_p_min_Pa_for_I2.5e-3']:.3g} Pa. Campaign 2 monotonic (0.1 1/s):
I = {s['campaign2_monotonic_I_at_100kPa']:.2e}.

Campaign 2 cyclic, peak rate 2πfγ_a, at p' = 100 kPa (last column: the p' below which
I > 2.5e-3):

| f [Hz] | γ_a | peak γ̇ [1/s] | I at 100 kPa | I ≤ 2.5e-3? | p'_min [kPa] |
|---|---|---|---|---|---|
{tab}
"""
    return {"figures": s, "markdown": md, "assertions": asserts,
            "plots": {"I_vs_p": _plot}}


def studies_inertial_check():
    """The inertial numbers and rate limits the studies run on (studies.physics.inertial, the code
    under test) against this module's formulas: (max rel. deviation of I, max rel. deviation
    of the max strain rate, max abs. deviation of the two limits from 1e-3 and 2.5e-3)."""
    from studies.physics import inertial as used

    cases = [(15.08, C1["d_m"], C1["rho"], 1e5), (0.1, C2["d_m"], C2["rho"], 1e5), (3.7, 1e-3, 2000.0, 250.0)]
    dev_I = dev_rate = 0.0
    for g, d, rho, p in cases:
        for form, mine in (("3.32", inertial_number_eq332), ("3.33", inertial_number_eq333)):
            dev_I = max(dev_I, abs(used.inertial_number(g, d, rho, p, form) / mine(g, d, rho, p) - 1.0))
            for lim in (I_LIMIT_QUASISTATIC, I_LIMIT_PT):
                ours = lim / ((SQRT_PI_OVER_6 if form == "3.33" else 1.0) * d * math.sqrt(rho / p))
                dev_rate = max(dev_rate, abs(used.max_strain_rate_per_s(d, rho, p, lim, form) / ours - 1.0))
    dev_lim = max(abs(used.I_LIMIT_QUASISTATIC - 1e-3), abs(used.I_LIMIT_PT - 2.5e-3))
    return dev_I, dev_rate, dev_lim


def _plot():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.0))
    ax = fig.add_subplot(111)
    p = np.logspace(-1, 5.3, 200)
    for f, a in ((2.0, 0.01), (2.0, 0.1), (2.0, 1.0), (5.0, 0.001), (50.0, 1.0)):
        g = peak_rate_cyclic_per_s(a, f)
        ax.loglog(p / 1e3, [inertial_number_eq332(g, C2["d_m"], C2["rho"], x) for x in p],
                  label=f"campaign 2, {100 * a:g} % at {f:g} Hz")
    g1 = peak_rate_cyclic_per_s(0.01, 5.0)
    ax.loglog(p / 1e3, [inertial_number_eq332(g1, C1["d_m"], C1["rho"], x) for x in p], "k--",
              label="campaign 1, SH 1 % at 5 Hz")
    ax.axhline(I_LIMIT_PT, color="r", lw=0.8)
    ax.axhline(I_LIMIT_QUASISTATIC, color="r", lw=0.8, ls=":")
    ax.set_xlabel("p' [kPa]")
    ax.set_ylabel("I (Eq. 3.32) at the peak strain rate")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return fig
