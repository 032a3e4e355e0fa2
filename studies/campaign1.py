"""Campaign 1 (thesis ch. 4): liquefaction of a K0-consolidated periodic specimen under the
SH-, Love- and Rayleigh-wave strain paths, at constant volume (undrained, CV method).

Thin entry scripts: studies/sh.py, studies/love.py, studies/rayleigh.py (all three call
`main`). They run under plain /usr/bin/python3 and inside YADE (`yade -n -x`, yade-batch);
see docs/campaign1.md.

What one path run does (quick mode is the default, `--reference` uses the thesis's rates):
1. Campaign-1 particles (d = 0.4 mm, rho = 2667 kg/m3, E = 1e8 Pa, mu = 0.5, e_rest = 0.3,
   r_k = 1, mu_r = 0.35) in a periodic cell; the specimen is K0-consolidated to a mean
   effective stress of 100 kPa at the requested void ratio e (within +-0.005), made by
   studies.specimen (issue 4: the compaction friction is searched for the target e) on
   first use and cached under results/specimens/quick/c1_e<e>_n<N>_s<seed>.npz (the file
   studies.specimen.quick_specimen makes and reuses; reference mode: results/specimens/
   thesis/) with the engine's exact state (sidecar);
   --specimen FILE runs any dem-specimen file instead, e then being only a label.
2. The path's amplitudes come from verify.wavepaths.equal_strain_amplitudes (equal
   eps*_eqv increment per cycle, SH at gamma = 1 %); they ramp over 10 cycles.
3. The strain path is the engine's controller (ee.strain_path): the cell follows
   F(t) = [[exp(a),0,g_zx],[g_xy,1,g_yz],[0,0,exp(-a)]] relative to the consolidated cell.
4. Stop at initial liquefaction (p' < 1e-3 kPa), at a maximum number of cycles, at a
   maximum simulated time or at a wall-clock limit (the last two resume).
5. Time series, summary.json, rose data, figures and a README in --out/<path_label>/;
   atomic checkpoints every few cycles; a killed run resumes bit for bit.

Units SI; every stress and normal strain in the outputs is compression-positive.
Shear strains follow docs/CONVENTIONS.md (gamma_xy = F[1,0], u_y along x, etc.).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext.atomic_io import atomic_savez, atomic_write_text

from studies import REPO_ROOT as ROOT
from studies import inertial, specimen_io, wavepaths

# ======================================================================================
# Parameters (spec/campaigns.md, campaign 1)
# ======================================================================================

C1 = dict(
    diameter_m=0.4e-3, density_kg_m3=2667.0, young_Pa=1.0e8, poisson_nu=0.3,
    mu=0.5, restitution=0.3, stiffness_ratio=1.0, mu_rolling=0.35,
    wall_young_Pa=1.0e9,  # thesis walls; this project's cell is periodic (no walls)
    p0_Pa=100e3, steps_per_cycle_N=15.0,
)
GAMMA_SH = 0.01                # SH maximum shear strain (fraction)
RAMP_CYCLES = 10.0
LIQUEFACTION_P_PA = 1.0        # 1e-3 kPa
I_LIMIT = inertial.I_LIMIT_QUASISTATIC   # 1e-3 (Eq. 3.32) at p' = 100 kPa
REFERENCE_FREQUENCY_HZ = 5.0
REFERENCE_OUTPUT_INTERVAL_S = 0.002
REFERENCE_N = {0.79: 16672, 0.75: 17053}
SPECIMEN_SEED = 0             # seed of the cached target-e specimens (results/specimens/quick, thesis)
E_TOLERANCE = 0.005           # |e(specimen) - e| of a target-e specimen; e_warning above it
QUICK = dict(n_particles=2000, outputs_per_cycle=48, max_cycles=50, checkpoint_every=2)
REFERENCE = dict(max_cycles=200, checkpoint_every=2)
# rose snapshots: cycle positions (0 = before loading; 0.25..1 = 1st cycle, 10.25..11 = 11th)
ROSE_CYCLES = (0.0, 0.25, 0.5, 0.75, 1.0, 10.25, 10.5, 10.75, 11.0)
ROSE_PLANES = {"xy": (0, 1), "yz": (1, 2), "zx": (2, 0)}
ROSE_BIN_DEG = 10.0

PATH_KEYS = wavepaths.PATH_KEYS
FAMILIES = {
    "sh": ("SHH", "SHV"),
    "love": ("Love_AR0.25", "Love_AR1", "Love_AR4"),
    "rayleigh": ("Rayleigh_RSN0", "Rayleigh_RSN0.25", "Rayleigh_RSN1", "Rayleigh_RSN4"),
}
STATE_INT_KEYS = ("state_version", "step_count", "neighbor_rebuilds")
CHECKPOINT_VERSION = 1
CHECKPOINT_WALL_S = 600.0      # also checkpoint after this much wall time (slow reference runs)

COLUMNS = [
    ("t_s", "s", "time since the start of the strain path"),
    ("cycle", "-", "(t - t0) * f"),
    ("step", "-", "engine step count since the start of the path"),
    ("sxx_kPa", "kPa", "sigma_xx (compression-positive)"),
    ("syy_kPa", "kPa", "sigma_yy"),
    ("szz_kPa", "kPa", "sigma_zz (vertical)"),
    ("sxy_kPa", "kPa", "tau_xy (symmetric part of the Love-Weber stress, compression-positive sign)"),
    ("syz_kPa", "kPa", "tau_yz"),
    ("szx_kPa", "kPa", "tau_zx"),
    ("p_kPa", "kPa", "p' = tr(sigma)/3"),
    ("q_kPa", "kPa", "q = sigma_1 - sigma_3 (principal stress difference)"),
    ("sv_minus_sh_kPa", "kPa", "sigma_v - sigma_h = sigma_zz - (sigma_xx + sigma_yy)/2"),
    ("K0", "-", "(sigma_xx + sigma_yy) / (2 sigma_zz)"),
    ("ESRR", "-", "1 - p'/p'0 (Eq. 4.19)"),
    ("von_mises_kPa", "kPa", "Eq. 4.21"),
    ("exx", "-", "eps_x = -ln F[0,0] (compression-positive)"),
    ("eyy", "-", "eps_y = -ln F[1,1]"),
    ("ezz", "-", "eps_z = -ln F[2,2]"),
    ("gxy", "-", "gamma_xy = F[1,0] (u_y along x)"),
    ("gyz", "-", "gamma_yz = F[1,2] (u_y along z)"),
    ("gzx", "-", "gamma_zx = F[0,2] (u_x along z)"),
    ("eps_eqv", "-", "accumulated equivalent strain eps*_eqv (Eq. 4.18, engine accumulator)"),
    ("W_Pa", "J/m3", "W = int sigma':d eps (Eq. 2.2, trapezoidal, engine accumulator)"),
    ("NDE", "-", "W / p'0"),
    ("Z", "-", "coordination number 2Nc/Np (Eq. 2.6)"),
    ("Zm", "-", "mechanical coordination number (Eq. 4.22)"),
    ("N0_frac", "-", "share of particles with no contact"),
    ("N1_frac", "-", "share of particles with one contact"),
    ("f_s", "-", "share of sliding contacts"),
    ("f_r", "-", "share of contacts at the rolling limit"),
    ("Phi_d", "-", "deviator fabric (Eq. 2.10)"),
    ("Phi1", "-", "major principal value of the fabric Phi_ij = <n_i n_j> (Eq. 2.8)"),
    ("Phi2", "-", "intermediate principal fabric value"),
    ("Phi3", "-", "minor principal fabric value"),
    ("I", "-", "inertial number gamma_dot d sqrt(rho/p') (Eq. 3.32), gamma_dot = D1 - D3 of the cell"),
    ("mean_overlap", "-", "mean s_n/d over force-carrying contacts"),
    ("max_overlap", "-", "max s_n/d"),
    ("n_contacts", "-", "force-carrying contacts"),
]
COLUMN_NAMES = [c[0] for c in COLUMNS]
COL = {n: k for k, n in enumerate(COLUMN_NAMES)}


def log(msg, quiet=False):
    if not quiet:
        print(msg, flush=True)


# ======================================================================================
# Paths and amplitudes
# ======================================================================================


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


def path_amplitudes(key, gamma_sh=GAMMA_SH):
    """Amplitudes {eps, gxy, gyz, gzx} (fractions) from the equal-eps*_eqv rule
    (verify.wavepaths). Refuses a negative or non-finite amplitude."""
    key = canonical_path(key)
    g = float(gamma_sh)
    if not math.isfinite(g) or g <= 0:
        raise ValueError(f"gamma_sh (SH reference shear strain amplitude) must be > 0, got {gamma_sh!r}")
    shape = wavepaths.path_shape(key)
    for c, v in shape.items():
        if v < 0:
            raise ValueError(f"path {key}: negative amplitude {c} = {v:g} (shape from "
                             f"{'AR' if 'AR' in key else 'RSN'} = {v:g}); amplitudes must be >= 0")
    amp = wavepaths.equal_strain_amplitudes(g, 20000, keys=(key,))[key]
    for c, v in amp.items():
        if not math.isfinite(v) or v < 0:
            raise ValueError(f"path {key}: amplitude {c} = {v!r} is negative or not finite")
    return amp


def path_phases(amp):
    """Engine phases (rad) that reproduce wavepaths.path_series: Love, the smaller of
    gxy/gyz takes the cosine (gyz at equality); Rayleigh, gzx takes the cosine."""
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


def path_family(key):
    return "rayleigh" if key.startswith("Rayleigh") else ("love" if key.startswith("Love") else "sh")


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


def inertial_for(amp, frequency_hz, p_Pa=C1["p0_Pa"]):
    """(peak shear strain rate 1/s, I by Eq. 3.32) at full amplitude and p'."""
    rate = 2.0 * math.pi * float(frequency_hz) * unit_max_shear_rate(amp)
    return rate, inertial.inertial_number(rate, C1["diameter_m"], C1["density_kg_m3"], p_Pa)


def max_frequency_hz(amp, limit=I_LIMIT, p_Pa=C1["p0_Pa"]):
    gmax = inertial.max_strain_rate_per_s(C1["diameter_m"], C1["density_kg_m3"], p_Pa, limit, "3.32")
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
            f"{rate:.4g} 1/s gives I = {I:.3e} (Eq. 3.32, d = {C1['diameter_m']:g} m, rho = "
            f"{C1['density_kg_m3']:g} kg/m3, p' = {C1['p0_Pa'] / 1e3:g} kPa) >= limit {I_LIMIT:g}; "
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


# ======================================================================================
# Specimen: generation, cache, engine state
# ======================================================================================


def _material(mu=None):
    return ee.material(density_kg_m3=C1["density_kg_m3"], young_Pa=C1["young_Pa"],
                       restitution=C1["restitution"], stiffness_ratio=C1["stiffness_ratio"],
                       mu=C1["mu"] if mu is None else mu, mu_rolling=C1["mu_rolling"])


def _material_record():
    return {"density_kg_per_m3": C1["density_kg_m3"], "E_Pa": C1["young_Pa"], "nu": C1["poisson_nu"],
            "mu_s": C1["mu"], "mu_d": C1["mu"], "restitution": C1["restitution"],
            "r_k": C1["stiffness_ratio"], "mu_r": C1["mu_rolling"], "wall_E_Pa": C1["wall_young_Pa"],
            "rolling": True, "twisting": True, "steps_per_cycle_N": C1["steps_per_cycle_N"]}


DEFAULT_CACHE = ROOT / "results" / "specimens"
PREP = dict(procedure="studies.prepare.make_specimen", mu_compaction=0.1, target_Pa=C1["p0_Pa"],
            k0_on_mean_stress=True, axes=(False, False, True), local_damping=0.2)


def specimen_file(cache_dir, n, seed):
    h = hashlib.sha256(json.dumps({"C1": C1, "PREP": PREP}, sort_keys=True).encode()).hexdigest()[:8]
    return Path(cache_dir) / f"campaign1_n{n}_seed{seed}_{h}.npz"


def state_file(spec_path):
    p = Path(spec_path)
    return p.with_name(p.stem + ".engine_state.npz")


_atomic_savez = atomic_savez
_atomic_write_text = atomic_write_text


def state_to_arrays(st, prefix="state__"):
    return {prefix + k: np.asarray(v) for k, v in st.items()}


def arrays_to_state(arrs, prefix="state__"):
    st = {}
    for k, a in arrs.items():
        if not k.startswith(prefix):
            continue
        name = k[len(prefix):]
        a = np.asarray(a)
        if a.ndim == 0:
            st[name] = int(a) if name in STATE_INT_KEYS else float(a)
        else:
            st[name] = np.array(a)
    return st


def _spec_from_sim(sim, provenance):
    st = sim.get_state()
    act = (np.asarray(st["pair_flags"]) & 1).astype(bool)
    fl = np.asarray(st["pair_flags"])[act]
    flags = ((fl & 2) > 0) * specimen_io.FLAG_SLIDING + ((fl & 4) > 0) * specimen_io.FLAG_ROLLING_LIMIT
    ij = np.asarray(st["pair_ij"])[act]
    contacts = specimen_io.ContactHistory(
        i=ij[:, 0].astype(np.int64), j=ij[:, 1].astype(np.int64),
        shift=np.asarray(st["pair_image"])[act], ft_N=np.asarray(st["pair_tangential_force_N"])[act],
        mr_Nm=np.asarray(st["pair_rolling_moment_Nm"])[act], flags=flags)
    return specimen_io.Specimen(
        positions_m=np.asarray(sim.positions_m), radii_m=np.asarray(sim.radii_m),
        cell_H_m=np.asarray(sim.cell_H_m), velocities_m_per_s=np.asarray(sim.velocities_m_per_s),
        spins_rad_per_s=np.asarray(sim.spins_rad_per_s), stress_Pa=np.asarray(sim.stress_Pa()),
        material=_material_record(), contacts=contacts, provenance=provenance), st


def build_specimen(n, seed, threads=1, quiet=False):
    """K0-consolidated specimen at p' = 100 kPa (lateral strains zero, servo on p'), by
    studies.prepare.make_specimen (random cloud, isotropic compaction with mu = 0.1 to
    50 kPa, K0 stage with mu = 0.5 and mu_r = 0.35). Returns (Specimen, engine state)."""
    from studies import prepare
    t0 = time.perf_counter()
    sim, rec = prepare.make_specimen(
        n=int(n), diameter_m=C1["diameter_m"], young_Pa=C1["young_Pa"], density_kg_m3=C1["density_kg_m3"],
        mu=C1["mu"], mu_rolling=C1["mu_rolling"], restitution=C1["restitution"],
        mu_compaction=PREP["mu_compaction"], target_Pa=PREP["target_Pa"],
        k0_on_mean_stress=PREP["k0_on_mean_stress"], seed=int(seed), threads=int(threads),
        local_damping=PREP["local_damping"], quiet=quiet)
    rec = {k: v for k, v in rec.items() if k != "timestep"}
    s = sim.stress_Pa()
    rec.update(K0=float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])), p_Pa=float(np.trace(s) / 3),
               wall_time_s=time.perf_counter() - t0)
    prov = specimen_io.make_provenance(
        "campaign1 K0 specimen (studies.prepare.make_specimen, k0_on_mean_stress=True, "
        "axes=(False, False, True))", parameters={**rec, "prep": {k: v for k, v in PREP.items()}},
        seed=int(seed), engine_version=ee.__version__, timestep=sim.timestep_record)
    return _spec_from_sim(sim, prov)


def _specimen_module():
    from studies import specimen as S   # issue 4: target void ratio, exact engine-state sidecar
    return S


def target_specimen_file(cache_dir, mode, e, n, seed):
    """Where the target-e specimen lives. Quick mode: <cache>/quick/c1_e<e:.3f>_n<N>_s<seed>.npz,
    with the default cache the file of studies.specimen.quick_specimen(1, e, n, seed). Reference
    mode: <cache>/thesis/c1_e<e:g>_n<N>.npz (seed 0; _s<seed> appended otherwise), the names of
    the thesis-size specimens in results/specimens/README.md."""
    if mode == "quick":
        return Path(cache_dir) / "quick" / f"c1_e{float(e):.3f}_n{int(n)}_s{int(seed)}.npz"
    tail = "" if int(seed) == 0 else f"_s{int(seed)}"
    return Path(cache_dir) / "thesis" / f"c1_e{float(e):g}_n{int(n)}{tail}.npz"


def check_target_specimen(path, e, n, seed=None):
    """(Specimen, exact engine state, None) if `path` is a usable campaign-1 specimen at e
    (|e_specimen - e| <= 0.005, n particles, the seed if given, made by the current procedure
    version and the current engine_ext build, with a verified engine-state sidecar);
    (None, None, reason) if not."""
    S = _specimen_module()
    p = Path(path)
    if not p.is_file():
        return None, None, "not made yet"
    try:
        spec = specimen_io.load_specimen(str(p))
    except specimen_io.SpecimenFileError as exc:
        return None, None, f"unreadable ({exc})"
    prov = spec.provenance or {}
    prm = prov.get("parameters") or {}
    if prm.get("procedure_version") != S.PROCEDURE_VERSION or int(prm.get("campaign", 0)) != 1 or prm.get("poly"):
        return None, None, (f"made by another procedure (campaign {prm.get('campaign')}, version "
                            f"{prm.get('procedure_version')}, current {S.PROCEDURE_VERSION})")
    if prm.get("engine_build") != S.engine_fingerprint():
        return None, None, (f"made by another engine build ({prm.get('engine_build')}; current "
                            f"{S.engine_fingerprint()})")
    if len(spec.radii_m) != int(n):
        return None, None, f"{len(spec.radii_m)} particles, not {n}"
    if seed is not None and prov.get("seed") != int(seed):
        return None, None, f"seed {prov.get('seed')}, not {seed}"
    e_spec = specimen_void_ratio(spec)
    if abs(e_spec - float(e)) > E_TOLERANCE:
        return None, None, f"e = {e_spec:.4f} is not within {E_TOLERANCE} of {float(e):g}"
    rec = prov.get("engine_state")
    if not rec:
        return None, None, "no engine-state sidecar recorded"
    try:
        state, _ = S.read_state_file(S.state_path_for(p), expect_sha256=rec["sha256"])
    except specimen_io.SpecimenFileError as exc:
        return None, None, f"engine-state sidecar unusable ({exc})"
    if state["positions_m"].shape != spec.positions_m.shape or \
            state["positions_m"].tobytes() != spec.positions_m.tobytes():
        return None, None, "engine-state positions differ from the specimen's"
    return spec, state, None


class _TrialCache:
    """studies.specimen keeps its search trials in module-level folders (results/specimens/trials,
    results/tmp/specimen_trials, or STUDIES_SPECIMEN_CACHE); a --cache other than the default
    moves them to <cache>/trials and <cache>/states for the build, as STUDIES_SPECIMEN_CACHE does
    (the tests' tiny specimens stay out of the committed trial logs)."""

    def __init__(self, cache_dir):
        self.cache = Path(cache_dir).resolve()

    def __enter__(self):
        S = _specimen_module()
        self.old = S.TRIAL_LOG_DIR, S.TRIAL_STATE_DIR
        if self.cache != DEFAULT_CACHE.resolve():
            S.TRIAL_LOG_DIR, S.TRIAL_STATE_DIR = self.cache / "trials", self.cache / "states"
        return self

    def __exit__(self, *exc):
        S = _specimen_module()
        S.TRIAL_LOG_DIR, S.TRIAL_STATE_DIR = self.old
        return False


def _lock_path(p):
    h = hashlib.sha256(str(Path(p).resolve()).encode()).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / f"campaign1_specimen_{h}.lock"


def target_specimen(e, mode="quick", n=None, seed=SPECIMEN_SEED, cache_dir=None, threads=1, quiet=False):
    """(path, Specimen, exact engine state) of the campaign-1 specimen at void ratio e (within 0.005):
    reused when check_target_specimen accepts it, otherwise made (studies.specimen: K0
    compaction with the compaction friction searched for e, hold at the study friction) and
    saved with its sidecar. Quick mode: 2000 particles, the file of
    studies.specimen.quick_specimen(1, e, 2000, 0); reference mode: the thesis's size
    (16,672 at e = 0.79, 17,053 at e = 0.75), results/specimens/thesis/c1_e0.79_n16672.npz
    and c1_e0.75_n17053.npz. Builds are serialised by a lock file, since
    yade-batch starts jobs at once; a target outside the reachable range raises
    studies.specimen.TargetUnreachable (a ValueError with the measured range)."""
    S = _specimen_module()
    cache_dir = Path(cache_dir or DEFAULT_CACHE)
    if n is None:
        n = QUICK["n_particles"] if mode == "quick" else REFERENCE_N[min(REFERENCE_N, key=lambda x: abs(x - e))]
    p = target_specimen_file(cache_dir, mode, e, n, seed)
    spec, state, why = check_target_specimen(p, e, n, seed)
    if spec is not None:
        return p, spec, state
    p.parent.mkdir(parents=True, exist_ok=True)
    with _FileLock(_lock_path(p)):
        spec, state, why = check_target_specimen(p, e, n, seed)   # another job may have made it meanwhile
        if spec is not None:
            return p, spec, state
        log(f"[specimen] {p}: {why}; making a {n}-particle campaign-1 specimen at e = {float(e):g} "
            f"(seed {seed}, studies.specimen)", quiet)
        t0 = time.perf_counter()
        with _TrialCache(cache_dir):
            if not p.exists() and p.resolve() == (S.RESULTS_DIR / "quick" / p.name).resolve():
                S.quick_specimen(1, float(e), n=int(n), seed=int(seed), threads=int(threads), quiet=quiet)
            else:   # same call as quick_specimen, into this folder (or over a file it would keep)
                S.build(1, float(e), int(n), p, report=str(p.with_suffix(".report.json")), seed=int(seed),
                        threads=int(threads), quiet=quiet)
        spec, state, why = check_target_specimen(p, e, n, seed)
        if spec is None:
            raise RuntimeError(f"{p}: the specimen just made is not usable: {why}")
        log(f"[specimen] saved {p}: e = {specimen_void_ratio(spec):.4f} ({time.perf_counter() - t0:.0f} s)", quiet)
        return p, spec, state


def load_or_build_specimen(cache_dir, n, seed, threads=1, quiet=False, specimen_path=None, e=None, mode="quick"):
    """(Specimen, engine state or None, path).
    - specimen_path: that dem-specimen file, with its exact engine state when a sidecar that
      belongs to it is there (either format below), else None (the run transfers the contact
      history from the file).
    - e given: the target-e specimen of `target_specimen` (n particles, default by mode).
    - e None: the earlier specimen without void-ratio control (studies.prepare.make_specimen:
      compaction with mu = 0.1, K0 servo on p'), cache_dir/campaign1_n<N>_seed<S>_<hash>.npz with
      the sidecar <stem>.engine_state.npz = sim.get_state(); made on first use."""
    if specimen_path:
        p = Path(specimen_path)
        spec = specimen_io.load_specimen(str(p))
        return spec, _load_state_sidecar(p, spec), p
    if e is not None:
        p, spec, st = target_specimen(e, mode, n, seed, cache_dir, threads, quiet)
        return spec, st, p
    p = specimen_file(cache_dir, n, seed)
    if p.exists() and state_file(p).exists():
        spec = specimen_io.load_specimen(str(p))
        return spec, _load_state_sidecar(p, spec), p
    p.parent.mkdir(parents=True, exist_ok=True)
    # one generator at a time (yade-batch starts several jobs at once on the same cache)
    with _FileLock(p.with_name(p.name + ".lock")):
        if p.exists() and state_file(p).exists():
            spec = specimen_io.load_specimen(str(p))
            return spec, _load_state_sidecar(p, spec), p
        log(f"[specimen] generating {n} particles (seed {seed}) -> {p}", quiet)
        spec, st = build_specimen(n, seed, threads, quiet)
        spec.save(str(p))
        chk = specimen_io.read_meta(str(p))["checksum"]["hexdigest"]
        _atomic_savez(state_file(p), {**state_to_arrays(st), "specimen_sha256": np.array(chk)})
        log(f"[specimen] saved {p} (e = {spec.summary()['void_ratio']:.4f})", quiet)
        return spec, st, p


class _FileLock:
    """Exclusive advisory lock (fcntl.flock) on a lock file, released on exit."""

    def __init__(self, path):
        self.path = str(path)

    def __enter__(self):
        import fcntl
        self.fh = open(self.path, "a")
        fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        import fcntl
        fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
        self.fh.close()
        return False


def _load_state_sidecar(p, spec):
    """The exact engine state next to specimen file p, or None (with a warning if one is there
    but does not belong to it). Two formats: studies.specimen's (digest recorded in
    provenance['engine_state'], verified by studies.specimen.read_state_file) and this module's
    earlier one (arrays state__* plus specimen_sha256 = the specimen's checksum)."""
    rec = (spec.provenance or {}).get("engine_state")
    if rec:
        S = _specimen_module()
        cands = [S.state_path_for(p), Path(p).with_name(rec.get("file", ""))]
        sp = next((c for c in cands if c.is_file()), None)
        if sp is None:
            warnings.warn(f"{p}: engine-state sidecar {rec.get('file')} not found; contact history taken "
                          f"from the specimen file")
            return None
        try:
            st, _ = S.read_state_file(sp, expect_sha256=rec["sha256"])
        except specimen_io.SpecimenFileError as exc:
            warnings.warn(f"{exc}; contact history taken from the specimen file")
            return None
        if st["positions_m"].shape != spec.positions_m.shape or not np.array_equal(st["positions_m"],
                                                                                     spec.positions_m):
            warnings.warn(f"{sp}: positions differ from the specimen; ignored")
            return None
        return st
    sp = state_file(p)
    if not sp.exists():
        return None
    with np.load(str(sp), allow_pickle=False) as z:
        arrs = {k: np.array(z[k]) for k in z.files}
    chk = specimen_io.read_meta(str(p))["checksum"]["hexdigest"]
    if str(arrs.get("specimen_sha256", "")) != chk:
        warnings.warn(f"{sp}: engine state belongs to another specimen file; ignored")
        return None
    st = arrays_to_state(arrs)
    if st["positions_m"].shape != spec.positions_m.shape or not np.array_equal(st["positions_m"], spec.positions_m):
        warnings.warn(f"{sp}: positions differ from the specimen; ignored")
        return None
    return st


def specimen_void_ratio(spec):
    return float(spec.summary()["void_ratio"])


def make_simulation(spec, state, threads=1):
    """Engine simulation for the cyclic stage: the specimen, the campaign-1 law, no local
    damping, no gravity. With the engine state: exact contact history, time, step count,
    accumulators and energy totals reset to zero (the path starts at t = 0). Without it
    (a specimen from elsewhere): contact history transferred from the specimen's contact
    table (tangential force, rolling moment, flags) onto the rebuilt pair list."""
    opt = ee.options(rolling=True, twisting=True, local_damping=0.0, threads=int(threads))
    sim = ee.simulation(spec.positions_m, spec.radii_m, spec.cell_H_m, material=_material(), options=opt,
                        steps_per_cycle_N=C1["steps_per_cycle_N"])
    if state is None:
        state = _state_from_specimen(sim, spec)
    st = dict(state)
    st["time_s"] = 0.0
    st["step_count"] = 0
    st["acc_scalars"] = np.zeros(3)
    st["acc_strain"] = np.zeros((3, 3))
    st["acc_last_increment"] = np.zeros((3, 3))
    st["acc_last_stress_Pa"] = np.zeros((3, 3))
    st["energy_totals"] = np.zeros(6)
    sim.set_state(st)
    return sim


def _state_from_specimen(sim, spec):
    st = sim.get_state()
    st["velocities_m_per_s"] = spec.velocities_m_per_s.copy()
    st["spins_rad_per_s"] = spec.spins_rad_per_s.copy()
    c = spec.contacts
    if len(c) == 0:
        return st
    ij = np.asarray(st["pair_ij"])
    img = np.asarray(st["pair_image"])
    index = {(int(a), int(b), *map(int, k)): p for p, (a, b, k) in enumerate(zip(ij[:, 0], ij[:, 1], img))}
    ft = np.array(st["pair_tangential_force_N"])
    mr = np.array(st["pair_rolling_moment_Nm"])
    fl = np.array(st["pair_flags"])
    miss = 0
    for r in range(len(c)):
        i, j, k = int(c.i[r]), int(c.j[r]), tuple(int(x) for x in c.shift[r])
        p, sign = index.get((i, j, *k)), 1.0
        if p is None:
            p, sign = index.get((j, i, *(-x for x in k))), -1.0
        if p is None:
            miss += 1
            continue
        ft[p], mr[p] = sign * c.ft_N[r], sign * c.mr_Nm[r]
        fl[p] = 1 | (2 if c.flags[r] & specimen_io.FLAG_SLIDING else 0) | \
            (4 if c.flags[r] & specimen_io.FLAG_ROLLING_LIMIT else 0)
    if miss:
        warnings.warn(f"{miss} of {len(c)} specimen contacts have no pair in the rebuilt list; history dropped")
    st["pair_tangential_force_N"], st["pair_rolling_moment_Nm"], st["pair_flags"] = ft, mr, fl
    return st


# ======================================================================================
# Measures
# ======================================================================================


def principal_values_desc(M):
    return np.sort(np.linalg.eigvalsh(0.5 * (M + M.T)))[::-1]


def deviator_fabric(phi):
    a, b, c = phi
    return math.sqrt(((a - b) ** 2 + (b - c) ** 2 + (c - a) ** 2) / 2.0)


def von_mises(s):
    return math.sqrt(0.5 * ((s[0, 0] - s[1, 1]) ** 2 + (s[1, 1] - s[2, 2]) ** 2 + (s[2, 2] - s[0, 0]) ** 2
                            + 6.0 * (s[0, 1] ** 2 + s[1, 2] ** 2 + s[2, 0] ** 2)))


def shear_rate_of(L):
    w = np.linalg.eigvalsh(0.5 * (L + L.T))
    return float(w[-1] - w[0])


def measure_row(sim, H0_inv, p0_Pa, frequency_hz):
    s = np.asarray(sim.stress_Pa())
    s = 0.5 * (s + s.T)
    p = float(np.trace(s) / 3.0)
    sp = principal_values_desc(s)
    cs = sim.contact_stats()
    phi = principal_values_desc(np.asarray(cs["fabric"]))
    F = np.asarray(sim.cell_H_m) @ H0_inv
    acc = sim.accumulators()
    n = float(cs["n_particles"])
    rate = shear_rate_of(np.asarray(sim.velocity_gradient_per_s))
    I = rate * C1["diameter_m"] * math.sqrt(C1["density_kg_m3"] / p) if p > 0 else float("inf")
    t = float(sim.time_s)
    row = [t, t * frequency_hz, float(sim.step_count),
           s[0, 0] / 1e3, s[1, 1] / 1e3, s[2, 2] / 1e3, s[0, 1] / 1e3, s[1, 2] / 1e3, s[2, 0] / 1e3,
           p / 1e3, (sp[0] - sp[2]) / 1e3, (s[2, 2] - 0.5 * (s[0, 0] + s[1, 1])) / 1e3,
           (s[0, 0] + s[1, 1]) / (2 * s[2, 2]) if s[2, 2] != 0 else float("nan"),
           1.0 - p / p0_Pa, von_mises(s) / 1e3,
           0.0 - math.log(F[0, 0]), 0.0 - math.log(F[1, 1]), 0.0 - math.log(F[2, 2]), F[1, 0], F[1, 2], F[0, 2],
           float(acc["eqv_strain"]), float(acc["work_per_volume_Pa"]), float(acc["work_per_volume_Pa"]) / p0_Pa,
           float(cs["Z"]), float(cs["Zm"]), cs["n0"] / n, cs["n1"] / n,
           float(cs["sliding_fraction"]), float(cs["rolling_limit_fraction"]),
           deviator_fabric(phi) if cs["n_contacts"] else 0.0, phi[0], phi[1], phi[2], I,
           float(cs["mean_overlap_ratio"]), float(cs["max_overlap_ratio"]), float(cs["n_contacts"])]
    return row


def rose_data(sim):
    """Contact normals projected on the xy, yz and zx planes, 10-degree bins over [0, 180)
    (a normal n and -n are the same contact direction): per bin the share of contacts and
    the mean projected normal force |F_n| * |n_proj| (N). Plane 'xy': angle from +x towards
    +y; 'yz': from +y towards +z; 'zx': from +z towards +x."""
    c = sim.contacts()
    n = np.asarray(c["normal"]).reshape(-1, 3)
    fn = np.asarray(c["normal_force_N"]).reshape(-1)
    nb = int(round(180.0 / ROSE_BIN_DEG))
    out = {"n_contacts": int(len(fn)), "bin_edges_deg": [ROSE_BIN_DEG * k for k in range(nb + 1)]}
    for name, (a, b) in ROSE_PLANES.items():
        u, v = n[:, a], n[:, b]
        ang = np.degrees(np.arctan2(v, u)) % 180.0
        proj = np.hypot(u, v)
        idx = np.minimum((ang // ROSE_BIN_DEG).astype(int), nb - 1)
        cnt = np.bincount(idx, minlength=nb).astype(float)
        fsum = np.bincount(idx, weights=fn * proj, minlength=nb)
        out[name] = {"share": (cnt / max(len(fn), 1)).tolist(),
                     "mean_projected_normal_force_N": np.where(cnt > 0, fsum / np.maximum(cnt, 1), 0.0).tolist()}
    return out


# ======================================================================================
# Run configuration
# ======================================================================================


def path_label(key, e_label):
    return f"{key}_e{float(e_label):g}"


def run_config(key, e_label, mode="quick", frequency_hz=None, cycles=None, n=None, seed=SPECIMEN_SEED,
               threads=1, gamma_sh=GAMMA_SH, ramp_cycles=RAMP_CYCLES, liquefaction_p_Pa=LIQUEFACTION_P_PA,
               outputs_per_cycle=None, output_interval_s=None, checkpoint_every=None,
               max_time_s=None, max_wall_s=None, cache_dir=None, specimen=None):
    """Validated configuration of one path run; raises ValueError (with the numbers) for an
    unknown path, a negative amplitude or a frequency over the inertial limit."""
    key = canonical_path(key)
    amp = path_amplitudes(key, gamma_sh)
    if mode not in ("quick", "reference"):
        raise ValueError(f"mode must be 'quick' or 'reference', got {mode!r}")
    e_label = float(e_label)
    if not (0.0 < e_label < 5.0):
        raise ValueError(f"e (void ratio label) must be in (0, 5), got {e_label!r}")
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
    return dict(path=key, family=path_family(key), e_label=e_label, mode=mode, amplitudes=amp,
                phases_rad=path_phases(amp), gamma_sh=float(gamma_sh), frequency_hz=float(frequency_hz),
                frequency_scaling=scaling, peak_shear_rate_per_s=rate, I_at_100kPa_full_amplitude=I,
                ramp_cycles=float(ramp_cycles), liquefaction_p_Pa=float(liquefaction_p_Pa),
                max_cycles=cycles, max_time_s=None if max_time_s is None else float(max_time_s),
                max_wall_s=None if max_wall_s is None else float(max_wall_s),
                output_interval_s=float(output_interval_s), checkpoint_every_cycles=checkpoint_every,
                n_particles=n, seed=int(seed), threads=int(threads),
                cache_dir=str(cache_dir or DEFAULT_CACHE),
                specimen=None if specimen is None else str(specimen), label=path_label(key, e_label))


_IDENTITY_KEYS = ("path", "amplitudes", "phases_rad", "frequency_hz", "ramp_cycles", "liquefaction_p_Pa",
                  "output_interval_s", "n_particles", "seed", "threads", "mode", "e_label")


def config_identity(cfg, specimen_sha):
    d = {k: cfg[k] for k in _IDENTITY_KEYS}
    d["specimen_sha256"] = specimen_sha
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


# ======================================================================================
# One path run
# ======================================================================================


class PTTracker:
    """Phase transformation (operational definition, documented in the README): the first
    output, with ESRR > 0.1, at which p' has risen by more than 1 % of p'0 over the last
    eighth of a cycle while q/p' also rose (undrained dilative turn). Until then the
    running maximum of I is 'max_inertial_number' (before PT)."""

    def __init__(self, outputs_per_cycle):
        self.window = max(1, int(round(outputs_per_cycle / 8.0)))
        self.pt_index = None
        self.max_I_before = 0.0
        self.max_I_all = 0.0

    def update(self, rows, k, p0_kPa, liquefaction_kPa):
        r = rows[k]
        I = r[COL["I"]]
        if r[COL["p_kPa"]] > liquefaction_kPa and math.isfinite(I):
            self.max_I_all = max(self.max_I_all, I)
            if self.pt_index is None:
                self.max_I_before = max(self.max_I_before, I)
        if self.pt_index is None and k >= self.window:
            a = rows[k - self.window]
            pa, pb = a[COL["p_kPa"]], r[COL["p_kPa"]]
            if r[COL["ESRR"]] > 0.1 and pb - pa > 0.01 * p0_kPa and pa > 0 and pb > 0 \
                    and r[COL["q_kPa"]] / pb > a[COL["q_kPa"]] / pa:
                self.pt_index = k

    def to_json(self):
        return dict(window=self.window, pt_index=self.pt_index, max_I_before=self.max_I_before,
                    max_I_all=self.max_I_all)

    @classmethod
    def from_json(cls, d, outputs_per_cycle):
        t = cls(outputs_per_cycle)
        t.window, t.pt_index = d["window"], d["pt_index"]
        t.max_I_before, t.max_I_all = d["max_I_before"], d["max_I_all"]
        return t


def _csv_header(cfg, p0_Pa, e_spec=None, n=None):
    lines = ["# campaign 1 time series: " + cfg["label"],
             "# units SI unless the column name says kPa; stresses and normal strains COMPRESSION-POSITIVE;",
             "# shear strains gamma = displacement-gradient components (docs/CONVENTIONS.md).",
             f"# path {cfg['path']}, amplitudes {json.dumps(cfg['amplitudes'])}, phases {json.dumps(cfg['phases_rad'])},"
             f" f = {cfg['frequency_hz']:g} Hz, ramp {cfg['ramp_cycles']:g} cycles, p'0 = {p0_Pa / 1e3:.6g} kPa",
             f"# specimen: N = {n}, e = {e_spec if e_spec is None else round(e_spec, 5)} (label e = "
             f"{cfg['e_label']:g}); output interval {cfg['output_interval_s']:.6g} s",
             "# columns (name [unit]: meaning):"]
    for n, u, d in COLUMNS:
        lines.append(f"#   {n} [{u}]: {d}")
    lines.append(",".join(COLUMN_NAMES))
    return "\n".join(lines) + "\n"


def _fmt_row(r):
    return ",".join(repr(float(x)) for x in r)


def _checkpoint_path(outdir):
    return Path(outdir) / "checkpoint.npz"


def write_checkpoint(outdir, sim, rows, meta):
    arrays = state_to_arrays(sim.get_state())
    arrays["rows"] = np.asarray(rows, dtype=float).reshape(-1, len(COLUMN_NAMES))
    arrays["meta_json"] = np.array(json.dumps(meta, sort_keys=True))
    _atomic_savez(_checkpoint_path(outdir), arrays)


def read_checkpoint(outdir):
    with np.load(str(_checkpoint_path(outdir)), allow_pickle=False) as z:
        arrs = {k: np.array(z[k]) for k in z.files}
    return arrays_to_state(arrs), arrs["rows"].tolist(), json.loads(str(arrs["meta_json"]))


def run_path(cfg, out_root, resume="auto", figures=True, quiet=False, bridge=None, progress_every=1.0):
    """Runs one path (cfg from run_config) into out_root/<label>/; returns the summary dict."""
    outdir = Path(out_root) / cfg["label"]
    outdir.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    # the specimen: --specimen FILE as given, otherwise the target-e specimen (made on first use)
    spec, state0, spec_path = load_or_build_specimen(cfg["cache_dir"], cfg["n_particles"], cfg["seed"],
                                                     cfg["threads"], quiet, cfg["specimen"],
                                                     e=cfg["e_label"], mode=cfg["mode"])
    spec_sha = specimen_io.read_meta(str(spec_path))["checksum"]["hexdigest"]
    ident = config_identity(cfg, spec_sha)
    e_spec = specimen_void_ratio(spec)
    warn_e = None
    if abs(e_spec - cfg["e_label"]) > E_TOLERANCE:   # only possible with --specimen FILE
        warn_e = (f"the specimen's void ratio e = {e_spec:.4f} ({spec_path.name}) differs from the requested "
                  f"e = {cfg['e_label']:g} by {abs(e_spec - cfg['e_label']):.4f} (> {E_TOLERANCE:g}): e = "
                  f"{cfg['e_label']:g} is only a label of this run")
        log("[warning] " + warn_e, quiet)

    sim = make_simulation(spec, state0, cfg["threads"])
    H0 = np.asarray(sim.cell_H_m).copy()
    p0_Pa = float(np.trace(np.asarray(sim.stress_Pa())) / 3.0)
    f = cfg["frequency_hz"]
    dt = float(sim.dt_s)
    T_out = cfg["output_interval_s"]
    outputs_per_cycle = 1.0 / (T_out * f)
    n_out_cycles = int(math.ceil(cfg["max_cycles"] * outputs_per_cycle - 1e-9))
    n_out_max = n_out_cycles
    if cfg["max_time_s"] is not None:
        n_out_max = min(n_out_max, int(math.ceil(cfg["max_time_s"] / T_out - 1e-9)))
    rose_at = {int(round(c * outputs_per_cycle)): c for c in ROSE_CYCLES}
    ckpt_every_out = max(1, int(round(cfg["checkpoint_every_cycles"] * outputs_per_cycle)))
    csv_path = outdir / "timeseries.csv"
    for stale in outdir.glob(".*.tmp"):   # temp files of a write cut short by a kill
        try:
            stale.unlink()
        except OSError:
            pass

    rows, roses, k, wall_before = [], {}, 0, 0.0
    pt = PTTracker(outputs_per_cycle)
    resumed_from = None
    ck = _checkpoint_path(outdir)
    if ck.exists() and resume != "never":
        st, rows, meta = read_checkpoint(outdir)
        if meta.get("identity") != ident:
            raise ValueError(f"{ck}: checkpoint of another configuration (path, amplitudes, frequency, "
                             f"specimen, seed, threads or output interval differ); use --fresh to start over")
        sim.set_state(st)
        H0 = np.asarray(meta["H0"], dtype=float)
        p0_Pa = float(meta["p0_Pa"])
        k = int(meta["k"])
        roses = meta["roses"]
        pt = PTTracker.from_json(meta["pt"], outputs_per_cycle)
        wall_before = float(meta["wall_time_s"])
        resumed_from = dict(k=k, cycle=k / outputs_per_cycle, step=int(sim.step_count))
        log(f"[{cfg['label']}] resuming from checkpoint at cycle {k / outputs_per_cycle:.3f} "
            f"(step {sim.step_count})", quiet)
    elif resume == "always":
        raise ValueError(f"--resume: no checkpoint in {outdir}")
    else:
        for old in ("summary.json", "final_state.npz"):
            if (outdir / old).exists():
                (outdir / old).unlink()
    H0_inv = np.linalg.inv(H0)
    sim.set_strain_path(make_strain_path(cfg["amplitudes"], f, cfg["ramp_cycles"], 0.0, cfg["liquefaction_p_Pa"]))
    with open(csv_path, "w", encoding="utf-8") as fh:
        fh.write(_csv_header(cfg, p0_Pa, e_spec, int(sim.n_particles)))
        for r in rows:
            fh.write(_fmt_row(r) + "\n")
    csv = open(csv_path, "a", encoding="utf-8")

    def meta_now():
        return dict(version=CHECKPOINT_VERSION, identity=ident, k=k, H0=H0.tolist(), p0_Pa=p0_Pa,
                    roses=roses, pt=pt.to_json(), wall_time_s=wall_before + time.perf_counter() - t_run0,
                    config=cfg)

    if k == 0:
        rows.append(measure_row(sim, H0_inv, p0_Pa, f))
        csv.write(_fmt_row(rows[-1]) + "\n")
        roses["0"] = dict(cycle=0.0, t_s=0.0, **rose_data(sim))
    t_run0 = time.perf_counter()
    stop = "steps_done"
    steps_since, t_prog, next_prog = 0, time.perf_counter(), (math.floor(k / outputs_per_cycle / progress_every)
                                                             + 1) * progress_every
    log(f"[{cfg['label']}] f = {f:g} Hz, dt = {dt:.4g} s, {1.0 / (f * dt):.0f} steps/cycle, output every "
        f"{T_out:.4g} s ({outputs_per_cycle:.4g}/cycle), up to {cfg['max_cycles']:g} cycles, "
        f"N = {sim.n_particles}, e = {e_spec:.4f}, p'0 = {p0_Pa / 1e3:.3f} kPa", quiet)
    bridge_ok = bridge is not None
    t_ckpt = time.perf_counter()
    while k < n_out_max:
        target = int(round((k + 1) * T_out / dt))
        n = target - int(sim.step_count)
        if n > 0:
            done, stop = sim.run(n)
            steps_since += done
        else:
            stop = "steps_done"
        k += 1
        rows.append(measure_row(sim, H0_inv, p0_Pa, f))
        csv.write(_fmt_row(rows[-1]) + "\n")
        pt.update(rows, len(rows) - 1, p0_Pa / 1e3, cfg["liquefaction_p_Pa"] / 1e3)
        if k in rose_at and str(k) not in roses and stop == "steps_done":
            roses[str(k)] = dict(cycle=rose_at[k], t_s=float(sim.time_s), **rose_data(sim))
        if bridge_ok:
            try:
                bridge(sim)
            except Exception as exc:  # the bridge is optional: report once and go on without it
                log(f"[yade] bridge failed ({type(exc).__name__}: {exc}); no more O.bodies updates", quiet)
                bridge_ok = False
        cyc = float(sim.time_s) * f
        if stop != "steps_done":
            break
        if cyc >= next_prog - 0.5 / outputs_per_cycle or k == n_out_max:
            now = time.perf_counter()
            sps = steps_since / max(now - t_prog, 1e-9)
            left = (n_out_max - k) * T_out / dt / max(sps, 1e-9)
            r = rows[-1]
            log(f"[{cfg['label']}] cycle {cyc:7.3f}  p' = {r[COL['p_kPa']]:10.4f} kPa  ESRR = {r[COL['ESRR']]:.4f}"
                f"  Z = {r[COL['Z']]:.3f}  I = {r[COL['I']]:.2e}  {sps:8.0f} steps/s  time left <= "
                f"{_hms(left)}", quiet)
            steps_since, t_prog = 0, now
            next_prog += progress_every
        if k < n_out_max and (k % ckpt_every_out == 0 or time.perf_counter() - t_ckpt > CHECKPOINT_WALL_S):
            csv.flush()
            write_checkpoint(outdir, sim, rows, meta_now())
            t_ckpt = time.perf_counter()
        if cfg["max_wall_s"] is not None and wall_before + time.perf_counter() - t_run0 > cfg["max_wall_s"]:
            csv.flush()
            write_checkpoint(outdir, sim, rows, meta_now())
            stop = "max_wall_time"
            break
    else:
        stop = "max_time" if n_out_max < n_out_cycles else "max_cycles"
    csv.close()
    wall = wall_before + time.perf_counter() - t_run0
    if stop == "max_wall_time":
        log(f"[{cfg['label']}] wall-clock limit reached: checkpoint kept, rerun to resume", quiet)
    roses["final"] = dict(cycle=float(sim.time_s) * f, t_s=float(sim.time_s), **rose_data(sim))
    if stop != "max_wall_time":
        _atomic_savez(outdir / "final_state.npz", state_to_arrays(sim.get_state()))
    summary = _summary(cfg, rows, pt, stop, p0_Pa, e_spec, warn_e, sim, wall, spec_path, spec_sha,
                       resumed_from, outputs_per_cycle, time.perf_counter() - t_wall0)
    _atomic_write_text(outdir / "summary.json", json.dumps(summary, indent=2, sort_keys=True, allow_nan=False))
    _write_rose(outdir, roses)
    if figures:
        try:
            make_figures(outdir, rows, roses, cfg)
        except Exception as exc:  # figures are a convenience; the data files are written
            log(f"[{cfg['label']}] figures failed: {type(exc).__name__}: {exc}", quiet)
    write_readme(outdir, cfg, summary)
    if stop != "max_wall_time" and ck.exists():
        ck.unlink()
    log(f"[{cfg['label']}] done: {stop}; liquefied = {summary['liquefied']}, cycles = "
        f"{summary['cycles_run']:.3f}, NDE = {summary['nde_final']:.4g}, wall {wall:.1f} s", quiet)
    return summary


def _hms(s):
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600:d}:{(s // 60) % 60:02d}:{s % 60:02d}"


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _summary(cfg, rows, pt, stop, p0_Pa, e_spec, warn_e, sim, wall, spec_path, spec_sha, resumed_from,
             outputs_per_cycle, wall_total):
    last = rows[-1]
    liq = stop == "liquefied"
    pt_row = rows[pt.pt_index] if pt.pt_index is not None else None
    steps = int(sim.step_count)
    return {
        "path": cfg["path"], "family": cfg["family"], "label": cfg["label"], "mode": cfg["mode"],
        "e": cfg["e_label"], "e_specimen": e_spec, "e_warning": warn_e,
        "liquefied": liq, "stop_reason": stop,
        "cycles_to_liquefaction": last[COL["cycle"]] if liq else None,
        "time_to_liquefaction_s": last[COL["t_s"]] if liq else None,
        "nde_at_liquefaction": last[COL["NDE"]] if liq else None,
        "eps_eqv_at_liquefaction": last[COL["eps_eqv"]] if liq else None,
        "z_at_liquefaction": last[COL["Z"]] if liq else None,
        "zm_at_liquefaction": _finite_or_none(last[COL["Zm"]]) if liq else None,
        "p_at_liquefaction_kPa": last[COL["p_kPa"]] if liq else None,
        "p_previous_output_kPa": rows[-2][COL["p_kPa"]] if liq and len(rows) > 1 else None,
        "z_previous_output": rows[-2][COL["Z"]] if liq and len(rows) > 1 else None,
        "cycle_previous_output": rows[-2][COL["cycle"]] if liq and len(rows) > 1 else None,
        "rnde": None, "rnde_reference": None,
        "cycles_run": last[COL["cycle"]], "nde_final": last[COL["NDE"]], "esrr_final": last[COL["ESRR"]],
        "eps_eqv_final": last[COL["eps_eqv"]], "min_p_kPa": min(r[COL["p_kPa"]] for r in rows),
        "zero_stress_reached": bool(min(r[COL["p_kPa"]] for r in rows) <= 0.0),
        "max_inertial_number": pt.max_I_before,
        "max_inertial_number_definition": "max of I (Eq. 3.32) over the outputs before phase transformation "
                                          "(see README); the whole run up to the stop if PT was not detected",
        "max_inertial_number_whole_run": pt.max_I_all,
        "phase_transformation": None if pt_row is None else {
            "cycle": pt_row[COL["cycle"]], "t_s": pt_row[COL["t_s"]], "p_kPa": pt_row[COL["p_kPa"]],
            "ESRR": pt_row[COL["ESRR"]], "I": pt_row[COL["I"]]},
        "frequency_hz": cfg["frequency_hz"], "frequency_scaling": cfg["frequency_scaling"],
        "peak_shear_rate_per_s_full_amplitude": cfg["peak_shear_rate_per_s"],
        "I_at_100kPa_full_amplitude": cfg["I_at_100kPa_full_amplitude"],
        "n_particles": int(sim.n_particles), "p0_kPa": p0_Pa / 1e3,
        "K0_initial": rows[0][COL["K0"]],
        "wall_time_s": wall, "wall_time_total_s": wall_total, "steps": steps,
        "steps_per_s": steps / wall if wall > 0 and resumed_from is None else None,
        "dt_s": float(sim.dt_s), "steps_per_cycle": 1.0 / (cfg["frequency_hz"] * float(sim.dt_s)),
        "outputs_per_cycle": outputs_per_cycle, "n_outputs": len(rows),
        "resumed_from": resumed_from,
        "seed": cfg["seed"], "specimen_file": str(spec_path), "specimen_sha256": spec_sha,
        "specimen_selected_by": ("--specimen" if cfg["specimen"] else
                                 f"e (target-e specimen, |e - e_specimen| <= {E_TOLERANCE:g})"),
        "parameters": {"particles": C1, "amplitudes": cfg["amplitudes"], "phases_rad": cfg["phases_rad"],
                       "gamma_sh": cfg["gamma_sh"], "ramp_cycles": cfg["ramp_cycles"],
                       "liquefaction_p_Pa": cfg["liquefaction_p_Pa"], "max_cycles": cfg["max_cycles"],
                       "max_time_s": cfg["max_time_s"], "output_interval_s": cfg["output_interval_s"],
                       "threads": cfg["threads"], "amplitude_rule": "studies.wavepaths.equal_strain_amplitudes",
                       "inertial_limit": I_LIMIT},
        "engine_version": ee.__version__,
        "conventions": "stresses and normal strains compression-positive; SI",
    }


def _write_rose(outdir, roses):
    _atomic_write_text(Path(outdir) / "rose.json", json.dumps(roses, indent=1, sort_keys=True))
    arrays = {}
    for tag, r in roses.items():
        for pl in ROSE_PLANES:
            arrays[f"{tag}__{pl}__share"] = np.asarray(r[pl]["share"])
            arrays[f"{tag}__{pl}__mean_projected_normal_force_N"] = np.asarray(r[pl]["mean_projected_normal_force_N"])
        arrays[f"{tag}__cycle"] = np.asarray(r["cycle"])
    arrays["bin_edges_deg"] = np.arange(0.0, 180.0 + ROSE_BIN_DEG / 2, ROSE_BIN_DEG)
    _atomic_savez(Path(outdir) / "rose.npz", arrays)


def update_rnde(out_root, quiet=False):
    """Fills 'rnde' = NDE / NDE(SHV, same e) in every summary.json under out_root whose SHV
    sibling liquefied; returns the number of summaries updated."""
    out_root = Path(out_root)
    sums = {}
    for p in sorted(out_root.glob("*/summary.json")):
        try:
            sums[p] = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
    shv = {s["e"]: s for s in sums.values() if s.get("path") == "SHV" and s.get("liquefied")}
    n = 0
    for p, s in sums.items():
        ref = shv.get(s.get("e"))
        val = None
        if ref is not None and s.get("liquefied") and ref.get("nde_at_liquefaction"):
            val = s["nde_at_liquefaction"] / ref["nde_at_liquefaction"]
        if val != s.get("rnde"):
            s["rnde"] = val
            s["rnde_reference"] = None if ref is None else ref["label"]
            _atomic_write_text(p, json.dumps(s, indent=2, sort_keys=True, allow_nan=False))
            n += 1
    return n


# ======================================================================================
# Figures and README
# ======================================================================================


def _fig(w=6.0, h=4.2, **kw):
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), **kw)


def make_figures(outdir, rows, roses, cfg):
    A = np.asarray(rows, dtype=float)
    c = {n: A[:, k] for n, k in COL.items()}
    outdir = Path(outdir)
    lab = cfg["label"]
    # 3-D stress path
    fig = _fig(7.0, 5.5)
    ax = fig.add_subplot(111, projection="3d")
    if cfg["family"] == "rayleigh":
        x, y, lx, ly = 0.5 * (c["szz_kPa"] - c["sxx_kPa"]), c["szx_kPa"], "(σz−σx)/2 [kPa]", "τzx [kPa]"
    else:
        x, y, lx, ly = c["sxy_kPa"], c["syz_kPa"], "τxy [kPa]", "τyz [kPa]"
    ax.plot(x, y, c["p_kPa"], "k-", lw=0.6)
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    ax.set_zlabel("p' [kPa]")
    ax.set_title(f"{lab}: 3-D stress path", fontsize=9)
    fig.savefig(outdir / "stress_path_3d.png", dpi=110)
    # ESRR vs eps*_eqv; von Mises vs p'; ESRR vs NDE
    for fname, xk, yk, xl, yl in (("esrr_vs_eqv.png", "eps_eqv", "ESRR", "ε*_eqv [-]", "ESRR = 1 − p'/p'0"),
                                  ("vonmises_vs_p.png", "p_kPa", "von_mises_kPa", "p' [kPa]", "von Mises [kPa]"),
                                  ("esrr_vs_nde.png", "NDE", "ESRR", "NDE = W/p'0 [-]", "ESRR")):
        fig = _fig()
        ax = fig.add_subplot(111)
        ax.plot(c[xk], c[yk], "k-", lw=0.7)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(lab, fontsize=9)
        ax.grid(alpha=0.3)
        fig.savefig(outdir / fname, dpi=110)
    # Z vs time and vs p'
    fig = _fig(9.0, 4.0)
    ax = fig.add_subplot(121)
    ax.plot(c["t_s"], c["Z"], "k-", lw=0.7, label="Z")
    ax.plot(c["t_s"], c["Zm"], "b-", lw=0.7, label="Zm")
    ax.axhline(2.0, color="r", lw=0.6, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("coordination number")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(122)
    pp = np.maximum(c["p_kPa"], 1e-7)
    ax.semilogx(pp, c["Z"], "k-", lw=0.7)
    ax.axhline(2.0, color="r", lw=0.6, ls=":")
    ax.set_xlabel("p' [kPa] (log)")
    ax.set_ylabel("Z")
    ax.grid(alpha=0.3, which="both")
    fig.suptitle(lab, fontsize=9)
    fig.savefig(outdir / "z_vs_time_and_p.png", dpi=110)
    # Phi_d vs time (quarter-cycle marks: zero and extreme strain positions)
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.plot(c["t_s"], c["Phi_d"], "k-", lw=0.7)
    cyc = c["cycle"]
    q = np.abs(cyc * 4 - np.round(cyc * 4)) < 0.5 / max(1.0, 1.0 / (cfg["output_interval_s"] * cfg["frequency_hz"]) / 4)
    even = (np.round(cyc * 4).astype(int) % 2 == 0)
    ax.plot(c["t_s"][q & even], c["Phi_d"][q & even], "bo", ms=2.5, label="zero strain (cycle k/2)")
    ax.plot(c["t_s"][q & ~even], c["Phi_d"][q & ~even], "r^", ms=2.5, label="extreme strain (cycle k/2+1/4)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("Φ_d (Eq. 2.10)")
    ax.legend(fontsize=7)
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3)
    fig.savefig(outdir / "phid_vs_time.png", dpi=110)
    # f_s (and f_r) vs time
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.plot(c["t_s"], c["f_s"], "k-", lw=0.7, label="f_s sliding")
    ax.plot(c["t_s"], c["f_r"], "g-", lw=0.7, label="f_r rolling limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("fraction of contacts")
    ax.legend(fontsize=8)
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3)
    fig.savefig(outdir / "fs_vs_time.png", dpi=110)
    # inertial number
    fig = _fig()
    ax = fig.add_subplot(111)
    I = np.where(np.isfinite(c["I"]), c["I"], np.nan)
    ax.semilogy(c["t_s"], np.maximum(I, 1e-12), "k-", lw=0.6)
    ax.axhline(I_LIMIT, color="r", lw=0.6, ls=":")
    ax.axhline(inertial.I_LIMIT_PT, color="r", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("I (Eq. 3.32)")
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(outdir / "inertial_vs_time.png", dpi=110)
    # rose diagrams
    tags = sorted([t for t in roses if t != "final"], key=lambda t: float(roses[t]["cycle"]))
    tags += ["final"] if "final" in roses else []
    nb = int(round(180.0 / ROSE_BIN_DEG))
    th = np.radians(np.arange(2 * nb) * ROSE_BIN_DEG + ROSE_BIN_DEG / 2)
    fig = _fig(2.2 * len(tags) + 1, 7.0, constrained_layout=True)
    for col, t in enumerate(tags):
        for row, pl in enumerate(ROSE_PLANES):
            ax = fig.add_subplot(3, len(tags), row * len(tags) + col + 1, projection="polar")
            sh = np.asarray(roses[t][pl]["share"])
            ax.bar(th, np.concatenate([sh, sh]), width=np.radians(ROSE_BIN_DEG), color="0.5", edgecolor="k", lw=0.3)
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            if row == 0:
                ax.set_title(f"{t}: c={roses[t]['cycle']:.2f}", fontsize=7)
            if col == 0:
                ax.set_ylabel(pl, fontsize=8)
    fig.suptitle(f"{lab}: contact-normal roses (share per 10° bin; plane xy from +x, yz from +y, zx from +z)",
                 fontsize=8)
    fig.savefig(outdir / "rose.png", dpi=100)


def write_readme(outdir, cfg, summary):
    cols = "\n".join(f"| `{n}` | {u} | {d} |" for n, u, d in COLUMNS)
    sc = cfg["frequency_scaling"]
    scal = ("" if sc is None else
            f"\nQuick-mode frequency: {sc['frequency_hz']:g} Hz ({sc['scale_vs_thesis']:g} x the thesis's 5 Hz); "
            f"rule: {sc['rule']}. Limiting path {sc['limiting_path']}: f_max = {sc['f_max_hz']:.4g} Hz; at "
            f"{sc['frequency_hz']:g} Hz its peak shear strain rate is {sc['peak_shear_rate_per_s']:.4g} 1/s, "
            f"I = {sc['I_at_100kPa']:.3e} at p' = 100 kPa.\n")
    text = f"""# Campaign 1 run: {cfg['label']}

Path **{cfg['path']}** at e = {cfg['e_label']:g} (specimen e = {summary['e_specimen']:.4f}, selected by
{summary['specimen_selected_by']}: `{summary['specimen_file']}`),
{cfg['mode']} mode, f = {cfg['frequency_hz']:g} Hz, amplitudes (fractions) {json.dumps(cfg['amplitudes'])},
phases {json.dumps(cfg['phases_rad'])} rad, ramp over {cfg['ramp_cycles']:g} cycles, stop at
p' < {cfg['liquefaction_p_Pa'] / 1e3:g} kPa or after {cfg['max_cycles']:g} cycles. Result: stop reason
**{summary['stop_reason']}**, liquefied = {summary['liquefied']}.
{'' if summary['e_warning'] is None else chr(10) + '**Note:** ' + summary['e_warning'] + '.' + chr(10)}{scal}
Written by `studies/campaign1.py`. Units SI unless a name says kPa. **Stresses and normal
strains are compression-positive.** Shear strains are displacement-gradient components
(γ_xy: u_y along x; γ_yz: u_y along z; γ_zx: u_x along z), relative to the consolidated cell.

## Files
| file | content |
|---|---|
| `timeseries.csv` | one row per output interval ({cfg['output_interval_s']:.4g} s), `#` header lines state units and conventions; columns below |
| `summary.json` | path, e, liquefied, cycles_to_liquefaction, nde_at_liquefaction, rnde (NDE / NDE of SHV at the same e; null until SHV has run alongside in the same --out), z_at_liquefaction, max_inertial_number, frequency_hz, n_particles, wall_time_s, parameters, seed, specimen file and checksum |
| `rose.json`, `rose.npz` | rose data: contact normals projected on the xy, yz, zx planes, 10° bins over [0°, 180°) (n and −n are one direction); per bin the share of contacts and the mean projected normal force (N). Snapshots: `0` (before loading), the outputs nearest cycles 0.25, 0.5, 0.75, 1 (1st cycle) and 10.25 … 11 (11th cycle), and `final`. npz keys `<snapshot>__<plane>__share`, `<snapshot>__<plane>__mean_projected_normal_force_N`, `<snapshot>__cycle`, `bin_edges_deg` |
| `final_state.npz` | the engine state at the end (`sim.get_state()`, keys `state__*`); absent after a wall-clock stop |
| `checkpoint.npz` | only while a run is unfinished: engine state, time-series rows, controller and run parameters; a rerun resumes from it |
| `stress_path_3d.png` | 3-D stress path: (τxy, τyz, p') for SH/Love, ((σz−σx)/2, τzx, p') for Rayleigh |
| `esrr_vs_eqv.png`, `vonmises_vs_p.png`, `esrr_vs_nde.png` | ESRR vs ε*_eqv; von Mises vs p'; ESRR vs NDE |
| `z_vs_time_and_p.png` | Z and Zm vs time; Z vs p' (log) |
| `phid_vs_time.png` | Φ_d vs time, with the zero-strain and extreme-strain positions marked |
| `fs_vs_time.png` | f_s and f_r vs time |
| `inertial_vs_time.png` | inertial number vs time with the 1e-3 and 2.5e-3 limits |
| `rose.png` | rose diagrams (share of contacts) per snapshot and plane |

## Time-series columns
| name | unit | meaning |
|---|---|---|
{cols}

## Definitions
- p'0 is the mean stress of the consolidated specimen when the path starts.
- Liquefaction: the engine checks p' every step (after the first quarter cycle); the last row is
  the state at that step, so `cycles_to_liquefaction` is exact to one step.
- Inertial number: I = γ̇·d·√(ρ/p') (Eq. 3.32) with γ̇ = D1 − D3 of the cell's strain rate at the
  output time. `max_inertial_number` is its maximum over the outputs before phase
  transformation, taken here as the first output with ESRR > 0.1 at which p' rose by more than
  1 % of p'0 over the last eighth of a cycle while q/p' also rose (undrained dilative turn);
  the maximum over the whole run (up to liquefaction) is `max_inertial_number_whole_run`.
- W: the engine's trapezoidal sum of σ':Δε over every step, from the start of the path.
- RNDE = NDE(path) / NDE(SHV) at the same e, both at initial liquefaction.
"""
    _atomic_write_text(Path(outdir) / "README.md", text)


# ======================================================================================
# Command line (plain python and YADE)
# ======================================================================================


def in_yade():
    """True inside YADE's interpreter (yade -x, yade-batch): the yade module is loaded and
    the builtin O exists. From plain python, yade is not imported here."""
    import builtins
    return "yade" in sys.modules and hasattr(builtins, "O")


def build_parser(family=None):
    prog = {"sh": "studies/sh.py", "love": "studies/love.py", "rayleigh": "studies/rayleigh.py"}.get(family,
                                                                                                   "campaign1")
    ap = argparse.ArgumentParser(prog=prog, description="Campaign 1: liquefaction under SH-, Love- and "
                                 "Rayleigh-wave strain paths (thesis ch. 4). Quick mode by default.")
    m = ap.add_mutually_exclusive_group()
    m.add_argument("--quick", dest="mode", action="store_const", const="quick", help="small specimen, scaled "
                   "frequency (default)")
    m.add_argument("--reference", dest="mode", action="store_const", const="reference",
                   help="thesis specimen size (16,672 / 17,053 particles), 5 Hz, output every 0.002 s")
    ap.set_defaults(mode="quick")
    ap.add_argument("--paths", nargs="+", metavar="NAME", help="any of " + ", ".join(PATH_KEYS))
    if family in (None, "rayleigh"):
        ap.add_argument("--rsn", nargs="+", type=float, metavar="RSN", help="Rayleigh paths by RSN "
                        "(default 0 0.25 1 4 for rayleigh.py)")
    if family in (None, "love"):
        ap.add_argument("--ar", nargs="+", type=float, metavar="AR", help="Love paths by AR (default 0.25 1 4)")
    ap.add_argument("--e", nargs="+", type=float, default=[0.79], metavar="E",
                    help="void ratios (default 0.79): each selects the campaign-1 specimen at that e (within "
                         "0.005; results/specimens/quick/c1_e<e>_n<N>_s<seed>.npz or thesis/c1_e<e>_n<N>.npz, "
                         "made on first use by studies.specimen); with --specimen only labels (a warning if the "
                         "file's e differs by > 0.005)")
    ap.add_argument("--frequency", type=float, default=None, help="Hz (default: 5 in reference mode; in quick "
                    "mode the largest multiple of 10 Hz with I < 1e-3 at 100 kPa for every path)")
    ap.add_argument("--cycles", type=float, default=None, help="max number of cycles (default 50 quick, 200 "
                    "reference)")
    ap.add_argument("--out", default=None, help="output root; each path writes OUT/<path>_e<e>/ "
                    "(default results/campaign1/<mode>)")
    ap.add_argument("--seed", type=int, default=SPECIMEN_SEED, help=f"specimen seed (default {SPECIMEN_SEED})")
    ap.add_argument("--threads", type=int, default=1, help="engine OpenMP threads (default 1)")
    ap.add_argument("--n", type=int, default=None, help="particles of the target-e specimen (default 2000 quick; "
                    "reference: 16672 at e = 0.79, 17053 at e = 0.75)")
    ap.add_argument("--specimen", default=None, help="run this dem-specimen file (any e) instead of the target-e "
                    "specimen; its exact engine state is used when its sidecar is there")
    ap.add_argument("--cache", default=None, help="specimen folder (default results/specimens): specimens in "
                    "DIR/quick, DIR/reference; another folder also keeps the search trials (DIR/trials, "
                    "DIR/states)")
    ap.add_argument("--outputs-per-cycle", type=float, default=None, help="quick mode (default 48)")
    ap.add_argument("--output-interval", type=float, default=None, help="seconds (reference default 0.002)")
    ap.add_argument("--ramp-cycles", type=float, default=RAMP_CYCLES, help="amplitude ramp (default 10)")
    ap.add_argument("--gamma-sh", type=float, default=GAMMA_SH, help="SH shear amplitude setting the equal-"
                    "eps*_eqv amplitudes (default 0.01)")
    ap.add_argument("--liquefaction-kPa", type=float, default=LIQUEFACTION_P_PA / 1e3,
                    help="stop when p' falls below this (default 1e-3 kPa)")
    ap.add_argument("--max-time", type=float, default=None, help="max simulated time (s)")
    ap.add_argument("--max-wall", type=float, default=None, help="wall-clock limit (s) per path; stops with a "
                    "checkpoint, a rerun resumes")
    ap.add_argument("--checkpoint-every", type=float, default=None, help="cycles between checkpoints (default 2)")
    r = ap.add_mutually_exclusive_group()
    r.add_argument("--resume", action="store_true", help="require a checkpoint and resume from it (a "
                   "checkpoint in OUT is used automatically anyway)")
    r.add_argument("--fresh", action="store_true", help="ignore and replace an existing checkpoint")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    return ap


def resolve_paths(args, family=None):
    names = []
    if getattr(args, "paths", None):
        names += [canonical_path(p) for p in args.paths]
    if getattr(args, "rsn", None):
        names += [canonical_path(f"Rayleigh_RSN{x:g}") for x in args.rsn]
    if getattr(args, "ar", None):
        names += [canonical_path(f"Love_AR{x:g}") for x in args.ar]
    if not names:
        names = list(FAMILIES[family]) if family else list(PATH_KEYS)
    seen = []
    for n in names:
        if n not in seen:
            seen.append(n)
    return seen


def configs_from_args(args, family=None):
    keys = resolve_paths(args, family)
    cfgs = []
    for e in args.e:
        for k in keys:
            cfgs.append(run_config(
                k, e, args.mode, frequency_hz=args.frequency, cycles=args.cycles, n=args.n, seed=args.seed,
                threads=args.threads, gamma_sh=args.gamma_sh, ramp_cycles=args.ramp_cycles,
                liquefaction_p_Pa=args.liquefaction_kPa * 1e3, outputs_per_cycle=args.outputs_per_cycle,
                output_interval_s=args.output_interval, checkpoint_every=args.checkpoint_every,
                max_time_s=args.max_time, max_wall_s=args.max_wall, cache_dir=args.cache, specimen=args.specimen))
    return cfgs


def _yade_table_argv():
    """Parameters of a yade-batch job (utils.readParamsFromTable, yade.params.table) as CLI
    options. Without a table (YADE_BATCH unset) the defaults are inert and the script's own
    command line is used."""
    from yade import utils
    utils.readParamsFromTable(noTableOk=True, path="", e=0.79, mode="quick", cycles=0.0, frequency=0.0,
                              out="", seed=SPECIMEN_SEED, threads=1, n=0, ramp_cycles=RAMP_CYCLES, max_wall=0.0,
                              cache="", specimen="")
    from yade.params import table
    if not utils.runningInBatch() or not os.environ.get("YADE_BATCH"):
        return None
    argv = ["--" + table.mode, "--e", repr(float(table.e)), "--seed", str(int(table.seed)),
            "--threads", str(int(table.threads)), "--ramp-cycles", repr(float(table.ramp_cycles))]
    if table.path:
        argv += ["--paths", str(table.path)]
    if table.cycles:
        argv += ["--cycles", repr(float(table.cycles))]
    if table.frequency:
        argv += ["--frequency", repr(float(table.frequency))]
    if table.out:
        argv += ["--out", str(table.out)]
    if table.n:
        argv += ["--n", str(int(table.n))]
    if table.max_wall:
        argv += ["--max-wall", repr(float(table.max_wall))]
    if table.cache:
        argv += ["--cache", str(table.cache)]
    if table.specimen:
        argv += ["--specimen", str(table.specimen)]
    return argv


def _yade_bridge():
    """A callable that writes the engine state into the YADE scene after each output
    (engine_ext.yade_bridge.to_yade), or None when the bridge is not importable. The first
    call fills an empty scene: periodic cell and one sphere per particle (FrictMat with the
    campaign's E, r_k as YADE's poisson, mu, rho), so the viewer and exporters see the run."""
    try:
        from engine_ext import yade_bridge
        to_yade = yade_bridge.to_yade
    except Exception:
        return None
    import builtins
    O = builtins.O
    ids = []

    def push(sim):
        if not ids:
            from yade import FrictMat, Matrix3, utils
            O.periodic = True
            O.cell.hSize = Matrix3(*np.asarray(sim.cell_H_m).ravel())
            mat = O.materials.append(FrictMat(young=C1["young_Pa"], poisson=C1["stiffness_ratio"],
                                              frictionAngle=math.atan(C1["mu"]), density=C1["density_kg_m3"]))
            x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
            ids.extend(O.bodies.append([utils.sphere(tuple(x[k]), float(r[k]), material=mat)
                                        for k in range(len(r))]))
        to_yade(sim, O, ids)
    return push


def run_script(family):
    """Entry of studies/sh.py, love.py and rayleigh.py: refused options exit with status 2 and
    the message with the numbers."""
    try:
        main(family=family)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        sys.exit(2)


def main(argv=None, family=None):
    yade_mode = in_yade()
    if argv is None:
        argv = sys.argv[1:]
        if yade_mode:
            t = _yade_table_argv()
            if t is not None:
                argv = t
    args = build_parser(family).parse_args(argv)
    cfgs = configs_from_args(args, family)     # refuses bad options before any work
    out = Path(args.out) if args.out else ROOT / "results" / "campaign1" / args.mode
    sc = cfgs[0]["frequency_scaling"]
    if sc is not None and not args.quiet:
        print(f"[campaign1] quick mode: frequency {sc['frequency_hz']:g} Hz = {sc['scale_vs_thesis']:g} x the "
              f"thesis's 5 Hz. Rule: {sc['rule']}. Limiting path {sc['limiting_path']}: f_max = "
              f"{sc['f_max_hz']:.4g} Hz; at {sc['frequency_hz']:g} Hz peak shear rate "
              f"{sc['peak_shear_rate_per_s']:.4g} 1/s, I = {sc['I_at_100kPa']:.3e} at p' = 100 kPa.", flush=True)
    bridge = _yade_bridge() if yade_mode else None
    if yade_mode and bridge is None and not args.quiet:
        print("[yade] engine_ext.yade_bridge.to_yade not available: O.bodies/O.cell are not updated", flush=True)
    resume = "always" if args.resume else ("never" if args.fresh else "auto")
    results = []
    for cfg in cfgs:
        results.append(run_path(cfg, out, resume=resume, figures=not args.no_figures, quiet=args.quiet,
                                bridge=bridge))
    update_rnde(out)
    if yade_mode:
        from yade import utils
        utils.waitIfBatch()
    return results
