"""Granular-assembly checks on engine_ext: the inertial-number sweep of constant-volume
monotonic simple shear, and the measured coordination of jammed packings against the
isostatic bound.  Also `flag_below_zmin(sim)` (verify.hardcases uses it).

Inertial number (Eq. 3.32): I = gamma_dot d sqrt(rho/p'), evaluated at the initial p'
(and reported at p' of the measuring strain too).  Rate sweep: from the same cached
specimen (verify.engine_common.specimen), gamma_xy grows linearly at gamma_dot at constant
volume (strain path, linear gxy) up to gamma = 5 %; q/p' there (mean of the samples over
4.5-5 %) and p' there, against I.  The quasi-static plateau is the mean of the two slowest
rates; the limit is the largest I below which every point keeps both q/p' and p'(5 %)
within the tolerance (5 %) of the plateau.  Undrained shear of a dense specimen raises p'
many times, so I is also given at p'(5 %), which is the relevant value there.

Isostatic check: jammed packings made by an isotropic stress servo (local damping 0.3,
stiffness-scaled, fast relaxation) from a random cloud at the friction of the test, at low
pressure (p'/E = 2e-5 quick, 5e-6 full), then Z, Z_m (Eq. 4.22), f_s, f_r measured and
compared with Z_min.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import engine_common as ec
from . import isostatic as iso

# ------------------------------------------------------------------------------------
# coordination
# ------------------------------------------------------------------------------------


def contact_counts(sim):
    c = sim.contacts()
    n = sim.n_particles
    cnt = np.zeros(n, int)
    np.add.at(cnt, np.asarray(c["i"], int), 1)
    np.add.at(cnt, np.asarray(c["j"], int), 1)
    return c, cnt


def z_nonrattler(sim, min_contacts):
    """Coordination of the load-bearing backbone: particles with fewer than min_contacts
    contacts are removed (with their contacts) until none is left. Returns (Z, n_kept)."""
    c = sim.contacts()
    i = np.asarray(c["i"], int)
    j = np.asarray(c["j"], int)
    n = sim.n_particles
    keep = np.ones(n, bool)
    alive = np.ones(len(i), bool)
    while True:
        cnt = np.zeros(n, int)
        np.add.at(cnt, i[alive], 1)
        np.add.at(cnt, j[alive], 1)
        bad = keep & (cnt < min_contacts)
        if not bad.any():
            break
        keep &= ~bad
        alive &= keep[i] & keep[j]
    nk = int(keep.sum())
    return (2.0 * alive.sum() / nk if nk else 0.0), nk


def law_of(sim):
    """(frictionless, rolling_resisted, twisting_resisted) of a simulation's law."""
    m, o = sim.material, sim.options
    frictionless = max(m.mu_static, m.mu_dynamic) == 0.0
    rolling = bool(o.rolling) and m.mu_rolling > 0.0
    return frictionless, rolling, rolling and bool(o.twisting)


def flag_below_zmin(sim, margin=0.0):
    """Measured mechanical coordination Z_m (Eq. 4.22) against the isostatic bound.

    Returns a dict: Z, Zm, fs, fr, zmin_thesis (12/(5 - 2 f_s - 2 f_r) with the measured
    fractions), zmin_applicable (the bound that fits the law: 6 for frictionless spheres;
    with friction but no rolling resistance the moment is no unknown, i.e. f_r = 1:
    12/(3 - 2 f_s); with rolling resistance the thesis formula), below (Zm < zmin_applicable
    - margin), and n_contacts. With no contacts at all, Z = Zm = 0 and below = True (nothing
    divides by zero)."""
    st = sim.contact_stats()
    fs, fr = float(st["sliding_fraction"]), float(st["rolling_limit_fraction"])
    fric0, rolling, _ = law_of(sim)
    z_thesis = iso.zmin(fs, fr)
    if fric0:
        z_app, which = iso.constraint_count_zmin(0, 0, frictionless=True), "frictionless (central forces): 6"
    elif not rolling:
        z_app, which = iso.zmin(fs, 1.0), "no rolling resistance: f_r = 1, 12/(3 - 2 f_s)"
    else:
        z_app, which = z_thesis, "thesis 12/(5 - 2 f_s - 2 f_r)"
    Zm = float(st["Zm"])
    return {"Z": float(st["Z"]), "Zm": Zm, "fs": fs, "fr": fr, "n_contacts": int(st["n_contacts"]),
            "n0": int(st["n0"]), "n1": int(st["n1"]), "zmin_thesis": z_thesis, "zmin_applicable": z_app,
            "zmin_rule": which, "below": bool(Zm < z_app - margin), "margin": Zm - z_app}


def jammed_packing(mu, mu_r, n=300, p_Pa=2e4, seed=3, relax=50, rate=20.0, max_steps=400_000):
    """A jammed packing at friction mu (rolling resistance mu_r; 0 = none) made by an
    isotropic servo to p_Pa from a random cloud (cached)."""
    e = ec.ee()
    rol = mu_r > 0

    def make():
        from studies.specimen.prepare import random_cloud
        x, r, H = random_cloud(n, ec.R_M, solid_fraction=0.30, seed=seed)
        sim = e.simulation(x, r, H, material=ec.material(mu=mu, mu_rolling=mu_r),
                           options=ec.options(rolling=rol, twisting=rol, local_damping=0.3))
        sim.set_stress_servo(e.stress_servo(p_Pa, axes=(True, True, True), on_mean_stress=True,
                                            max_strain_rate_per_s=rate, relaxation_steps=relax,
                                            stress_tolerance=0.02, unbalanced_tolerance=0.002, hold_steps=200))
        k, stop = 0, ""
        while k < max_steps:
            st, stop = sim.run(5000)
            k += st
            if stop == "servo_converged":
                break
        sim.set_velocity_gradient(np.zeros((3, 3)))
        law = dict(ec.SPECIMEN_LAW, mu=mu, mu_rolling=mu_r)
        return sim, {"converged": stop == "servo_converged", "steps": k}, law, {"rolling": rol, "twisting": rol}
    key = dict(mu=mu, mu_r=mu_r, n=n, p=p_Pa, seed=seed, relax=relax, rate=rate, max_steps=max_steps)
    sim, info = ec.cached_sim(f"jammed_mu{mu}_mur{mu_r}_n{n}_p{p_Pa:g}_s{seed}", key, make)
    # the cached state keeps local damping off; measures are static anyway
    return sim, info


ISO_CASES = ((0.0, 0.0), (0.5, 0.0), (0.5, 0.35))


def isostatic_measured(quick=True):
    n, p = (200, 2e4) if quick else (500, 5e3)
    rows = []
    t0 = time.perf_counter()
    for mu, mu_r in ISO_CASES:
        sim, info = jammed_packing(mu, mu_r, n=n, p_Pa=p)
        f = flag_below_zmin(sim)
        z4, nk4 = z_nonrattler(sim, 4)
        z2, nk2 = z_nonrattler(sim, 2)
        phi = float(np.sum(4.0 / 3.0 * np.pi * np.asarray(sim.radii_m) ** 3) / sim.volume_m3)
        st = sim.contact_stats()
        twist_count = iso.constraint_count_zmin(f["fs"], f["fr"], n_moment=3) if mu_r > 0 else None
        rows.append(dict(mu=mu, mu_r=mu_r, n=n, p_target_Pa=p, p_Pa=float(np.trace(sim.stress_Pa()) / 3.0),
                         phi=phi, converged=info.get("converged"), Z=f["Z"], Zm=f["Zm"],
                         Z_backbone_min4=z4, backbone_min4=nk4, Z_backbone_min2=z2, backbone_min2=nk2,
                         fs=f["fs"], fr=f["fr"], n0=f["n0"], n1=f["n1"],
                         zmin_thesis_measured_fractions=f["zmin_thesis"], zmin_applicable=f["zmin_applicable"],
                         zmin_rule=f["zmin_rule"], zmin_count_with_twisting=twist_count,
                         mean_overlap_ratio=float(st["mean_overlap_ratio"]), below_zmin=f["below"],
                         unbalanced=float(sim.unbalanced_force_ratio()),
                         made_wall_s=info.get("made_wall_s")))
    return rows, time.perf_counter() - t0


# ------------------------------------------------------------------------------------
# inertial number sweep
# ------------------------------------------------------------------------------------
I_QUICK = (3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0)
I_FULL = (1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0)


def shear_to(sim, rate_per_s, gamma_end=0.05, samples=100):
    """Monotonic constant-volume simple shear gamma_xy = rate t from the current state.
    Returns arrays gamma, p, q, q/p, Z (samples), steps, wall_s."""
    e = ec.ee()
    sim.set_strain_path(e.strain_path(gxy=rate_per_s, linear=("gxy",), ramp_cycles=0.0))
    dt = sim.dt_s
    nsteps = int(math.ceil(gamma_end / (rate_per_s * dt)))
    chunk = max(1, nsteps // samples)
    t0 = time.perf_counter()
    g, P, Q, Zs = [], [], [], []
    done = 0
    while done < nsteps:
        k = min(chunk, nsteps - done)
        sim.run(k)
        done += k
        p, q, _ = ec.stress_invariants(sim.stress_Pa())
        g.append(rate_per_s * done * dt)
        P.append(p)
        Q.append(q)
        Zs.append(sim.contact_stats()["Z"])
    g, P, Q = np.array(g), np.array(P), np.array(Q)
    return {"gamma": g, "p": P, "q": Q, "qp": Q / np.where(P > 0, P, np.nan), "Z": np.array(Zs),
            "steps": done, "wall_s": time.perf_counter() - t0}


def inertial_sweep(kind="quick", I_list=I_QUICK, gamma_end=0.05, window=(0.045, 0.05), tol=0.05):
    """q/p' at gamma_end against I (at the initial p'); returns (rows, summary)."""
    base, info = ec.specimen(kind)
    state = base.get_state()
    radii = base.radii_m
    p0 = float(np.trace(base.stress_Pa()) / 3.0)
    scale = ec.D_M * math.sqrt(ec.RHO / p0)   # I = gamma_dot * scale
    rows = []
    for I in sorted(I_list):
        sim = ec.from_state(state, radii, info["law"], ec.options(**info["opts"]))
        rate = I / scale
        r = shear_to(sim, rate, gamma_end)
        m = (r["gamma"] >= window[0] - 1e-12) & (r["gamma"] <= window[1] + 1e-12)
        qp = float(np.nanmean(r["qp"][m]))
        p_end = float(np.mean(r["p"][m]))
        rows.append({"I_initial_p": I, "rate_per_s": rate, "q_over_p": qp, "q_over_p_std_window": float(np.nanstd(r["qp"][m])),
                     "p_end_Pa": p_end, "I_at_p_end": rate * ec.D_M * math.sqrt(ec.RHO / max(p_end, 1e-300)),
                     "Z_end": float(r["Z"][-1]), "steps": r["steps"], "wall_s": r["wall_s"],
                     "curve_gamma": r["gamma"][::5].tolist(), "curve_q_over_p": r["qp"][::5].tolist()})
    # plateau: the two slowest rates (or one)
    slow = rows[:2] if len(rows) >= 3 else rows[:1]
    plateau = float(np.mean([x["q_over_p"] for x in slow]))
    p_plateau = float(np.mean([x["p_end_Pa"] for x in slow]))
    for x in rows:
        x["rel_dev_from_plateau"] = x["q_over_p"] / plateau - 1.0
        x["p_rel_dev_from_plateau"] = x["p_end_Pa"] / p_plateau - 1.0
        x["rate_independent"] = bool(abs(x["rel_dev_from_plateau"]) <= tol and abs(x["p_rel_dev_from_plateau"]) <= tol)
    I_qs = I_qs_end = None
    for x in rows:
        if not x["rate_independent"]:
            break
        I_qs, I_qs_end = x["I_initial_p"], x["I_at_p_end"]
    first_out = next((x for x in rows if not x["rate_independent"]), None)
    summary = {"p0_Pa": p0, "plateau_q_over_p": plateau, "plateau_p_end_Pa": p_plateau, "tolerance_rel": tol,
               "I_rate_independent_up_to": I_qs, "I_at_p_end_rate_independent_up_to": I_qs_end,
               "I_first_rate_dependent": first_out["I_initial_p"] if first_out else None,
               "I_at_p_end_first_rate_dependent": first_out["I_at_p_end"] if first_out else None,
               "specimen": {k: info.get(k) for k in ("kind", "n", "procedure", "e")},
               "gamma_end": gamma_end}
    return rows, summary
