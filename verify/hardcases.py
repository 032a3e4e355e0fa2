"""Hard cases for engine_ext: each returns finite, bounded results with a measured error.

* damping: eta > 1 (1.5, 3), eta exactly 1/sqrt(2) and 1, eps = 0.999 -- head-on equal
  collisions at N = 15 and 100 (phase mean over K phases, min/max over phases), measured
  eps against Eq. 3.12; plus the over-damped eps = 0.05 at coarse N (4 ... 15), where the
  first step's dashpot impulse eta pi/N v0 can exceed the approach speed.
* stiff wall: E_wall = 100 E. The record's dt must be the smaller of Eq. 3.23 for a pair
  (m/2 over E d/2) and for the wall contact (m over the series of E d and E_w d). Even at
  100x the wall contact has m*/k = 1.01 m/(E d) > m/(E d): a wall is never critical when
  like pairs can occur (docs/verify_theory.md), so the pair stays critical; a wall
  collision at N = 15 of its own contact gives eps.
* polydisperse 1:3: the record's dt must be the smallest-smallest pair's Eq. 3.23 value; a
  fast isotropic compression of a 1:3 cloud stays stable (overlaps bounded).
* liquefied specimen p' -> 0: a specimen expanded until no contact is left: contact_stats
  with no contacts (Z = Zm = 0, fractions 0, nothing NaN), stress exactly zero,
  flag_below_zmin works, a strain path with a liquefaction threshold stops 'liquefied'.
* large shear: monotonic constant-volume simple shear to gamma = 100 % (linear gxy) on the
  small specimen: the cell must have flipped (tilt = gamma - number of flips), the stress stays
  finite, the volume constant.
* long constant-volume run: a one-particle scene under a cyclic Rayleigh-like isochoric path
  (pure shear + gxy + gzx) for 1e6 (quick) / 1e7 (full) steps: |dV/V| and det H drift.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import collisions as C
from . import engine_common as ec
from .restitution_theory import epsilon as eps_of_eta

ETA_CASES = (("eta=1/sqrt2", 1.0 / math.sqrt(2.0)), ("eta=1", 1.0), ("eta=1.5", 1.5), ("eta=3", 3.0))


def damping_cases(K=8, N_list=(15, 100)):
    rows = []
    for label, eta in ETA_CASES:
        target = eps_of_eta(eta)
        for N in N_list:
            m = C.measure("head_on_equal", target, N, eta=eta, K=K)
            rows.append({"case": label, "eta": eta, "eps_eq312": target, "N": N, "eps_mean": m["eps_mean"],
                         "eps_min": m["eps_min"], "eps_max": m["eps_max"], "rel_error": m["eps_mean"] / target - 1.0,
                         "episodes_max": m["episodes_max"],
                         "finite_bounded": bool(np.all(np.isfinite(m["eps_by_phase"])) and m["eps_min"] >= 0 and m["eps_max"] <= 1)})
    for N in N_list:
        m = C.measure("head_on_equal", 0.999, N, K=K)
        rows.append({"case": "eps=0.999", "eta": m["eta"], "eps_eq312": 0.999, "N": N, "eps_mean": m["eps_mean"],
                     "eps_min": m["eps_min"], "eps_max": m["eps_max"], "rel_error": m["eps_mean"] / 0.999 - 1.0,
                     "episodes_max": m["episodes_max"],
                     "finite_bounded": bool(np.all(np.isfinite(m["eps_by_phase"])) and m["eps_min"] >= 0 and m["eps_max"] <= 1.0 + 1e-9)})
    return rows


def overdamped_coarse(eps=0.05, N_list=(4, 5, 6, 8, 10, 15), K=8):
    e = ec.ee()
    eta = e.damping_ratio_from_restitution(eps)
    rows = []
    for N in N_list:
        m = C.measure("head_on_equal", eps, N, K=K)
        rows.append({"eps_target": eps, "eta": eta, "N": N, "eta_pi_over_N": eta * math.pi / N,
                     "eps_mean": m["eps_mean"], "eps_min": m["eps_min"], "eps_max": m["eps_max"],
                     "rel_error": m["eps_mean"] / eps - 1.0, "episodes_max": m["episodes_max"],
                     "energy_created": bool(m["eps_max"] > 1.0)})
    return rows


def stiff_wall(ratio=100.0, N=15):
    e = ec.ee()
    R = ec.R_M
    L = 8 * R
    w = e.wall(0.0, +1, young_Pa=ec.E_PA * ratio)
    sim = e.simulation(np.array([[L / 2, L / 2, 4 * R]]), [R], np.eye(3) * L, material=ec.material(),
                       options=ec.options(), walls=[w], periodic=(True, True, False), steps_per_cycle_N=N)
    rec = sim.timestep_record
    m = ec.sphere_mass(R)
    k = ec.wall_kn(R, ec.E_PA, ec.E_PA * ratio)
    dt_expect = ec.pair_dt(m, k, N)
    # a wall collision at that dt (the scene's own choice); phase mean over 8 phases
    es = []
    for ph in C.phases(8):
        es.append(C.collide("wall", 0.3, N, phase=ph, E_wall_ratio=ratio)["eps"])
    dt_pair = ec.pair_dt(m / 2, ec.pair_kn(R, R), N)
    return {"E_wall_over_E": ratio, "critical_contact": rec["critical_contact"], "dt_record_s": rec["dt_s"],
            "dt_wall_contact_s": dt_expect, "dt_pair_s": dt_pair,
            "dt_rel_diff_vs_min": rec["dt_s"] / min(dt_expect, dt_pair) - 1.0,
            "wall_over_pair_mass_stiffness_ratio": (m / k) / ((m / 2) / ec.pair_kn(R, R)),
            "eps_target": 0.3, "eps_mean": float(np.mean(es)), "eps_min": float(np.min(es)), "eps_max": float(np.max(es)),
            "rel_error": float(np.mean(es)) / 0.3 - 1.0}


def polydisperse(n=150, ratio=3.0, steps=40000, seed=4):
    from studies.specimen.prepare import random_cloud
    e = ec.ee()
    rng = np.random.default_rng(seed)
    rmin = 0.5 * ec.R_M
    radii = rng.uniform(rmin, ratio * rmin, n)
    radii[0], radii[1] = rmin, ratio * rmin   # the extremes are present
    x, r, H = random_cloud(n, radii, solid_fraction=0.25, seed=seed)
    sim = e.simulation(x, r, H, material=ec.material(), options=ec.options(local_damping=0.2))
    rec = sim.timestep_record
    rmin_s, rmax_s = float(np.min(r)), float(np.max(r))
    ms = ec.sphere_mass(rmin_s) / 2
    dt_expect = ec.pair_dt(ms, ec.pair_kn(rmin_s, rmin_s), 15)
    dt_mixed = ec.pair_dt(ec.sphere_mass(rmin_s) * ec.sphere_mass(rmax_s) / (ec.sphere_mass(rmin_s) + ec.sphere_mass(rmax_s)),
                          ec.pair_kn(rmin_s, rmax_s), 15)
    dt_large = ec.pair_dt(ec.sphere_mass(rmax_s) / 2, ec.pair_kn(rmax_s, rmax_s), 15)
    sim.set_stress_servo(e.stress_servo(1e5, axes=(True, True, True), on_mean_stress=True, max_strain_rate_per_s=100.0,
                                        relaxation_steps=200, stress_tolerance=0.02, unbalanced_tolerance=0.01, hold_steps=100))
    err = None
    max_ov = 0.0
    try:
        for _ in range(steps // 1000):
            _, stop = sim.run(1000)
            max_ov = max(max_ov, sim.contact_stats()["max_overlap_ratio"])
            if stop == "servo_converged":
                break
    except e.InstabilityError as exc:
        err = str(exc)
    s = sim.stress_Pa()
    cs = sim.contact_stats()
    return {"n": n, "size_ratio": rmax_s / rmin_s, "critical_contact": rec["critical_contact"],
            "dt_record_s": rec["dt_s"], "dt_smallest_pair_s": dt_expect, "dt_rel_diff": rec["dt_s"] / dt_expect - 1.0,
            "dt_small_large_pair_s": dt_mixed, "dt_largest_pair_s": dt_large, "steps": sim.step_count,
            "p_Pa": float(np.trace(s) / 3.0), "max_overlap_ratio": max_ov, "instability": err, "Z": float(cs["Z"]),
            "stress_finite": bool(np.all(np.isfinite(s)))}


def liquefied(kind="quick"):
    from .granular import flag_below_zmin
    e = ec.ee()
    sim, info = ec.specimen(kind)
    sim.set_velocity_gradient(np.eye(3) * 50.0)   # isotropic expansion until no contact is left
    steps = 0
    while sim.contact_stats()["n_contacts"] > 0 and steps < 200000:
        sim.run(500)
        steps += 500
    sim.run(max(steps, 500))  # as much again: every gap opens well beyond contact
    sim.set_velocity_gradient(np.zeros((3, 3)))
    # at rest (p' = 0 and no motion): no contact can form again while the measures are read
    sim.velocities_m_per_s = np.zeros((sim.n_particles, 3))
    sim.spins_rad_per_s = np.zeros((sim.n_particles, 3))
    sim.run(10)
    st = sim.contact_stats()
    s = sim.stress_Pa()
    flag = flag_below_zmin(sim)
    scalars = {k: st[k] for k in ("Z", "Zm", "sliding_fraction", "rolling_limit_fraction", "mean_overlap_ratio",
                                  "max_overlap_ratio", "mean_normal_force_N")}
    all_finite = all(math.isfinite(float(v)) for v in scalars.values()) and bool(np.all(np.isfinite(st["fabric"])))
    unb = sim.unbalanced_force_ratio()
    # a cyclic strain path with a liquefaction threshold stops at once after a quarter cycle
    f = 1.0 / (4000 * sim.dt_s)
    sim.set_strain_path(e.strain_path(frequency_hz=f, ramp_cycles=0.0, gxy=0.01, liquefaction_p_Pa=1.0))
    _, stop = sim.run(4000)
    from .inertial import inertial_number_eq332
    try:
        inertial_number_eq332(1.0, ec.D_M, ec.RHO, 0.0)
        inertial_p0 = "returned a value"
    except ValueError as exc:
        inertial_p0 = f"ValueError: {exc}"
    return {"expansion_steps": steps, "n_contacts": int(st["n_contacts"]), **{k: float(v) for k, v in scalars.items()},
            "fabric_abs_max": float(np.abs(np.asarray(st["fabric"])).max()), "stress_abs_max_Pa": float(np.abs(s).max()),
            "all_finite": all_finite, "unbalanced_force_ratio": float(unb), "flag_below_zmin": flag["below"],
            "zmin_applicable": flag["zmin_applicable"], "strain_path_stop": stop,
            "inertial_number_at_p0": inertial_p0}


def large_shear(kind="quick", I=0.1, gamma_end=1.0, samples=50):
    e = ec.ee()
    sim, info = ec.specimen(kind)
    V0 = sim.volume_m3
    p0 = float(np.trace(sim.stress_Pa()) / 3.0)
    rate = I / (ec.D_M * math.sqrt(ec.RHO / p0))
    sim.set_strain_path(e.strain_path(gxy=rate, linear=("gxy",), ramp_cycles=0.0))
    nsteps = int(math.ceil(gamma_end / (rate * sim.dt_s)))
    chunk = max(1, nsteps // samples)
    g, tilt, P, Q, dV = [], [], [], [], []
    t0 = time.perf_counter()
    done = 0
    err = None
    try:
        while done < nsteps:
            k = min(chunk, nsteps - done)
            sim.run(k)
            done += k
            H = np.asarray(sim.cell_H_m)
            g.append(rate * done * sim.dt_s)
            tilt.append(float(H[1, 0] / H[1, 1]))
            p, q, _ = ec.stress_invariants(sim.stress_Pa())
            P.append(p)
            Q.append(q)
            dV.append(sim.volume_m3 / V0 - 1.0)
    except e.InstabilityError as exc:
        err = str(exc)
    g, tilt = np.array(g), np.array(tilt)
    flips = int(round(g[-1] - tilt[-1])) if len(g) else 0
    return {"I_initial": I, "rate_per_s": rate, "gamma_reached": float(g[-1]) if len(g) else 0.0, "steps": done,
            "wall_s": time.perf_counter() - t0, "flips": flips, "final_tilt": float(tilt[-1]) if len(g) else float("nan"),
            "tilt_consistent": bool(len(g) and abs(g[-1] - tilt[-1] - flips) < 1e-9 + 1e-6 * g[-1]),
            "max_abs_dV_over_V": float(np.max(np.abs(dV))) if dV else float("nan"),
            "stress_finite": bool(np.all(np.isfinite(P)) and np.all(np.isfinite(Q))),
            "q_over_p_end": float(Q[-1] / P[-1]) if P and P[-1] > 0 else float("nan"),
            "p_end_Pa": float(P[-1]) if P else float("nan"), "p0_Pa": p0, "instability": err,
            "neighbor_rebuilds": int(sim.neighbor_rebuilds),
            "curve": {"gamma": g.tolist(), "tilt": tilt.tolist(), "q_over_p": (np.array(Q) / np.array(P)).tolist()}}


def long_cv(steps=1_000_000, chunk=100_000):
    e = ec.ee()
    R = ec.R_M
    L = 8 * R
    sim = e.simulation(np.array([[L / 2, L / 2, L / 2]]), [R], np.eye(3) * L, material=ec.material(),
                       options=ec.options())
    V0 = sim.volume_m3
    d0 = float(np.linalg.det(sim.cell_H_m))
    sim.set_strain_path(e.strain_path(frequency_hz=5.0, ramp_cycles=0.0, pure_shear=0.01, gxy=0.01, gzx=0.01,
                                      phases_rad={"gzx": math.pi / 2}))
    t0 = time.perf_counter()
    worst = 0.0
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.run(k)
        done += k
        worst = max(worst, abs(sim.volume_m3 / V0 - 1.0))
    wall = time.perf_counter() - t0
    return {"steps": done, "simulated_s": sim.time_s, "cycles": sim.time_s * 5.0, "wall_s": wall,
            "dV_over_V_final": float(sim.volume_m3 / V0 - 1.0), "max_abs_dV_over_V": worst,
            "detH_rel_drift": float(np.linalg.det(sim.cell_H_m) / d0 - 1.0)}
