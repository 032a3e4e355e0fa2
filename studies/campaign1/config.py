"""Campaign 1's configuration: its parameter record (studies.core.parameters.campaign(1): particles,
law, p'0 = 100 kPa), the quick and reference modes, and the validated configuration of one
path run (run_config), whose identity decides whether a checkpoint may be resumed."""
from __future__ import annotations

import hashlib
import json

from studies.campaign1.paths import (C, GAMMA_SH, LIQUEFACTION_P_PA, RAMP_CYCLES, REFERENCE_FREQUENCY_HZ,
                                     check_options, path_amplitudes, quick_frequency)
from studies.physics.wavepaths import canonical_path, path_family, path_phases
from studies.specimen.cache import DEFAULT_SPECIMENS

CAMPAIGN = C
STEPS_PER_CYCLE_N = 15.0        # Eq. 3.23: dt = pi / (2 N) sqrt(m*/k_n)
# the summary's parameters.particles (one spelling per quantity, studies.core.parameters)
PARTICLES = dict(diameter_m=C.diameter_m, density_kg_m3=C.density_kg_m3, young_Pa=C.young_Pa, poisson_nu=C.poisson_nu,
                 mu=C.mu, restitution=C.restitution, stiffness_ratio=C.stiffness_ratio, mu_rolling=C.mu_rolling,
                 wall_young_Pa=C.wall_young_Pa, p0_Pa=C.target_Pa, steps_per_cycle_N=STEPS_PER_CYCLE_N)
REFERENCE_OUTPUT_INTERVAL_S = 0.002
REFERENCE_N = {0.79: 16672, 0.75: 17053}   # the thesis's specimen sizes
SPECIMEN_SEED = 0             # seed of the cached target-e specimens (results/specimens/quick, thesis)
E_TOLERANCE = 0.005           # |e(specimen) - e| of a target-e specimen; e_warning above it
QUICK = dict(n_particles=2000, outputs_per_cycle=48, max_cycles=50, checkpoint_every=2)
REFERENCE = dict(max_cycles=200, checkpoint_every=2)
CHECKPOINT_WALL_S = 600.0      # also checkpoint after this much wall time (slow reference runs)
DEFAULT_CACHE = DEFAULT_SPECIMENS
FAMILIES = {
    "sh": ("SHH", "SHV"),
    "love": ("Love_AR0.25", "Love_AR1", "Love_AR4"),
    "rayleigh": ("Rayleigh_RSN0", "Rayleigh_RSN0.25", "Rayleigh_RSN1", "Rayleigh_RSN4"),
}


# the periodic cell (an RVE); the thesis's box of six walls on this project's isotropically compacted
# box specimen (campaign1.box); or that box on the thesis-way specimen (campaign1.thesis_specimen)
BOUNDARIES = ("periodic", "box", "thesis_way")
# The default boundary by mode. Reference: the thesis's own box and specimen, the only boundary on
# which the thesis's path dependence appeared (results/campaign1_box/README.md); quick: the
# periodic cell, whose 2000-sphere specimens need no 51-minute preparation.
DEFAULT_BOUNDARY = {"quick": "periodic", "reference": "thesis_way"}


PREPARATIONS = ("k0_search", "slow")   # studies.specimen.PREPARATIONS: the default, and I <= 1e-4 undamped

# What a requested e means for a periodic specimen (--e-basis). 'thesis_box': e as the thesis gives
# it, for its whole box of six walls, 25 d wide, loose wall layers included; the periodic specimen
# is made at that box's interior e. 'specimen': the periodic specimen's own e.
E_BASES = ("thesis_box", "specimen")
# The wall layer measured on this project's box specimen (studies/campaign1/fidelity.py, section
# wall_layers; results/campaign1_fidelity/matrix.json): within 2 d of a wall, where the layering
# against the flat walls has died out, the solid fraction is 0.0558 below the interior's. Carried to
# the thesis's 10 mm box of 0.4 mm spheres (25 d), whose layer is 40.7 % of its volume.
WALL_LAYER = dict(cut_d=2.0, solid_fraction_deficit=0.0558, box_d=25.0,
                  source="studies/campaign1/fidelity.py wall_layers, cut 2 d, box specimen c1box_n2000_s0")


def layer_share(cut_d, side_d):
    """The share of a cubic box side_d wide that lies within cut_d of one of its six walls."""
    return 1.0 - (1.0 - 2.0 * cut_d / side_d) ** 3


def interior_e_of_box(e_whole, deficit, cut_d, side_d):
    """The interior e of a cubic box of whole-box e whose layer within cut_d of the walls is short
    of the interior's solid fraction by deficit."""
    return 1.0 / (1.0 / (1.0 + float(e_whole)) + layer_share(cut_d, side_d) * deficit) - 1.0


def periodic_e_for_thesis_box(e):
    """The interior e (3 decimals) of the thesis's 25 d box at whole-box e, the layer's solid-
    fraction deficit as measured here (WALL_LAYER): 0.720 at e = 0.79, 0.683 at e = 0.75."""
    W = WALL_LAYER
    return round(interior_e_of_box(e, W["solid_fraction_deficit"], W["cut_d"], W["box_d"]), 3)


def path_label(key, e_label, boundary="periodic", preparation="k0_search", e_basis="specimen"):
    return (f"{key}_e{float(e_label):g}" + ("" if boundary == "periodic" else f"_{boundary}")
            + ("" if preparation == "k0_search" else f"_{preparation}")
            + ("_thesisbox" if e_basis == "thesis_box" else ""))


def run_config(key, e_label, mode="quick", frequency_hz=None, cycles=None, n=None, seed=SPECIMEN_SEED,
               threads=1, gamma_sh=GAMMA_SH, ramp_cycles=RAMP_CYCLES, liquefaction_p_Pa=LIQUEFACTION_P_PA,
               outputs_per_cycle=None, output_interval_s=None, checkpoint_every=None,
               max_time_s=None, max_wall_s=None, cache_dir=None, specimen=None, boundary=None,
               preparation="k0_search", e_basis="specimen", energy=False):
    """Validated configuration of one path run; raises ValueError (with the numbers) for an
    unknown path, a negative amplitude or a frequency over the inertial limit."""
    key = canonical_path(key)
    amp = path_amplitudes(key, gamma_sh)
    if boundary is None:       # a --specimen FILE runs its own boundary
        boundary = "periodic" if specimen is not None else DEFAULT_BOUNDARY.get(mode, "periodic")
    if boundary not in BOUNDARIES:
        raise ValueError(f"boundary = {boundary!r}: allowed {', '.join(BOUNDARIES)}")
    if e_basis not in E_BASES:
        raise ValueError(f"e_basis = {e_basis!r}: allowed {', '.join(E_BASES)}")
    if preparation not in PREPARATIONS:
        raise ValueError(f"preparation = {preparation!r}: allowed {', '.join(PREPARATIONS)}")
    if preparation != "k0_search" and (boundary != "periodic" or specimen is not None):
        raise ValueError(f"preparation = {preparation!r} applies to the periodic target-e specimen only "
                         "(not with boundary = 'box' or --specimen FILE)")
    if boundary in ("box", "thesis_way") and specimen is not None:
        raise ValueError(f"boundary = {boundary!r} takes its own box specimen; --specimen FILE runs that file's own "
                         "boundary")
    if mode not in ("quick", "reference"):
        raise ValueError(f"mode must be 'quick' or 'reference', got {mode!r}")
    e_label = float(e_label)
    if not (0.0 < e_label < 5.0):
        raise ValueError(f"e (void ratio label) must be in (0, 5), got {e_label!r}")
    if boundary != "periodic" or specimen is not None:
        e_basis = "specimen"               # the box's and a file's e are what they are: e is a label there
    e_target = periodic_e_for_thesis_box(e_label) if e_basis == "thesis_box" else e_label
    scaling = None
    if frequency_hz is None:
        if mode == "quick":
            frequency_hz, scaling = quick_frequency((key,), gamma_sh)
        else:
            frequency_hz = REFERENCE_FREQUENCY_HZ
    rate, I = check_options(key, amp, frequency_hz)
    if mode == "quick":
        n = int(n or QUICK["n_particles"])
        outputs_per_cycle = float(outputs_per_cycle or QUICK["outputs_per_cycle"])
        output_interval_s = 1.0 / (outputs_per_cycle * float(frequency_hz)) if output_interval_s is None \
            else float(output_interval_s)
        cycles = float(cycles if cycles is not None else QUICK["max_cycles"])
        checkpoint_every = float(checkpoint_every or QUICK["checkpoint_every"])
    else:
        ref_n = min(REFERENCE_N, key=lambda e: abs(e - e_label))
        n = int(n or REFERENCE_N[ref_n])
        output_interval_s = float(output_interval_s or REFERENCE_OUTPUT_INTERVAL_S)
        cycles = float(cycles if cycles is not None else REFERENCE["max_cycles"])
        checkpoint_every = float(checkpoint_every or REFERENCE["checkpoint_every"])
    if not output_interval_s > 0:
        raise ValueError(f"output interval must be > 0 s, got {output_interval_s!r}")
    if not cycles > 0:
        raise ValueError(f"cycles (max number of cycles) must be > 0, got {cycles!r}")
    if n < 2:
        raise ValueError(f"n (particles) must be >= 2, got {n}")
    if not float(ramp_cycles) >= 0:
        raise ValueError(f"ramp_cycles must be >= 0, got {ramp_cycles!r}")
    if not float(liquefaction_p_Pa) > 0:
        raise ValueError(f"liquefaction threshold must be > 0 Pa, got {liquefaction_p_Pa!r}")
    if not checkpoint_every > 0:
        raise ValueError(f"checkpoint_every must be > 0 cycles, got {checkpoint_every!r}")
    if int(threads) < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if max_time_s is not None and not float(max_time_s) > 0:
        raise ValueError(f"max_time_s (max simulated time) must be > 0 s, got {max_time_s!r}")
    if max_wall_s is not None and not float(max_wall_s) >= 0:
        raise ValueError(f"max_wall_s (wall-clock limit) must be >= 0 s, got {max_wall_s!r}")
    return dict(path=key, family=path_family(key), e_label=e_label, mode=mode, amplitudes=amp,
                phases_rad=path_phases(amp), gamma_sh=float(gamma_sh), frequency_hz=float(frequency_hz),
                frequency_scaling=scaling, peak_shear_rate_per_s=rate, I_at_100kPa_full_amplitude=I,
                ramp_cycles=float(ramp_cycles), liquefaction_p_Pa=float(liquefaction_p_Pa),
                max_cycles=cycles, max_time_s=None if max_time_s is None else float(max_time_s),
                max_wall_s=None if max_wall_s is None else float(max_wall_s),
                output_interval_s=float(output_interval_s), checkpoint_every_cycles=checkpoint_every,
                n_particles=n, seed=int(seed), threads=int(threads),
                cache_dir=str(cache_dir or DEFAULT_CACHE),
                specimen=None if specimen is None else str(specimen), boundary=boundary, preparation=preparation,
                e_basis=e_basis, e_target=e_target, energy=bool(energy),
                label=path_label(key, e_label, boundary, preparation, e_basis))


_IDENTITY_KEYS = ("path", "amplitudes", "phases_rad", "frequency_hz", "ramp_cycles", "liquefaction_p_Pa",
                  "output_interval_s", "n_particles", "seed", "threads", "mode", "e_label")


def config_identity(cfg, specimen_sha):
    d = {k: cfg[k] for k in _IDENTITY_KEYS}
    if cfg.get("boundary", "periodic") != "periodic":  # periodic runs keep the identity they had
        d["boundary"] = cfg["boundary"]
    if cfg.get("e_basis", "specimen") != "specimen":
        d["e_basis"], d["e_target"] = cfg["e_basis"], cfg["e_target"]
    d["specimen_sha256"] = specimen_sha
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


