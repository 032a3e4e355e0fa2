"""Campaign 1's strain paths on the engine: amplitudes by the equal-eps*_eqv rule
(studies.physics.wavepaths), the inertial-number limit on the loading frequency (studies.physics.inertial,
Eq. 3.32 at p' = 100 kPa), and the engine controller that prescribes
F(t) = [[exp(a), 0, g_zx], [g_xy, 1, g_yz], [0, 0, exp(-a)]] relative to the consolidated cell
(a = eps_z = -eps_x, compression-positive log strain; the g's displacement-gradient shears)."""
from __future__ import annotations

import math

import numpy as np

import engine_ext as ee

from studies.core.parameters import campaign
from studies.physics import inertial, wavepaths
from studies.physics.wavepaths import PATH_KEYS, canonical_path, path_phases  # noqa: F401  (PATH_KEYS: the path API)

C = campaign(1)                 # particles, law and the consolidation stress p'0 = C.target_Pa
GAMMA_SH = 0.01                 # SH maximum shear strain (fraction): sets every path's amplitudes
RAMP_CYCLES = 10.0              # amplitudes ramp linearly over this many cycles
LIQUEFACTION_P_PA = 1.0         # initial liquefaction: p' < 1e-3 kPa
I_LIMIT = inertial.I_LIMIT_QUASISTATIC   # 1e-3 (Eq. 3.32) at p' = 100 kPa
REFERENCE_FREQUENCY_HZ = 5.0    # the thesis's loading frequency


def path_amplitudes(key, gamma_sh=GAMMA_SH):
    """Amplitudes {eps, gxy, gyz, gzx} (fractions) from the equal-eps*_eqv rule
    (studies.physics.wavepaths). Refuses a non-positive gamma_sh and a negative or non-finite amplitude."""
    key = canonical_path(key)
    shape = wavepaths.path_shape(key)
    for c, v in shape.items():
        if v < 0:
            raise ValueError(f"path {key}: negative amplitude {c} = {v:g} (shape from "
                             f"{'AR' if 'AR' in key else 'RSN'} = {v:g}); amplitudes must be >= 0")
    amp = wavepaths.equal_strain_amplitudes(gamma_sh, wavepaths.N_SAMPLES, keys=(key,))[key]
    for c, v in amp.items():
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"path {key}: amplitude {c} = {v!r} is negative or not finite")
    return amp


def unit_max_shear_rate(amp, n=7200):
    """max over one steady cycle of (D1 - D3) / omega, D the strain-rate tensor of the path
    (for SH this is the shear amplitude itself: the max shear strain rate is omega*gamma)."""
    th = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ph = path_phases(amp)
    D = np.zeros((n, 3, 3))
    # d/d(omega t) of A sin(theta + phi) = A cos(theta + phi)
    a = amp["eps"] * np.cos(th + ph.get("pure_shear", 0.0))
    D[:, 0, 0], D[:, 2, 2] = a, -a                   # F00 = exp(a), F22 = exp(-a)
    for name, (i, j) in (("gxy", (1, 0)), ("gyz", (1, 2)), ("gzx", (0, 2))):
        r = amp[name] * np.cos(th + ph.get(name, 0.0))
        D[:, i, j] += r / 2
        D[:, j, i] += r / 2
    w = np.linalg.eigvalsh(D)
    return float(np.max(w[:, -1] - w[:, 0]))


def inertial_for(amp, frequency_hz, p_Pa=C.target_Pa):
    """(peak shear strain rate 1/s, I by Eq. 3.32) at full amplitude and p'."""
    rate = 2.0 * math.pi * float(frequency_hz) * unit_max_shear_rate(amp)
    return rate, inertial.inertial_number(rate, C.diameter_m, C.density_kg_m3, p_Pa)


def max_frequency_hz(amp, limit=I_LIMIT, p_Pa=C.target_Pa):
    gmax = inertial.max_strain_rate_per_s(C.diameter_m, C.density_kg_m3, p_Pa, limit, "3.32")
    return gmax / (2.0 * math.pi * unit_max_shear_rate(amp))


def quick_frequency(extra_keys=(), gamma_sh=GAMMA_SH):
    """One frequency for the whole quick campaign: the largest multiple of 10 Hz at which
    every one of the nine paths (and any extra path asked for) keeps I < 1e-3 (Eq. 3.32)
    at its peak shear strain rate at p' = 100 kPa. Returns (f, info)."""
    keys = list(PATH_KEYS) + [k for k in extra_keys if k not in PATH_KEYS]
    fmax = {k: max_frequency_hz(path_amplitudes(k, gamma_sh)) for k in keys}
    lim_key = min(fmax, key=fmax.get)
    f = math.floor(fmax[lim_key] / 10.0) * 10.0
    if f <= 0:
        f = fmax[lim_key] * 0.99
    rate, I = inertial_for(path_amplitudes(lim_key, gamma_sh), f)
    info = dict(rule="largest multiple of 10 Hz with I < 1e-3 (Eq. 3.32) at p' = 100 kPa for the "
                     "peak shear strain rate (D1 - D3) of every campaign path",
                limiting_path=lim_key, f_max_hz=fmax[lim_key], frequency_hz=f,
                peak_shear_rate_per_s=rate, I_at_100kPa=I, scale_vs_thesis=f / REFERENCE_FREQUENCY_HZ,
                f_max_by_path_hz=fmax)
    return f, info


def check_options(key, amp, frequency_hz):
    """Refuses (ValueError with the numbers) a rate over the inertial limit."""
    f = float(frequency_hz)
    if not math.isfinite(f) or f <= 0:
        raise ValueError(f"frequency must be a finite number > 0 Hz, got {frequency_hz!r}")
    rate, I = inertial_for(amp, f)
    if not I < I_LIMIT:
        raise ValueError(
            f"path {key}: frequency {f:g} Hz is not quasi-static: peak shear strain rate "
            f"{rate:.4g} 1/s gives I = {I:.3e} (Eq. 3.32, d = {C.diameter_m:g} m, rho = "
            f"{C.density_kg_m3:g} kg/m3, p' = {C.target_Pa / 1e3:g} kPa) >= limit {I_LIMIT:g}; "
            f"max frequency for this path {max_frequency_hz(amp):.4g} Hz")
    return rate, I


def make_strain_path(amp, frequency_hz, ramp_cycles=RAMP_CYCLES, start_time_s=0.0,
                     liquefaction_p_Pa=LIQUEFACTION_P_PA):
    """The engine controller for a path. pure_shear a = eps (compression-positive eps_z =
    -eps_x, log strain); gxy, gyz, gzx displacement-gradient components."""
    return ee.strain_path(frequency_hz=float(frequency_hz), ramp_cycles=float(ramp_cycles),
                          pure_shear=amp["eps"], gxy=amp["gxy"], gyz=amp["gyz"], gzx=amp["gzx"],
                          phases_rad=path_phases(amp), start_time_s=float(start_time_s),
                          liquefaction_p_Pa=float(liquefaction_p_Pa))


def deformation_formula(amp, frequency_hz, ramp_cycles, t):
    """F(t) of the path, evaluated here (independently of the engine) for tests."""
    ph = path_phases(amp)
    c = t * frequency_hz
    ramp = 1.0 if ramp_cycles <= 0 else min(max(c / ramp_cycles, 0.0), 1.0)

    def v(name, A):
        return A * ramp * math.sin(2 * math.pi * frequency_hz * t + ph.get(name, 0.0))

    a = v("pure_shear", amp["eps"])
    F = np.eye(3)
    F[0, 0], F[2, 2] = math.exp(a), math.exp(-a)
    F[1, 0], F[1, 2], F[0, 2] = v("gxy", amp["gxy"]), v("gyz", amp["gyz"]), v("gzx", amp["gzx"])
    return F


