"""The specimen report (kPa, compression-positive): stress, void ratio, K0, coordination,
fabric, overlaps, unbalanced force, inertial number, the search, and the thesis's values."""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Dict, Optional

import numpy as np

from studies.core.parameters import Campaign, campaign, thesis_reference
from studies.specimen.files import load_simulation
from studies.specimen.format import load_specimen
from studies.specimen.procedure import PROCEDURE, PROCEDURE_VERSION, engine_fingerprint, void_ratio

def _fabric(F: np.ndarray) -> dict:
    w, v = np.linalg.eigh(F)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    v = v * np.where(v[2:3, :] < 0, -1.0, 1.0)  # sign: positive z component
    phid = math.sqrt(((w[0] - w[1]) ** 2 + (w[1] - w[2]) ** 2 + (w[2] - w[0]) ** 2) / 2.0)
    return {"tensor": F.tolist(), "principal_values": w.tolist(),
            "principal_directions_columns": v.tolist(), "Phi_d": phid,
            "major_direction_angle_from_z_deg": math.degrees(math.acos(min(1.0, abs(float(v[2, 0])))))}


def simulation_report(sim, camp: Campaign, e_target: Optional[float] = None, info: Optional[dict] = None) -> dict:
    """The specimen report (see module docstring; kPa, compression-positive)."""
    s = np.asarray(sim.stress_Pa())
    cs = sim.contact_stats()
    r = np.asarray(sim.radii_m)
    n = int(sim.n_particles)
    p = float(np.trace(s) / 3.0)
    e = void_ratio(sim)
    fs, fr = float(cs["sliding_fraction"]), float(cs["rolling_limit_fraction"])
    c = sim.contacts()
    d_pair = 2.0 * (r[c["i"]] + r[c["j"]]) / 2.0
    ov = np.asarray(c["overlap_m"]) / d_pair if len(c["i"]) else np.zeros(0)
    masses = np.asarray(sim.masses_kg)
    v = np.asarray(sim.velocities_m_per_s)
    v_rms = float(np.sqrt(np.sum(masses[:, None] * v ** 2) / np.sum(masses)))
    held = np.asarray(cs["contacts_per_particle"]) >= 2  # rattlers (0-1 contacts) move freely in their cages
    v_rms_held = float(np.sqrt(np.sum(masses[held, None] * v[held] ** 2) / np.sum(masses[held]))) if held.any() else 0.0
    d_mean = float(np.mean(2 * r))
    rho = camp.density_kg_m3
    chosen = (info or {}).get("chosen") or {}
    rate = chosen.get("final_servo_strain_rate_per_s")
    rep: Dict[str, Any] = {
        "conventions": "SI in files; stresses in kPa, COMPRESSION-POSITIVE; K0 = (sigma_x + sigma_y) / (2 sigma_z)",
        "procedure": PROCEDURE, "procedure_version": PROCEDURE_VERSION, "engine_build": engine_fingerprint(),
        "campaign": camp.campaign, "polydisperse": camp.poly, "boundary": camp.boundary,
        "target": camp.target_label, "target_Pa": camp.target_Pa,
        "n_particles": n, "e": e, "e_target": e_target,
        "e_error": (e - e_target) if e_target is not None else None,
        "porosity": e / (1 + e), "solid_fraction": 1 / (1 + e),
        "K0": float((s[0, 0] + s[1, 1]) / (2 * s[2, 2])), "p_kPa": p / 1e3,
        "q_kPa": float(s[2, 2] - 0.5 * (s[0, 0] + s[1, 1])) / 1e3,
        "sigma_x_kPa": float(s[0, 0]) / 1e3, "sigma_y_kPa": float(s[1, 1]) / 1e3, "sigma_z_kPa": float(s[2, 2]) / 1e3,
        "stress_kPa": (s / 1e3).tolist(),
        "Z": float(cs["Z"]), "Zm": float(cs["Zm"]), "n_contacts": int(cs["n_contacts"]),
        "n0": int(cs["n0"]), "n1": int(cs["n1"]),
        "unstable_particle_proportion": (int(cs["n0"]) + int(cs["n1"])) / n,
        "sliding_fraction": fs, "rolling_limit_fraction": fr,
        "Z_min_isostatic": 12.0 / (5.0 - 2.0 * fs - 2.0 * fr),
        "fabric": _fabric(np.asarray(cs["fabric"])),
        "overlap": {"definition": "s_n / d_pair, d_pair = r_i + r_j (force-carrying contacts)",
                    "mean_ratio": float(cs["mean_overlap_ratio"]), "max_ratio": float(cs["max_overlap_ratio"]),
                    "p95_ratio": float(np.percentile(ov, 95)) if ov.size else 0.0},
        "unbalanced_force_ratio": float(sim.unbalanced_force_ratio()),
        "inertial_number": {
            "definition": "I = |eps_dot| d sqrt(rho / p') (Eq. 3.32); eps_dot = the K0 servo's last vertical strain "
                          "rate before the cell was stopped; I_fluctuation uses eps_dot = v_rms / d "
                          "(mass-weighted rms fluctuating velocity of the particles with >= 2 contacts; "
                          "rattlers, listed separately, move freely in their cages)",
            "final_servo_strain_rate_per_s": rate,
            "I_final_servo": abs(rate) * d_mean * math.sqrt(rho / p) if rate is not None and p > 0 else None,
            "v_rms_fluctuation_m_per_s": v_rms_held,
            "I_fluctuation": v_rms_held * math.sqrt(rho / p) if p > 0 else None,
            "v_rms_all_particles_m_per_s": v_rms,
            "I_fluctuation_all_particles": v_rms * math.sqrt(rho / p) if p > 0 else None,
        },
        "timestep_s": float(sim.dt_s), "steps": int(sim.step_count),
        "d_mean_m": d_mean, "d_min_m": float(2 * r.min()), "d_max_m": float(2 * r.max()),
        "cell_H_m": np.asarray(sim.cell_H_m).tolist(), "volume_m3": float(sim.volume_m3),
        "thesis": thesis_reference(camp.campaign, e_target, camp.poly),
    }
    if camp.poly:
        cpp = np.asarray(cs["contacts_per_particle"])
        d = 2 * r
        edges = np.quantile(d, [0, 0.25, 0.5, 0.75, 1.0])
        cls = []
        for a, b in zip(edges[:-1], edges[1:]):
            m = (d >= a) & (d <= b)
            cls.append({"d_from_m": float(a), "d_to_m": float(b), "n": int(m.sum()),
                        "Z": float(cpp[m].mean()), "unstable_proportion": float(np.mean(cpp[m] <= 1))})
        rep["size_classes_by_number_quartile"] = cls
    if info and "trials" in info:
        ch = info["chosen"]
        rep["compaction"] = {"knob": ch["knob"], "mu_compaction": ch["mu_compaction"],
                             "mu_rolling_compaction": ch["mu_rolling_compaction"],
                             "e_after_compaction": ch["e_after_compaction"], "converged": ch["converged"],
                             "compaction_steps": ch["compaction_steps"], "hold_steps": ch["hold_steps"]}
        rep["trials"] = [{k: t[k] for k in ("knob", "e", "K0", "p_kPa", "steps", "wall_time_s", "converged")}
                         for t in info["trials"]]
        rep["seed"] = info["seed"]
        rep["threads"] = info["threads"]
        rep["search_wall_time_s"] = info["search_wall_time_s"]
        rep["trials_run_now"] = len(info["new_trials"])
        rep["trials_run_now_wall_time_s"] = float(sum(t["wall_time_s"] for t in info["new_trials"]))
        rep["all_trials_of_this_cloud_wall_time_s"] = float(sum(t["wall_time_s"] for t in info["trials"]))
        rep["e_tolerance"] = info["tol"]
    th = rep["thesis"]
    if "K0" in th:
        rep["comparison"] = {"K0_minus_thesis": rep["K0"] - th["K0"], "e_minus_thesis": e - th["e"],
                             "n_particles_thesis": th["n_particles"]}
    return rep


def specimen_report_from_file(path) -> dict:
    """Report of a saved specimen (rebuilt exactly when possible)."""
    spec = load_specimen(str(path))
    params = spec.provenance.get("parameters") or {}
    c = int(params.get("campaign", 1))
    camp = campaign(c, bool(params.get("poly", False)))
    sim = load_simulation(path)
    chosen = (params.get("search") or {}).get("chosen")
    rep = simulation_report(sim, camp, params.get("e_target"), {"chosen": chosen} if chosen else None)
    rep["file"] = str(path)
    rep["provenance"] = {k: spec.provenance.get(k) for k in ("procedure", "seed", "engine_version", "created_utc",
                                                              "git_commit", "engine_state")}
    if chosen:
        rep["compaction"] = chosen
    return rep


def jsonable(x):
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if dataclasses.is_dataclass(x):
        return jsonable(dataclasses.asdict(x))
    return x


def write_json(path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(jsonable(obj), indent=1, sort_keys=True) + "\n")


def print_report(rep: dict) -> None:
    th = rep.get("thesis", {})
    fab = rep["fabric"]
    lines = [
        f"campaign {rep['campaign']}{' (polydisperse)' if rep['polydisperse'] else ''}: {rep['n_particles']} particles, "
        f"{rep['boundary'].split(':')[0]}",
        f"  e = {rep['e']:.4f} (target {rep['e_target']}), K0 = {rep['K0']:.3f}, p' = {rep['p_kPa']:.2f} kPa, "
        f"sigma_z = {rep['sigma_z_kPa']:.2f} kPa, q = {rep['q_kPa']:.2f} kPa",
        f"  Z = {rep['Z']:.3f}, Zm = {rep['Zm']:.3f}, unstable = {rep['unstable_particle_proportion']:.3f}, "
        f"f_s = {rep['sliding_fraction']:.3f}, f_r = {rep['rolling_limit_fraction']:.3f}",
        f"  Phi_d = {fab['Phi_d']:.4f}, fabric principal values {np.round(fab['principal_values'], 4).tolist()}, "
        f"major direction {fab['major_direction_angle_from_z_deg']:.1f} deg from z",
        f"  overlap mean {rep['overlap']['mean_ratio']:.2e}, max {rep['overlap']['max_ratio']:.2e}; "
        f"unbalanced force ratio {rep['unbalanced_force_ratio']:.2e}; I(final servo) "
        f"{rep['inertial_number']['I_final_servo']}, I(fluct) {rep['inertial_number']['I_fluctuation']:.2e}",
    ]
    if "K0" in th:
        lines.append(f"  thesis: e = {th['e']}, K0 = {th['K0']}, {th['n_particles']} particles")
    elif th:
        lines.append(f"  thesis: {json.dumps({k: v for k, v in th.items() if k != 'note'})}")
    if "total_wall_time_s" in rep:
        lines.append(f"  wall time {rep['total_wall_time_s']:.1f} s ({rep.get('trials_run_now', 0)} new trials, "
                     f"{rep.get('trials_run_now_wall_time_s', 0):.1f} s; all trials of this cloud "
                     f"{rep.get('all_trials_of_this_cloud_wall_time_s', 0):.1f} s)")
    print("\n".join(lines), flush=True)


