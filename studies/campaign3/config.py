"""Campaign 3's configuration (thesis ch. 6; spec/campaigns.md): reconsolidation after undrained
cyclic simple shear at gamma = 0.1 %, from the end of each cycle k up to liquefaction. The
material is campaign 2's (studies.core.parameters.campaign(3): d = 1.8 mm, rho = 2650 kg/m3,
E = 1 GPa, mu = 0.5, mu_r = 0.3, e = 0.3); the specimens are campaign 2's walled ones, the
polydisperse one with the Toyoura x10 grading (docs/specimens.md).

Readings of what the thesis leaves open (stated in every output):
- the reconsolidation rate "0.05 %" is read as 0.05 % per second, 5e-4 1/s of vertical
  engineering strain (the top wall's speed is that times the height at the branch's start);
- liquefaction: sigma'_v of the measurement region below 1e-3 kPa (the thesis's criterion);
- the sigma'_v0 of each specimen is what its K0 preparation gives (p' = 100 kPa in the region,
  as campaign 2): reported beside the thesis's 151.3 / 170.2 kPa, never imposed.

Quick mode (the default): campaign 2's quick size (2000 spheres in a 16 mm section; the
polydisperse one 2659 particles, the same solid volume), at the thesis's E = 1e9 Pa throughout,
the pour included (issue 28: the pour's E set sigma'_v0; `--pour-young 1e8` names the earlier
quick variant, results/campaign3/quick_pourE1e8/). The cyclic stage runs at 50 Hz, not 5 Hz (I < 1e-3 down to p' = 1 kPa; campaign 2's quick
679 Hz liquefied by inertia); reconsolidation at 5e-2 1/s, 100 x the thesis's.
Reference: 10,000 spheres in a 30 mm section, E = 1e9 Pa throughout, 5 Hz, 5e-4 1/s.
"""
from __future__ import annotations

import hashlib
import json

from studies.campaign2.config import number   # campaign 2's one-line range check
from studies.core import parameters

C = parameters.campaign(3)
AMPLITUDE = 1e-3                      # gamma = 0.1 %
THESIS_FREQUENCY_HZ = 5.0
THESIS_RATE_PER_S = 5e-4              # "0.05 %", read as 0.05 % per second
LIQUEFACTION_SV_KPA = 1e-3            # the thesis's: sigma'_v < 1e-3 kPa
SPECIMENS = ("mono", "poly")
MODES = ("quick", "reference")
THESIS = dict(mono=dict(sigma_v0_kPa=151.3, cycle_of_liquefaction=6, Zm0=4.3,
                        table=[(1, 0.00018, 0.091, 0.0020), (2, 0.00035, 0.175, 0.0020), (3, 0.00053, 0.278, 0.0019),
                               (4, 0.00080, 0.433, 0.0019), (5, 0.00114, 0.715, 0.0016)],
                        liquefied_split=(0.0038, 0.0019)),
              poly=dict(sigma_v0_kPa=170.2, cycle_of_liquefaction=5, Zm0=4.1,
                        table=[(1, 0.00012, 0.055, 0.0022), (2, 0.00027, 0.125, 0.0022), (3, 0.00048, 0.225, 0.0022),
                               (4, 0.00120, 0.560, 0.0021)],
                        liquefied_split=(0.0089, 0.0021)))
THESIS_M, THESIS_ENTRY_KPA = 0.2, 0.42   # E_s ~ sigma'_v^0.2 (Eq. 6.1-6.2), entered at about 0.42 kPa
MODE = dict(quick=dict(n_mono=2000, width_m=16e-3, prep_young_Pa=1e9, young_Pa=1e9, frequency_hz=50.0,
                       rate_per_s=5e-2, max_cycles=20),
            reference=dict(n_mono=10000, width_m=30e-3, prep_young_Pa=1e9, young_Pa=1e9,
                           frequency_hz=THESIS_FREQUENCY_HZ, rate_per_s=THESIS_RATE_PER_S, max_cycles=30))
OUTPUTS_PER_CYCLE = 40
STRAIN_PER_OUTPUT = 2e-6              # reconsolidation: one output per 2e-6 of vertical strain
MAX_STRAIN = 0.15                     # a branch stops, unfinished, after 15 % vertical strain


def n_poly(n_mono):
    """The polydisperse specimen's particle count: the same solid volume as n_mono spheres of
    1.8 mm (the grading's mean d^3 by number, 2659 for 2000)."""
    import numpy as np
    from studies.campaign2.specimen import poly_diameters
    d = poly_diameters(100000, 0)[0]
    return int(round(n_mono * C.diameter_m ** 3 / float(np.mean(d ** 3))))


def campaign_config(specimen="mono", mode="quick", seed=0, threads=1, frequency_hz=None, max_cycles=None,
                    prep_mu=None, young_Pa=None, n=None, pour_young_Pa=None):
    """The validated configuration of one specimen's campaign (the cyclic stage and what every
    branch shares); ValueError naming the parameter and the allowed range otherwise."""
    if specimen not in SPECIMENS:
        raise ValueError(f"specimen: must be one of {', '.join(SPECIMENS)}, found {specimen!r}")
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, found {mode!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, found {seed!r}")
    if not isinstance(threads, int) or not 1 <= threads <= 64:
        raise ValueError(f"threads: must be an integer in [1, 64], found {threads!r}")
    m = MODE[mode]
    f = number("frequency", m["frequency_hz"] if frequency_hz is None else frequency_hz, 0.0, 1e4, True, "Hz")
    cyc = int(number("max_cycles", m["max_cycles"] if max_cycles is None else max_cycles, 1, 1000))
    E = number("young", m["young_Pa"] if young_Pa is None else young_Pa, 1e6, 1e11, unit="Pa")
    n_mono = m["n_mono"] if n is None else int(number("n", n, 200, 2e6))
    if prep_mu is not None:
        prep_mu = number("prep_mu", prep_mu, 0.0, 2.0)
    notes = []
    if abs(f / THESIS_FREQUENCY_HZ - 1) > 1e-12:
        notes.append(f"cyclic shear at {f:g} Hz, not the thesis's {THESIS_FREQUENCY_HZ:g} Hz")
    pour_E = m["prep_young_Pa"] if pour_young_Pa is None else number("pour_young", pour_young_Pa, 1e6, 1e11, unit="Pa")
    if pour_E < E:
        notes.append(f"specimen poured at E = {pour_E:.3g} Pa and K0-consolidated at E = {E:.3g} Pa")
    if abs(E / C.young_Pa - 1) > 1e-12:
        notes.append(f"E = {E:.3g} Pa, not the thesis's {C.young_Pa:.3g} Pa")
    if prep_mu is not None:
        notes.append(f"prepared with sliding friction {prep_mu:g} during the pour and K0 (thesis: {C.mu:g})")
    cfg = dict(campaign=3, specimen=specimen, mode=mode, seed=seed, threads=threads, frequency_hz=f, amplitude=AMPLITUDE,
               max_cycles=cyc, young_Pa=E, prep_young_Pa=min(pour_E, E), prep_mu=prep_mu,
               n_mono=n_mono, n_particles=n_mono if specimen == "mono" else n_poly(n_mono),
               width_m=m["width_m"] * (n_mono / m["n_mono"]) ** (1 / 3), liquefaction_sv_kPa=LIQUEFACTION_SV_KPA,
               outputs_per_cycle=OUTPUTS_PER_CYCLE, notes=notes,
               rate_reading="thesis '0.05 %' read as 0.05 % per second = 5e-4 1/s of vertical strain")
    cfg["label"] = campaign_label(cfg)
    return cfg


def campaign_label(cfg):
    s = cfg["specimen"]
    s += f"_f{cfg['frequency_hz']:g}Hz" if cfg["frequency_hz"] != MODE[cfg["mode"]]["frequency_hz"] else ""
    s += f"_E{cfg['young_Pa']:.3g}" if cfg["young_Pa"] != MODE[cfg["mode"]]["young_Pa"] else ""
    s += f"_n{cfg['n_mono']}" if cfg["n_mono"] != MODE[cfg["mode"]]["n_mono"] else ""
    s += f"_prepmu{cfg['prep_mu']:g}" if cfg["prep_mu"] is not None else ""
    s += f"_pourE{cfg['prep_young_Pa']:.3g}" if cfg["prep_young_Pa"] != min(MODE[cfg["mode"]]["prep_young_Pa"],
                                                                          cfg["young_Pa"]) else ""
    s += f"_s{cfg['seed']}" if cfg["seed"] else ""
    return s + ("_ref" if cfg["mode"] == "reference" else "")


def is_main_rate(ccfg, rate_per_s):
    """Whether a branch ran at the mode's reconsolidation rate (the campaign's tables use those)."""
    return abs(rate_per_s / MODE[ccfg["mode"]]["rate_per_s"] - 1) < 1e-9


def branch_config(ccfg, k, rate_per_s=None, target_kPa=None, cycle_of_liquefaction=None, cycles_run=None):
    """One branch: reconsolidation from the end of cycle k (or k = 'liq', the liquefaction
    point). Refuses a rate <= 0, a target of the wrong sign and a cycle beyond liquefaction."""
    rate = MODE[ccfg["mode"]]["rate_per_s"] if rate_per_s is None else rate_per_s
    rate = number("rate", rate, 0.0, 10.0, lo_open=True, unit="1/s (vertical strain rate, compression > 0)")
    if target_kPa is not None:
        target_kPa = number("target", target_kPa, 0.0, 1e5, lo_open=True,
                             unit="kPa (sigma'_v, compression-positive)")
    if k != "liq":
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"branch: must be a cycle number >= 1 or 'liq', found {k!r}")
        if cycle_of_liquefaction is not None and k >= cycle_of_liquefaction:
            raise ValueError(f"branch: cycle {k} is beyond liquefaction (the specimen liquefied in cycle "
                             f"{cycle_of_liquefaction}); allowed 1 to {cycle_of_liquefaction - 1}, or 'liq'")
        if cycle_of_liquefaction is None and cycles_run is not None and k > cycles_run:
            raise ValueError(f"branch: cycle {k} was not run (the cyclic stage ran {cycles_run} cycles); allowed 1 "
                             f"to {cycles_run}")
    elif cycle_of_liquefaction is None and cycles_run is not None:
        raise ValueError("branch: 'liq' needs a liquefied specimen; this one did not liquefy in "
                         f"{cycles_run} cycles")
    notes = []
    if abs(rate / THESIS_RATE_PER_S - 1) > 1e-12:
        notes.append(f"reconsolidation at {rate:g} 1/s, {rate / THESIS_RATE_PER_S:g} x the thesis's (read) "
                     f"{THESIS_RATE_PER_S:g} 1/s")
    b = dict(k=k, rate_per_s=rate, target_kPa=target_kPa, strain_per_output=STRAIN_PER_OUTPUT, max_strain=MAX_STRAIN,
             notes=notes)
    b["label"] = f"branch_{'liq' if k == 'liq' else f'k{k:02d}'}" + (
        "" if rate == MODE[ccfg["mode"]]["rate_per_s"] else f"_rate{rate:g}")
    return b


def identity(d) -> str:
    keep = {k: v for k, v in d.items() if k not in ("threads", "notes")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()).hexdigest()[:20]
