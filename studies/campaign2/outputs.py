"""A campaign-2 run's outputs: summary.json (the issue's keys, units in the names), layers.csv,
shear_band.csv, roses.json, centroid_distance.csv, zx_volume_fraction.csv, README.md and the
figures. Conventions: compression-positive stresses; gamma > 0 when the bottom moves +x
relative to the top; tau > 0 resists it."""
from __future__ import annotations

import json
import math

import numpy as np

from engine_ext import atomic_io
from studies.campaign2.config import C, LIQUEFACTION_P_KPA
from studies.campaign2.measures import COL, shear_band

MONOTONIC_BAND_WINDOW = 0.05      # strain window of the monotonic band profile (5 %)
STABLE_FROM = 0.6                 # tau_stable: mean tau over gamma in [0.6, 1.0] (x amplitude when cyclic)


def _f(x):
    return None if x is None or not math.isfinite(float(x)) else float(x)


def band_history(cfg, info, layers, rows):
    """[(output, gamma, z/H, width/d)]: the band of the layer displacement increments over a window
    that ends at each output (monotonic: the last 5 % of strain; cyclic: the eighth of a cycle
    before each peak of |gamma|, when the bottom moves one way)."""
    R = np.asarray(rows)
    u = np.asarray([l[1] for l in layers])
    nl = u.shape[1]
    zc = info["z_lo_m"] + (np.arange(nl) + 0.5) * info["height_m"] / nl
    out = []
    if cfg["programme"] == "monotonic":
        w = max(1, int(round(MONOTONIC_BAND_WINDOW / cfg["output_strain"])))
        ends = range(w, len(u))
    else:
        per = cfg["outputs_per_cycle"]
        w = max(1, per // 8)
        ends = [k for k in range(w, len(u)) if k % per in (per // 4, 3 * per // 4)]
    for k in ends:
        zb, wd = shear_band(u[k] - u[k - w], zc, info["height_m"], info["d_m"])
        out.append((k, float(R[k, COL["gamma"]]), zb, wd))
    return out


def stable_tau(cfg, R):
    """tau_stable (kPa): monotonic, the mean tau over gamma in [0.6, 1.0]; cyclic, the mean |tau|
    over the last cycle where |gamma| >= 0.6 x the amplitude. None when no output qualifies."""
    R = np.asarray(R, dtype=float)
    g, tau = R[:, COL["gamma"]], R[:, COL["tau_kPa"]]
    if cfg["programme"] == "monotonic":
        sel = (g >= STABLE_FROM) & (g <= 1.0 + 1e-9)
        return float(tau[sel].mean()) if sel.any() else None
    last = np.arange(len(R)) >= len(R) - cfg["outputs_per_cycle"]
    sel = last & (np.abs(g) >= STABLE_FROM * cfg["amplitude"])
    return float(np.abs(tau[sel]).mean()) if sel.any() else None


def phase_transformation(R):
    """(gamma at the first p' minimum followed by a rise of 1 kPa, None);
    (None, gamma of output 1) when p' rises from the first output on (the turn lies below the
    output interval)."""
    R = np.asarray(R, dtype=float)
    p, g = R[:, COL["p_kPa"]], R[:, COL["gamma"]]
    if len(p) > 2 and p[1] > p[0]:
        return None, float(g[1])
    k_min = 0
    for k in range(1, len(p)):
        if p[k] < p[k_min]:
            k_min = k
        elif p[k] - p[k_min] > 1.0:
            return float(g[k_min]), None
    return None, None


def summarize(cfg, info, st, result):
    R = np.asarray(result.rows, dtype=float)
    g, tau, p = R[:, COL["gamma"]], R[:, COL["tau_kPa"]], R[:, COL["p_kPa"]]
    live = p > LIQUEFACTION_P_KPA
    k_pk = int(np.argmax(np.abs(tau)))
    bands = band_history(cfg, info, st["layers"], result.rows)
    A = cfg["amplitude"]
    tau_stable = stable_tau(cfg, R)
    gpt, gpt_below = phase_transformation(R)
    if cfg["programme"] == "monotonic":
        late = [b for b in bands if b[1] >= STABLE_FROM]
    else:
        late = [b for b in bands if b[0] >= len(R) - cfg["outputs_per_cycle"] - 1]
    found = [b for b in late if b[2] is not None]
    has_band = bool(late) and len(found) >= 0.5 * len(late)
    rec = info.get("specimen_record", {})
    summ = dict(
        mode=cfg["mode"], programme=cfg["programme"], amplitude=A, frequency_hz=cfg["frequency_hz"],
        rate_per_s=cfg["rate_per_s"], boundary=cfg["boundary"], n_particles=info["n_particles"],
        wall_time_s=result.wall_time_s, stop=result.stop, outputs=result.outputs,
        steps=int(R[-1, COL["step"]]), dt_s=float(result.sim.dt_s),
        max_inertial_number=_f(R[live, COL["I"]].max()) if live.any() else None,
        max_inertial_number_at_p_over_10kPa=_f(R[p > 10, COL["I"]].max()) if (p > 10).any() else None,
        volume_rel_change=float(np.abs(R[:, COL["volume_rel_change"]]).max()),
        energy_error_rel_max=float(np.abs(R[:, COL["energy_error_rel"]]).max()),
        gamma_phase_transformation=gpt, gamma_phase_transformation_below=gpt_below,
        p_at_phase_transformation_kPa=None if gpt is None else float(p[int(np.argmin(np.abs(g - gpt)))]),
        gamma_at_peak_tau=float(g[k_pk]), tau_peak_kPa=float(abs(tau[k_pk])), p_at_peak_kPa=float(p[k_pk]),
        tau_stable_kPa=tau_stable, tau_stable_definition=(
            "mean tau over gamma in [0.6, 1.0]" if cfg["programme"] == "monotonic" else
            "mean abs(tau) in the last cycle where abs(gamma) >= 0.6 x amplitude"),
        shear_band_z_over_H=_f(np.median([b[2] for b in found])) if has_band else None,
        shear_band_width_over_d=_f(np.median([b[3] for b in found])) if has_band else None,
        shear_band_first_gamma=next((b[1] for b in bands if b[2] is not None and cfg["programme"] == "monotonic"
                                     and all(c[2] is not None for c in bands if c[1] >= b[1])), None),
        phi_d_final=float(R[-1, COL["Phi_d"]]), f_s_final=float(R[-1, COL["f_s"]]), Z_final=float(R[-1, COL["Z"]]),
        Z_initial=float(R[0, COL["Z"]]), mean_overlap_max=float(R[:, COL["mean_overlap"]].max()),
        D_c=[dict(gamma=d["gamma"], cycle=d["cycle"], D_c=d["D_c"]) for d in st["dc"]],
        specimen=dict(file=info["specimen"], sha=info["specimen_sha"],
                      **{k: rec.get(k) for k in ("sigma_v_cube_Pa", "K0_cube", "p_cube_Pa", "e_global", "e_cube",
                                                 "Z", "Zm", "height_m", "e", "K0", "p_Pa", "sigma_v_Pa")}),
        parameters=dict(diameter_m=C.diameter_m, density_kg_m3=C.density_kg_m3, young_Pa=cfg["young_Pa"],
                        wall_young_Pa=cfg["wall_young_Pa"], mu=C.mu, mu_rolling=C.mu_rolling,
                        restitution=C.restitution, stiffness_ratio=C.stiffness_ratio, p0_Pa=cfg["p0_Pa"],
                        steps_per_cycle_N=cfg["steps_per_cycle_N"], seed=cfg["seed"]),
        config=cfg, notes=cfg["notes"],
        conventions="compression-positive; gamma > 0: bottom moves +x relative to the top; tau = sigma_zx of the "
                    "cube (> 0 resists gamma > 0); Z over the whole specimen, the other indices over the cube",
    )
    if cfg["programme"] == "monotonic":
        for pct in (10, 50, 100):
            k = int(np.argmin(np.abs(g - pct / 100)))
            summ[f"phi_d_at_{pct}pct"] = float(R[k, COL["Phi_d"]])
            summ[f"f_s_at_{pct}pct"] = float(R[k, COL["f_s"]])
    else:
        summ["liquefied"] = st["liquefied_cycle"] is not None
        summ["cycles_to_liquefaction"] = _f(st["liquefied_cycle"])
        summ["cycles_run"] = float(R[-1, COL["cycle"]])
    return summ, bands


def write_tables(out, cfg, info, st, bands):
    nl = cfg["n_layers"]
    zc = info["z_lo_m"] + (np.arange(nl) + 0.5) * info["height_m"] / nl
    lines = ["# layer profiles: output k, layer l (0 = bottom), z of its centre (m), mean v_x (m/s), mean "
             "accumulated u_x since the start of shear (m), exact solid fraction (-)", "output,layer,z_m,v_x_m_per_s,"
             "u_x_m,solid_fraction"]
    for k, (v, u, phi) in enumerate(st["layers"]):
        lines += [f"{k},{l},{zc[l]!r},{v[l]!r},{u[l]!r},{phi[l]!r}" for l in range(nl)]
    atomic_io.atomic_write_text(out / "layers.csv", "\n".join(lines) + "\n")
    lines = ["# shear band from the layer displacement increments (outputs.band_history): z_over_H from the bottom "
             "wall, width in particle diameters; empty where the profile is Couette-like",
             "output,gamma,z_over_H,width_over_d"]
    lines += [f"{k},{g!r},{'' if z is None else repr(z)},{'' if w is None else repr(w)}" for k, g, z, w in bands]
    atomic_io.atomic_write_text(out / "shear_band.csv", "\n".join(lines) + "\n")
    # `what` as first recorded in roses.json (kept; the function is studies.physics.fabric.rose now)
    atomic_io.atomic_write_text(out / "roses.json", json.dumps(dict(
        what="contact-normal roses of the cube (studies.fabric.rose), weighted by the share of each contact's "
             "particles in the cube", roses=st["roses"]), indent=1))
    lines = ["# D_c = mean |P - O| / R_50 over the cube (Eq. 2.18, Voro++ radical cells)", "output,gamma,cycle,D_c"]
    lines += [f"{d['output']},{d['gamma']!r},{d['cycle']!r},{d['D_c']!r}" for d in st["dc"]]
    atomic_io.atomic_write_text(out / "centroid_distance.csv", "\n".join(lines) + "\n")
    for m in st["maps"]:
        M = np.asarray(m["phi"])
        name = "zx_volume_fraction_cycle10.csv" if "cycle" in m["what"] and "end of the run" not in m["what"] \
            else "zx_volume_fraction_end.csv"
        lines = [f"# solid fraction in the zx plane ({m['what']}, gamma = {m['gamma']:.4g}); rows: z bins from the "
                 f"bottom (height {info['height_m']:.6g} m), columns: x bins over the section "
                 f"({info['width_m']:.6g} m)"]
        lines += [",".join(repr(float(v)) for v in row) for row in M]
        atomic_io.atomic_write_text(out / name, "\n".join(lines) + "\n")


def readme(cfg, summ):
    def v(x, fmt="{:.4g}"):
        return "none" if x is None else fmt.format(x)
    sp = summ["specimen"]
    L = [f"# Campaign 2 run {cfg['label']}", "",
         f"{summ['programme']} undrained simple shear, {cfg['boundary']} boundary, {summ['n_particles']} particles, "
         f"{cfg['mode']} mode. Conventions: {summ['conventions']}.", ""]
    if cfg["notes"]:
        L += ["Scaling and departures from the thesis:", ""] + [f"- {n}" for n in cfg["notes"]] + [""]
    L += ["| quantity | value |", "|---|---|",
          f"| specimen sigma'_v0 (cube; periodic: cell) | "
          f"{v((sp.get('sigma_v_cube_Pa') or sp.get('sigma_v_Pa') or float('nan')) / 1e3)} kPa |",
          f"| specimen K0 (cube), e global, e cube | {v(sp.get('K0_cube') or sp.get('K0'))}, "
          f"{v(sp.get('e_global') or sp.get('e'))}, {v(sp.get('e_cube'))} |",
          f"| peak tau, at gamma, p' there | {summ['tau_peak_kPa']:.3f} kPa, {100 * summ['gamma_at_peak_tau']:.2f} %, "
          f"{summ['p_at_peak_kPa']:.3f} kPa |",
          f"| tau stable ({summ['tau_stable_definition']}) | {v(summ['tau_stable_kPa'])} kPa |",
          f"| gamma at phase transformation | {v(summ['gamma_phase_transformation'] and 100 * summ['gamma_phase_transformation'])} % |",
          f"| shear band z/H, width/d | {v(summ['shear_band_z_over_H'])}, {v(summ['shear_band_width_over_d'])} |",
          f"| Phi_d final | {summ['phi_d_final']:.4f} |",
          f"| max I (p' > 1 kPa) | {v(summ['max_inertial_number'], '{:.3g}')} |",
          f"| max volume change, energy error | {summ['volume_rel_change']:.2e}, {summ['energy_error_rel_max']:.2e} |",
          f"| wall time | {summ['wall_time_s']:.0f} s ({summ['steps']} steps, dt {summ['dt_s']:.4g} s) |"]
    if cfg["programme"] == "cyclic":
        L.append(f"| liquefied (p' < {cfg['liquefaction_p_kPa']:g} kPa), at cycle | {summ['liquefied']}, "
                 f"{v(summ['cycles_to_liquefaction'])} |")
    L += ["", "Files: timeseries.csv (every column with unit and meaning in its header), layers.csv, shear_band.csv, "
          "roses.json, centroid_distance.csv, zx_volume_fraction_end.csv (end of the run) and zx_volume_fraction_cycle10.csv (cyclic runs that reach it), summary.json, "
          "final_state.npz (exact engine state), figures *.png."]
    return "\n".join(L) + "\n"


def write_run(out, cfg, info, st, result, figures=True):
    summ, bands = summarize(cfg, info, st, result)
    write_tables(out, cfg, info, st, bands)
    if figures:
        from studies.campaign2 import figures as fig
        fig.run_figures(out, cfg, info, st, result.rows, bands)
    atomic_io.atomic_write_text(out / "summary.json", json.dumps(summ, indent=1, default=float))
    atomic_io.atomic_write_text(out / "README.md", readme(cfg, summ))
    return summ
