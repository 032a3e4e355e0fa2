"""Cross-engine check: engine_ext against YADE (CohFrictMat with the thesis mapping).

Same equal-sphere specimen (the cached verify specimen, d = 1.8 mm, E = 1 GPa), no dashpot
(restitution 1 -> eta = 0; YADE's CohFrictMat has none) and no numerical damping on either
side, k_n = E d/2, k_t = r_k k_n (r_k = 1), k_r = R_r^2 k_t, rolling limit mu_r R_r F_n
(YADE: poisson = r_k, alphaKr = 0.25, etaRoll = mu_r/2, twist 'split'; see
studies/interop/yade_reference.py), mu = 0.5, mu_r = 0.3, the same dt.

1. First step: both engines start from identical positions, velocities and spins (the
   specimen's, plus seeded random velocities ~1 mm/s and spins ~1 rad/s so that the
   tangential and rolling increments are not trivial) with no contact history, and take one
   step with a zero velocity gradient.  Per contact (matched by particle pair): total force,
   tangential force, normal force and rolling+twisting moment.
   `first_step_max_rel_force_diff` = max over contacts of |F_engine - F_yade| / |F_yade|.
2. One constant-volume cyclic simple-shear cycle gamma_xy = gamma0 sin(2 pi f t) from the
   same start: stress tensor (compression-positive) and Z sampled at the same steps.
   `cycle_max_rel_deviatoric_stress_diff` = max_t |s_engine(t) - s_yade(t)|_F / max_t |s_yade|_F
   (s the deviatoric stress).  The engine is also run a second time with the positions
   perturbed by 1e-12 relative: the difference of these two engine runs is the
   chaotic-divergence floor that any two implementations of the same law must show.

The YADE side runs in a subprocess (verify/yade_crossengine.py); without `yade` the check
reports "not available".
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time

import numpy as np

from . import engine_common as ec

MU, MU_R, R_K = 0.5, 0.3, 1.0


def yade_available():
    return shutil.which(os.environ.get("YADE_EXECUTABLE", "yade")) is not None


def _packing(kind, seed=7, v_scale=1e-3, w_scale=1.0):
    base, info = ec.specimen(kind)
    rng = np.random.default_rng(seed)
    n = base.n_particles
    pk = {"positions_m": np.asarray(base.positions_m), "radii_m": np.asarray(base.radii_m, float),
          "cell_H_m": np.asarray(base.cell_H_m),
          "velocities_m_per_s": np.asarray(base.velocities_m_per_s) + rng.normal(0.0, v_scale, (n, 3)),
          "spins_rad_per_s": np.asarray(base.spins_rad_per_s) + rng.normal(0.0, w_scale, (n, 3))}
    return pk, info


def _engine_sim(pk, dt, perturb=0.0, seed=11, mu_r=MU_R, twisting=True, mu=MU):
    e = ec.ee()
    x = np.array(pk["positions_m"])
    if perturb:
        x = x * (1.0 + perturb * np.random.default_rng(seed).uniform(-1, 1, x.shape))
    sim = e.simulation(x, pk["radii_m"], pk["cell_H_m"],
                       material=ec.material(restitution=1.0, mu=mu, mu_rolling=mu_r, r_k=R_K),
                       options=ec.options(rolling=True, twisting=twisting), dt_s=-1.0 if dt is None else dt)
    sim.velocities_m_per_s = pk["velocities_m_per_s"]
    sim.spins_rad_per_s = pk["spins_rad_per_s"]
    return sim


def _yade_params(dt, mu_r=MU_R, twisting=True, mu=MU):
    return {"young": ec.E_PA, "poisson": R_K, "density": ec.RHO, "mu": mu, "mu_r": mu_r,
            "twist": "split" if twisting else "none", "dt": dt, "damping": 0.0}


def first_step(kind="quick", tmpdir=None):
    from .yade_crossengine import canonical_contacts, yade_one_step_contacts
    pk, info = _packing(kind)
    dt = float(_engine_sim(pk, None).timestep_record["dt_s"])  # Eq. 3.23, N = 15
    sim = _engine_sim(pk, dt)
    td = tmpdir or tempfile.mkdtemp(prefix="veng_xe_")
    pkf = os.path.join(td, "packing.npz")
    np.savez(pkf, **pk)
    t0 = time.perf_counter()
    y = yade_one_step_contacts(pkf, params=_yade_params(dt))
    t_y = time.perf_counter() - t0
    yc = canonical_contacts(y)
    t0 = time.perf_counter()
    sim.step()
    t_e = time.perf_counter() - t0
    st = sim.get_state()
    ij = np.asarray(st["pair_ij"])
    active = (np.asarray(st["pair_flags"]) & 1).astype(bool) & (np.asarray(st["pair_scalars"])[:, 0] > 0)
    e_map = {}
    for p in np.nonzero(active)[0]:
        e_map[(int(ij[p, 0]), int(ij[p, 1]))] = p
    y_map = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(yc["i"], yc["j"]))}
    common = sorted(set(e_map) & set(y_map))
    only_e = sorted(set(e_map) - set(y_map))
    only_y = sorted(set(y_map) - set(e_map))
    # YADE keeps interactions with zero force only transiently; a real one with Fn = 0 counts as absent
    only_y = [k for k in only_y if np.linalg.norm(yc["fn_on_j_N"][y_map[k]]) > 0]
    Fe = np.array([-np.asarray(st["pair_force_on_i_N"])[e_map[k]] for k in common])      # on j
    Fte = np.array([-np.asarray(st["pair_tangential_force_N"])[e_map[k]] for k in common])  # on j
    Fne = np.array([np.asarray(st["pair_scalars"])[e_map[k], 0] for k in common])
    Me = np.array([np.asarray(st["pair_rolling_moment_Nm"])[e_map[k]] for k in common])     # on i
    Fy = np.array([yc["fn_on_j_N"][y_map[k]] + yc["fs_on_j_N"][y_map[k]] for k in common])
    Fty = np.array([yc["fs_on_j_N"][y_map[k]] for k in common])
    Fny = np.array([np.linalg.norm(yc["fn_on_j_N"][y_map[k]]) for k in common])
    My = np.array([yc["m_on_i_Nm"][y_map[k]] for k in common])
    pen = np.array([yc["penetration_m"][y_map[k]] for k in common])
    ri = np.array([pk["radii_m"][k[0]] for k in common])
    rj = np.array([pk["radii_m"][k[1]] for k in common])
    # engine: R_r from the contact-point lever arms (Eq. 3.18, |r_i| = R_i - s/2);
    # YADE CohFrictMat: k_r = alphaKr R1 R2 k_s = (R/2)^2 k_s for equal spheres
    li, lj = ri - 0.5 * pen, rj - 0.5 * pen
    kr_ratio = (li * lj / (li + lj)) ** 2 / (0.25 * ri * rj)
    dM_expl = np.linalg.norm(Me - My * kr_ratio[:, None], axis=1)
    dF = np.linalg.norm(Fe - Fy, axis=1)
    rel = dF / np.linalg.norm(Fy, axis=1)
    dFt = np.linalg.norm(Fte - Fty, axis=1)
    dM = np.linalg.norm(Me - My, axis=1)
    out = {
        "n_contacts_engine": len(e_map), "n_contacts_yade": len(y_map), "n_common": len(common),
        "only_engine": len(only_e), "only_yade": len(only_y), "dt_s": dt,
        "first_step_max_rel_force_diff": float(rel.max()) if len(rel) else float("nan"),
        "max_abs_force_diff_over_mean_force": float(dF.max() / np.mean(np.linalg.norm(Fy, axis=1))),
        "max_rel_normal_force_diff": float(np.max(np.abs(Fne - Fny) / Fny)),
        "max_tangential_force_diff_over_max_tangential": float(dFt.max() / np.linalg.norm(Fty, axis=1).max()),
        "max_moment_diff_over_max_moment": float(dM.max() / np.linalg.norm(My, axis=1).max()),
        "max_moment_diff_after_Rr_correction": float(dM_expl.max() / np.linalg.norm(My, axis=1).max()),
        "max_overlap_ratio": float(np.max(pen / (ri + rj))),
        "mean_tangential_over_normal": float(np.mean(np.linalg.norm(Fty, axis=1) / Fny)),
        "wall_s_yade_process": t_y, "wall_s_engine_step": t_e,
        "yade_kn_N_per_m": float(np.median(y["kn_N_per_m"])), "engine_kn_N_per_m": ec.pair_kn(ec.R_M, ec.R_M),
    }
    return out


def shear_cycle(kind="quick", gamma0=0.005, steps_per_cycle=20000, records=100, tmpdir=None, mu_r=MU_R,
                twisting=True, n_cycles=1.0, mu=MU, yade_extra=None):
    """yade_extra: further YADE-side parameters (studies/interop/yade_reference.py DEFAULTS),
    e.g. {"affine_spin": False} (verify/crossengine_trace.py)."""
    from .yade_crossengine import yade_shear_cycle
    e = ec.ee()
    pk, info = _packing(kind, v_scale=0.0, w_scale=0.0)
    dt = float(_engine_sim(pk, None).timestep_record["dt_s"])  # Eq. 3.23, N = 15
    f = 1.0 / (steps_per_cycle * dt)
    every = steps_per_cycle // records
    td = tmpdir or tempfile.mkdtemp(prefix="veng_xe_")
    pkf = os.path.join(td, "packing.npz")
    np.savez(pkf, **pk)
    params = dict(_yade_params(dt, mu_r, twisting, mu), gamma0=gamma0, freq=f, ramp_cycles=0, n_cycles=n_cycles,
                  output_every=every, **(yade_extra or {}))
    t0 = time.perf_counter()
    y = yade_shear_cycle(pkf, params=params)
    t_y = time.perf_counter() - t0

    def engine_run(perturb):
        sim = _engine_sim(pk, dt, perturb=perturb, mu_r=mu_r, twisting=twisting, mu=mu)
        sim.set_strain_path(e.strain_path(frequency_hz=f, ramp_cycles=0.0, gxy=gamma0))
        S, Z, it = [], [], []
        t1 = time.perf_counter()
        sim.run(1)  # the stress of step n is known after step n has run
        S.append(sim.stress_Pa())
        Z.append(sim.contact_stats()["Z"])
        it.append(0)
        for k in range(1, int(round(records * n_cycles)) + 1):
            sim.run(every)
            S.append(sim.stress_Pa())
            Z.append(sim.contact_stats()["Z"])
            it.append(k * every)
        return np.array(S), np.array(Z), np.array(it), time.perf_counter() - t1, sim
    Se, Ze, ite, t_e, sim_e = engine_run(0.0)
    Sp, Zp, _, _, _ = engine_run(1e-12)
    yit = np.asarray(y["iter"]).astype(int)
    Sy = np.asarray(y["stress_Pa"])
    Zy = np.asarray(y["Z"])
    idx = {int(v): k for k, v in enumerate(yit)}
    common = [k for k, v in enumerate(ite) if int(v) in idx]
    Se_c, Sy_c, Sp_c = Se[common], Sy[[idx[int(ite[k])] for k in common]], Sp[common]
    Ze_c, Zy_c = Ze[common], Zy[[idx[int(ite[k])] for k in common]]

    def dev(S):
        S = 0.5 * (S + np.transpose(S, (0, 2, 1)))
        p = np.trace(S, axis1=1, axis2=2) / 3.0
        return S - p[:, None, None] * np.eye(3)
    de, dy, dp = dev(Se_c), dev(Sy_c), dev(Sp_c)
    norm_y = np.linalg.norm(dy, axis=(1, 2)).max()
    p0 = float(np.trace(Sy_c[0]) / 3.0)
    diff = np.linalg.norm(de - dy, axis=(1, 2))
    diff_pert = np.linalg.norm(de - dp, axis=(1, 2))
    first = int(np.argmax(diff / norm_y > 1e-3)) if np.any(diff / norm_y > 1e-3) else None
    out = {
        "gamma0": gamma0, "frequency_hz": f, "steps_per_cycle": steps_per_cycle, "records_compared": len(common),
        "dt_s": dt, "p0_Pa": p0,
        "cycle_max_rel_deviatoric_stress_diff": float(diff.max() / norm_y),
        "cycle_max_deviatoric_diff_over_p0": float(diff.max() / p0),
        "cycle_max_rel_mean_stress_diff": float(np.max(np.abs(np.trace(Se_c - Sy_c, axis1=1, axis2=2)) / 3.0) / p0),
        "cycle_max_abs_Z_diff": float(np.max(np.abs(Ze_c - Zy_c))),
        "perturbed_engine_max_rel_deviatoric_diff": float(diff_pert.max() / norm_y),
        "first_record_above_1e-3": first,
        "diff_at_quarter_cycle": float(diff[len(diff) // 4] / norm_y),
        "volume_rel_change_yade": float(y["_summary"].get("volume_rel_change_max", float("nan"))),
        "volume_rel_change_engine": float(sim_e.volume_m3 / abs(np.linalg.det(pk["cell_H_m"])) - 1.0),
        "wall_s_yade_process": t_y, "wall_s_engine": t_e,
        "series": {"step": [int(ite[k]) for k in common],
                   "tau_xy_engine_Pa": [float(x) for x in Se_c[:, 1, 0]],
                   "tau_xy_yade_Pa": [float(x) for x in 0.5 * (Sy_c[:, 0, 1] + Sy_c[:, 1, 0])],
                   "p_engine_Pa": [float(np.trace(x) / 3) for x in Se_c],
                   "p_yade_Pa": [float(np.trace(x) / 3) for x in Sy_c],
                   "Z_engine": Ze_c.tolist(), "Z_yade": Zy_c.tolist(),
                   "rel_dev_diff": (diff / norm_y).tolist(), "rel_dev_diff_perturbed": (diff_pert / norm_y).tolist()},
    }
    return out


DECOMPOSITION = (
    ("relax, no rolling resistance", dict(gamma0=0.0, mu_r=0.0)),
    ("relax, rolling resistance", dict(gamma0=0.0)),
    ("relax, rolling, no twisting part", dict(gamma0=0.0, twisting=False)),
    ("shear, no rolling resistance", dict(mu_r=0.0)),
    ("shear, rolling, no twisting part", dict(twisting=False)),
)


def decomposition(kind="quick", steps_per_cycle=10000, n_cycles=0.2, records=50):
    """Short runs that switch parts of the law or the loading off, to attribute the cycle
    difference to its causes (same start as the cycle)."""
    rows = []
    for label, kw in DECOMPOSITION:
        kw = dict(kw)
        g0 = kw.pop("gamma0", 0.005)
        r = shear_cycle(kind, gamma0=g0, steps_per_cycle=steps_per_cycle, records=records, n_cycles=n_cycles, **kw)
        rows.append({"variant": label, "steps": int(round(steps_per_cycle * n_cycles)),
                     "max_rel_deviatoric_diff": r["cycle_max_rel_deviatoric_stress_diff"],
                     "max_deviatoric_diff_over_p0": r["cycle_max_deviatoric_diff_over_p0"],
                     "diff_after_first_record": r["series"]["rel_dev_diff"][1] if len(r["series"]["rel_dev_diff"]) > 1 else None,
                     "perturbed_engine_max_rel_deviatoric_diff": r["perturbed_engine_max_rel_deviatoric_diff"],
                     "max_abs_Z_diff": r["cycle_max_abs_Z_diff"]})
    return rows
