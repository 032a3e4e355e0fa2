"""The angle-of-repose scene's configuration (thesis section 4.3.1; spec/campaigns.md): the
particles of a campaign, the cylinder, the lift and the at-rest criterion, in a quick and a
reference mode, validated (a one-line ValueError naming the parameter and its range), with the
identity that decides whether a checkpoint may be resumed.

Reference mode is the thesis's scene: a hollow cylinder 10.8 mm wide and 33 mm high (27 d and
82.5 d of the campaign-1 particles), filled, lifted at 5 mm/s off a base plate under 9.81 m/s²,
with the campaign's own E. The thesis gives that geometry for campaign 1 only; for campaigns 2
and 3 (d = 1.8 mm) this project keeps it in particle diameters (D = 27 d, H = 82.5 d), since
the angle depends on D/d, not on millimetres.

Quick mode scales two things, both stated in every output:
- size: a cylinder D = 13.5 d (half the thesis's D/d), holding 3300 particles;
- stiffness: E is lowered to a stiffness number kappa = E / (rho g d) = 5000, so that a
  particle under a 25-d column overlaps by about (H/d)/kappa = 0.5 % of d. The heap's
  angle is a rigid-limit property; the table studies/tables/angle_of_repose.table holds a
  run at 10x the stiffness (kappa = 50,000) and one at D = 20 d that measure what the two
  scalings do.
"""
from __future__ import annotations

import hashlib
import json
import math

from studies.core import parameters

G_M_PER_S2 = 9.81
LIFT_SPEED_M_PER_S = 5e-3        # thesis: the cylinder is lifted at 5 mm/s
STEPS_PER_CYCLE_N = 15.0         # Eq. 3.23 with campaign 1's N
THESIS_CYLINDER = dict(diameter_m=10.8e-3, height_m=33e-3, particle_diameter_m=0.4e-3)
THESIS_ANGLE_DEG = {1: 30.9, 2: 30.43, 3: 31.38}       # section 4.3.1, chapters 5 and 6
REST_FRACTION = 1e-4             # at rest: kinetic energy below this fraction of its peak
DROP_GRAVITY_FRACTION = 0.1      # the loose fill is dropped under 0.1 g, then settled under g (studies.repose.run)
SWEEP_MU_ROLLING = (0.0, 0.1, 0.2, 0.3, 0.35, 0.4, 0.5, 0.6)
QUICK = dict(cylinder_ratio=13.5, n_particles=3300, stiffness_number=5000.0)
REFERENCE = dict(cylinder_ratio=THESIS_CYLINDER["diameter_m"] / THESIS_CYLINDER["particle_diameter_m"],
                 height_ratio=THESIS_CYLINDER["height_m"] / THESIS_CYLINDER["particle_diameter_m"])
SETTLED_SOLID_FRACTION = 0.6     # to size a reference fill: the settled column fills the cylinder's height
# The post-processing (section 4.3.1): 30 radial bins of the surface height, a least-squares
# slope with the extreme bins removed; the azimuthal spread over sectors.
N_BINS, TRIM_BINS, N_SECTORS, TOE_QUANTILE = 30, 3, 8, 0.99
# phases, in units of the particles' free-fall time t0 = sqrt(d / g)
OUTPUT_INTERVAL_T0 = 2.0
SETTLE_MIN_T0, SETTLE_MAX_T0, REST_MAX_T0 = 20.0, 400.0, 400.0
MODES = ("quick", "reference")


def _number(name, value, lo, hi, lo_open=False, unit=""):
    """value as float, or a ValueError naming the parameter and the allowed range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, found {value!r}") from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{name}: must be in {rng}{' ' + unit if unit else ''}, found {value!r}")
    return v


def particles_of(campaign: int):
    """The campaign's parameter record (studies.core.parameters): campaign 3 is the polydisperse one."""
    if campaign not in (1, 2, 3):
        raise ValueError(f"campaign: must be 1, 2 or 3, found {campaign!r}")
    return parameters.campaign(campaign, poly=(campaign == 3))


def run_config(campaign=1, mode="quick", mu=None, mu_rolling=None, seed=0, n=None, cylinder_ratio=None,
               stiffness_number=None, lift_speed_m_per_s=LIFT_SPEED_M_PER_S, rest_fraction=REST_FRACTION,
               drop_gravity_fraction=DROP_GRAVITY_FRACTION,
               threads=1, max_wall_s=None, label=None):
    """The validated configuration of one angle-of-repose run (a dict: JSON-able)."""
    C = particles_of(int(campaign) if str(campaign).isdigit() else campaign)
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {', '.join(MODES)}, found {mode!r}")
    mu = C.mu if mu is None else _number("mu", mu, 0.0, 2.0, lo_open=True)
    mu_r = C.mu_rolling if mu_rolling is None else _number("mu_rolling", mu_rolling, 0.0, 1.0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, found {seed!r}")
    if not isinstance(threads, int) or not 1 <= threads <= 64:
        raise ValueError(f"threads: must be an integer in [1, 64], found {threads!r}")
    d, rho = C.diameter_m, C.density_kg_m3
    defaults = QUICK if mode == "quick" else REFERENCE
    ratio = _number("cylinder_ratio", cylinder_ratio if cylinder_ratio is not None else defaults["cylinder_ratio"],
                    4.0, 200.0, unit="(cylinder diameter / particle diameter)")
    thesis_kappa = C.young_Pa / (rho * G_M_PER_S2 * d)
    kappa = stiffness_number if stiffness_number is not None else defaults.get("stiffness_number", thesis_kappa)
    kappa = _number("stiffness_number", kappa, 1000.0, 1e9, unit="(E / (rho g d))")
    young = kappa * rho * G_M_PER_S2 * d
    R = 0.5 * ratio * d
    if n is None:
        if mode == "quick":
            n = int(round(QUICK["n_particles"] * (ratio / QUICK["cylinder_ratio"]) ** 3))
        else:   # the settled column fills the thesis's height
            h = REFERENCE["height_ratio"] * d
            n = int(round(SETTLED_SOLID_FRACTION * math.pi * R * R * h / (math.pi / 6 * d ** 3)))
    if isinstance(n, bool) or not isinstance(n, int) or not 50 <= n <= 2_000_000:
        raise ValueError(f"n: must be an integer in [50, 2000000] particles, found {n!r}")
    v = _number("lift_speed_m_per_s", lift_speed_m_per_s, 0.0, 0.5, lo_open=True, unit="m/s")
    drop_g = _number("drop_gravity_fraction", drop_gravity_fraction, 0.0, 1.0, lo_open=True, unit="(x g)")
    rest = _number("rest_fraction", rest_fraction, 0.0, 0.1, lo_open=True, unit="(kinetic energy / its peak)")
    if max_wall_s is not None:
        max_wall_s = _number("max_wall_s", max_wall_s, 0.0, 1e7, lo_open=True, unit="s")
    t0 = math.sqrt(d / G_M_PER_S2)
    cfg = dict(
        campaign=C.campaign, poly=C.poly, mode=mode, seed=seed, n_particles=n, threads=threads,
        diameter_m=d, density_kg_m3=rho, young_Pa=young, thesis_young_Pa=C.young_Pa, stiffness_number=kappa,
        thesis_stiffness_number=thesis_kappa, restitution=C.restitution, stiffness_ratio=C.stiffness_ratio,
        mu=mu, mu_rolling=mu_r, wall_young_Pa=young * C.wall_young_Pa / C.young_Pa,
        cylinder_ratio=ratio, cylinder_radius_m=R, lift_speed_m_per_s=v, gravity_m_per_s2=G_M_PER_S2,
        steps_per_cycle_N=STEPS_PER_CYCLE_N, rest_fraction=rest, drop_gravity_fraction=drop_g, free_fall_time_s=t0,
        output_interval_s=OUTPUT_INTERVAL_T0 * t0, settle_min_s=SETTLE_MIN_T0 * t0,
        settle_max_s=SETTLE_MAX_T0 * t0, rest_max_s=REST_MAX_T0 * t0,
        n_bins=N_BINS, trim_bins=TRIM_BINS, n_sectors=N_SECTORS, toe_quantile=TOE_QUANTILE,
        thesis_angle_deg=THESIS_ANGLE_DEG[C.campaign], max_wall_s=max_wall_s,
        walls="base plate and cylinder: the particles' mu and mu_rolling (the thesis does not give them), "
              "E_wall / E as in the campaign",
    )
    cfg["scaling"] = scaling_note(cfg)
    cfg["label"] = label or run_label(cfg)
    return cfg


def scaling_note(cfg) -> str:
    """What differs from the thesis's scene, in one line (every output states it)."""
    parts = []
    if abs(cfg["cylinder_ratio"] - REFERENCE["cylinder_ratio"]) > 1e-9:
        parts.append(f"cylinder D = {cfg['cylinder_ratio']:g} d (thesis {REFERENCE['cylinder_ratio']:g} d), "
                     f"{cfg['n_particles']} particles")
    if abs(cfg["stiffness_number"] / cfg["thesis_stiffness_number"] - 1) > 1e-9:
        parts.append(f"E = {cfg['young_Pa']:.4g} Pa = {cfg['young_Pa'] / cfg['thesis_young_Pa']:.3g} x the "
                     f"thesis's (stiffness number E/(rho g d) = {cfg['stiffness_number']:g}, thesis "
                     f"{cfg['thesis_stiffness_number']:.4g})")
    if cfg["campaign"] != 1:
        parts.append("cylinder in particle diameters as campaign 1's (the thesis gives no geometry for "
                     "campaigns 2 and 3)")
    return "; ".join(parts) if parts else "none: the thesis's scene"


def run_label(cfg) -> str:
    """The run folder's name: campaign, mu_r, seed, and any non-default size or stiffness."""
    s = f"c{cfg['campaign']}_mur{cfg['mu_rolling']:g}_s{cfg['seed']}"
    if cfg["mode"] == "reference":
        s += "_ref"
    else:
        if abs(cfg["cylinder_ratio"] - QUICK["cylinder_ratio"]) > 1e-9:
            s += f"_D{cfg['cylinder_ratio']:g}d"
        if abs(cfg["stiffness_number"] - QUICK["stiffness_number"]) > 1e-9:
            s += f"_kappa{cfg['stiffness_number']:g}"
    if abs(cfg["lift_speed_m_per_s"] - LIFT_SPEED_M_PER_S) > 1e-12:
        s += f"_lift{cfg['lift_speed_m_per_s'] * 1e3:g}mm_s"
    if abs(cfg["drop_gravity_fraction"] - DROP_GRAVITY_FRACTION) > 1e-12:
        s += f"_drop{cfg['drop_gravity_fraction']:g}g"
    if abs(cfg["mu"] - particles_of(cfg["campaign"]).mu) > 1e-12:
        s += f"_mu{cfg['mu']:g}"
    return s


def config_identity(cfg) -> str:
    """Digest of what decides the numbers (a checkpoint of another configuration is refused)."""
    keep = {k: v for k, v in cfg.items() if k not in ("max_wall_s", "label")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]
