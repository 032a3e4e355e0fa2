"""Campaign 2's configuration (thesis ch. 5; spec/campaigns.md): undrained monotonic and cyclic
simple shear of a walled specimen to 100 % strain. Its parameter record is
studies.core.parameters.campaign(2) (d = 1.8 mm, rho = 2650 kg/m3, E = 1 GPa, mu = 0.5, mu_r = 0.3,
e = 0.3, r_k = 1; walls E = 1e11 Pa). This module holds the loading, the modes, the rate limit
and the validated configuration of one run (run_config), whose identity decides whether a
checkpoint may be resumed.

Specimen size (the thesis gives none): the measurement cube is 20 mm (11.1 d) at the centre.
- reference: 10,000 particles in a 30 x 30 mm section, height about 57 mm (31 d), the thesis's
  E = 1e9 Pa: the cube sits 5 mm off the periodic edges and 18 mm from each wall;
- quick: 2000 particles in a 16 x 16 mm section, height about 40 mm (22 d): the measurement
  region is the whole periodic section over the middle 20 mm of the height (10 mm, 5.5 d, from
  each wall), at the thesis's E = 1e9 Pa (walls 1e11 Pa). The size scaling is stated in every
  output; the reference mode measures what it does. E = 1e8 Pa (`--young 1e8`, labelled
  `_E1e+08`) is the named variant the earlier quick campaign ran (results/campaign2/quick_E1e8/):
  its Eq. 3.23 step is sqrt(10) x longer and its overlaps sqrt(10) x deeper at the same p'.

Rate: the thesis's limit is I < 2.5e-3 at the phase-transformation stress (Eq. 3.32), about
8.5 1/s at 100 kPa. A run whose peak shear rate breaks it at p'0 is refused, naming the
numbers, unless it is one of the thesis's own over-limit tests (100 % at 2 Hz: 12.6 1/s; the
frequency study at 5, 10 and 50 Hz), which run with allow_over_limit and say so in every output.
Quick mode raises the rate to QUICK_RATE_FRACTION of the limit where the thesis's rate is slower
(monotonic 0.1 1/s; the small cyclic amplitudes at 2 Hz), and says so.
"""
from __future__ import annotations

import hashlib
import json
import math

from studies.core import parameters
from studies.physics import inertial

C = parameters.campaign(2)
STEPS_PER_CYCLE_N = 15.0              # Eq. 3.23, as campaign 1
THESIS_MONOTONIC_RATE_PER_S = 0.1     # spec: monotonic at 0.1 1/s, rate-independent
THESIS_FREQUENCY_HZ = 2.0
FREQUENCY_STUDY_HZ = (2.0, 5.0, 10.0, 50.0)
MAX_AMPLITUDE = 2.0                   # refused above 200 %
MONOTONIC_STRAIN = 1.0                # to gamma = 100 %
LIQUEFACTION_P_KPA = 1.0              # initial liquefaction: p' in the cube below 1 kPa (1 % of p'0)
RATE_LIMIT_I = inertial.I_LIMIT_PT    # 2.5e-3
QUICK_RATE_FRACTION = 0.5             # quick mode's peak rate: half the limit
P0_PA = C.target_Pa                   # 100 kPa in the measurement cube
CUBE_M = 20e-3
N_LAYERS = 20
MODES = ("quick", "reference")
BOUNDARIES = ("walls", "periodic")
SIZES = {"quick": dict(n_particles=2000, width_m=16e-3, young_Pa=C.young_Pa),
         "reference": dict(n_particles=10000, width_m=30e-3, young_Pa=C.young_Pa)}
# cycles per run (the thesis states none): until complete liquefaction or this many
CYCLES = {"quick": {"small": 10, "large": 3}, "reference": {"small": 20, "large": 10}}
LARGE_AMPLITUDE = 0.5                 # amplitudes >= this count as 'large' (fewer, longer cycles)
OUTPUTS = dict(monotonic_per_percent=2, cyclic_per_cycle=40)


def number(name, value, lo, hi, lo_open=False, unit=""):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, found {value!r}") from None
    if not (math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi):
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{name}: must be in {rng}{' ' + unit if unit else ''}, found {value!r}")
    return v


def rate_limit_per_s(p_Pa=P0_PA):
    """Largest shear rate (1/s) with I <= 2.5e-3 at p_Pa (Eq. 3.32): 8.5 1/s at 100 kPa."""
    return inertial.max_strain_rate_per_s(C.diameter_m, C.density_kg_m3, p_Pa, limit=RATE_LIMIT_I)


def peak_rate_per_s(programme, amplitude, frequency_hz, rate_per_s):
    return rate_per_s if programme == "monotonic" else 2.0 * math.pi * frequency_hz * amplitude


def run_config(programme="monotonic", amplitude=None, frequency_hz=None, rate_per_s=None, mode="quick",
               boundary="walls", cycles=None, n=None, seed=0, threads=1, allow_over_limit=False, young_Pa=None,
               prep_mu=None, gamma_max=None,
               max_wall_s=None, specimen=None, label=None):
    """The validated configuration of one run (a JSON-able dict); ValueError naming the parameter
    and the allowed range otherwise."""
    if programme not in ("monotonic", "cyclic"):
        raise ValueError(f"programme: must be 'monotonic' or 'cyclic', found {programme!r}")
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, found {mode!r}")
    if boundary not in BOUNDARIES:
        raise ValueError(f"boundary: must be one of {', '.join(BOUNDARIES)}, found {boundary!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, found {seed!r}")
    if not isinstance(threads, int) or not 1 <= threads <= 64:
        raise ValueError(f"threads: must be an integer in [1, 64], found {threads!r}")
    limit = rate_limit_per_s()
    notes = []
    if programme == "monotonic":
        if amplitude is not None or frequency_hz is not None:
            raise ValueError("amplitude / frequency_hz: a monotonic run takes neither (use --rate)")
        amp = MONOTONIC_STRAIN if gamma_max is None else number("gamma_max", gamma_max, 0.0, MAX_AMPLITUDE,
                                                                  lo_open=True, unit="(1 = 100 % strain)")
        freq = None
        if rate_per_s is None:
            rate_per_s = THESIS_MONOTONIC_RATE_PER_S if mode == "reference" else QUICK_RATE_FRACTION * limit
            if mode == "quick":
                notes.append(f"quick mode: shear rate {rate_per_s:.4g} 1/s = {QUICK_RATE_FRACTION:g} x the inertial "
                             f"limit, not the thesis's {THESIS_MONOTONIC_RATE_PER_S:g} 1/s (the thesis found the "
                             f"monotonic result rate-independent)")
        rate_per_s = number("rate", rate_per_s, 0.0, 1e4, lo_open=True, unit="1/s")
        n_cycles = None
    else:
        if rate_per_s is not None or gamma_max is not None:
            raise ValueError("rate / gamma_max: a cyclic run takes --amplitude and --frequency")
        if amplitude is None:
            raise ValueError("amplitude: a cyclic run needs one, in (0, 2] (1 = 100 % strain)")
        amp = number("amplitude", amplitude, 0.0, MAX_AMPLITUDE, lo_open=True, unit="(1 = 100 % strain)")
        if frequency_hz is None:
            freq = THESIS_FREQUENCY_HZ
            fast = QUICK_RATE_FRACTION * limit / (2 * math.pi * amp)
            if mode == "quick" and fast > freq:
                notes.append(f"quick mode: {fast:.4g} Hz (peak rate {QUICK_RATE_FRACTION:g} x the inertial limit), "
                             f"not the thesis's {THESIS_FREQUENCY_HZ:g} Hz")
                freq = fast
        else:
            freq = number("frequency", frequency_hz, 0.0, 1e4, lo_open=True, unit="Hz")
        kind = "large" if amp >= LARGE_AMPLITUDE - 1e-12 else "small"
        n_cycles = float(cycles if cycles is not None else CYCLES[mode][kind])
        n_cycles = number("cycles", n_cycles, 0.0, 1e4, lo_open=True)
    peak = peak_rate_per_s(programme, amp, freq, rate_per_s)
    I0 = inertial.inertial_number(peak, C.diameter_m, C.density_kg_m3, P0_PA)
    if peak > limit * (1 + 1e-12):
        msg = (f"rate: peak shear rate {peak:.4g} 1/s gives I = {I0:.3g} at p' = {P0_PA / 1e3:g} kPa, above the "
               f"limit {RATE_LIMIT_I:g} (Eq. 3.32; allowed rate <= {limit:.4g} 1/s)")
        if not allow_over_limit:
            raise ValueError(msg + "; --allow-over-limit runs it anyway, as the thesis's 100 %/2 Hz and "
                                   "frequency-study tests did")
        notes.append("over the inertial limit (allowed by allow_over_limit): " + msg.split(": ", 1)[1])
    sz = SIZES[mode]
    n = int(n) if n is not None else sz["n_particles"]
    if not 200 <= n <= 2_000_000:
        raise ValueError(f"n: must be an integer in [200, 2000000] particles, found {n!r}")
    width = sz["width_m"] * (n / sz["n_particles"]) ** (1 / 3)   # same aspect ratio at another n
    young = number("young", young_Pa if young_Pa is not None else sz["young_Pa"], 1e6, 1e11, unit="Pa")
    if abs(young / C.young_Pa - 1) > 1e-12:
        notes.append(f"E = {young:.3g} Pa (walls {young * C.wall_young_Pa / C.young_Pa:.3g} Pa), not the thesis's "
                     f"{C.young_Pa:.3g} Pa: the Eq. 3.23 step is {math.sqrt(C.young_Pa / young):.3g} x longer")
    if n != SIZES["reference"]["n_particles"]:
        notes.append(f"{n} particles in a {width * 1e3:.3g} mm section (reference: "
                     f"{SIZES['reference']['n_particles']} in {SIZES['reference']['width_m'] * 1e3:g} mm)")
    if prep_mu is not None:
        prep_mu = number("prep_mu", prep_mu, 0.0, 2.0)
        notes.append(f"specimen prepared with sliding friction {prep_mu:g} during the pour and K0 (thesis: the "
                     f"study's {C.mu:g}), restored to {C.mu:g} before shear")
    if max_wall_s is not None:
        max_wall_s = number("max_wall_s", max_wall_s, 0.0, 1e7, lo_open=True, unit="s")
    cfg = dict(campaign=2, prep_mu=prep_mu, young_Pa=young, wall_young_Pa=young * C.wall_young_Pa / C.young_Pa, programme=programme, amplitude=amp, frequency_hz=freq, rate_per_s=rate_per_s,
               cycles=n_cycles, mode=mode, boundary=boundary, n_particles=n, width_m=width, seed=seed,
               threads=threads, peak_rate_per_s=peak, inertial_number_at_p0=I0, rate_limit_per_s=limit,
               over_limit=peak > limit * (1 + 1e-12), allow_over_limit=bool(allow_over_limit),
               liquefaction_p_kPa=LIQUEFACTION_P_KPA, p0_Pa=P0_PA, cube_m=CUBE_M, n_layers=N_LAYERS,
               steps_per_cycle_N=STEPS_PER_CYCLE_N, notes=notes, max_wall_s=max_wall_s,
               specimen=None if specimen is None else str(specimen))
    if programme == "monotonic":
        cfg["output_strain"] = 0.01 / OUTPUTS["monotonic_per_percent"]
    else:
        cfg["outputs_per_cycle"] = OUTPUTS["cyclic_per_cycle"]
    cfg["label"] = label or run_label(cfg)
    return cfg


def run_label(cfg) -> str:
    if cfg["programme"] == "monotonic":
        s = f"monotonic_rate{cfg['rate_per_s']:.3g}"
        s += f"_to{100 * cfg['amplitude']:g}pct" if abs(cfg["amplitude"] - MONOTONIC_STRAIN) > 1e-12 else ""
    else:
        s = f"cyclic_A{100 * cfg['amplitude']:g}pct_f{cfg['frequency_hz']:.3g}Hz"
    s += "_periodic" if cfg["boundary"] == "periodic" else ""
    s += f"_n{cfg['n_particles']}" if cfg["n_particles"] != SIZES[cfg["mode"]]["n_particles"] else ""
    s += f"_E{cfg['young_Pa']:.3g}" if abs(cfg["young_Pa"] / SIZES[cfg["mode"]]["young_Pa"] - 1) > 1e-12 else ""
    s += f"_prepmu{cfg['prep_mu']:g}" if cfg.get("prep_mu") is not None else ""
    s += f"_s{cfg['seed']}" if cfg["seed"] else ""
    return s + ("_ref" if cfg["mode"] == "reference" else "")


def material(young_Pa, mu=None):
    """The engine material: the campaign's, at E = young_Pa (and sliding friction mu, default 0.5)."""
    import engine_ext as ee
    m = C.mu if mu is None else float(mu)
    return ee.material(density_kg_m3=C.density_kg_m3, young_Pa=young_Pa, restitution=C.restitution,
                       stiffness_ratio=C.stiffness_ratio, mu_static=m, mu_dynamic=m, mu_rolling=C.mu_rolling)


def config_identity(cfg) -> str:
    keep = {k: v for k, v in cfg.items() if k not in ("max_wall_s", "threads_note", "notes")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:20]
