"""The outputs of one angle-of-repose run: summary.json (the keys of issue 12 and the parameters
and seed that made it), profile.csv (the surface heights of the measure), heap.vtk (ParaView),
the figures and README.md."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext.atomic_io import atomic_write_text
from studies.repose.measures import COL, angle_of_repose, heap_profile


def _finite(x):
    return float(x) if x is not None and math.isfinite(float(x)) else None


def write_run(outdir: Path, cfg, info, st, result, figures=True) -> dict:
    sim, rows = result.sim, np.asarray(result.rows, dtype=float)
    x, r = np.asarray(sim.positions_m), np.asarray(sim.radii_m)
    prof = heap_profile(x, r, info["axis_m"], cfg["n_bins"], cfg["n_sectors"], cfg["toe_quantile"])
    fit = angle_of_repose(prof, cfg["trim_bins"])
    last = rows[-1]
    complete = result.stop in ("at_rest", "rest_time_limit")
    s = {
        "what": "angle of repose of a heap left by lifting a filled cylinder off a base plate (thesis 4.3.1)",
        "angle_deg": _finite(fit["angle_deg"]) if complete else None,
        "angle_fit_error_deg": _finite(fit["angle_fit_error_deg"]) if complete else None,
        "angle_azimuthal_spread_deg": _finite(fit["angle_azimuthal_spread_deg"]) if complete else None,
        "sector_angles_deg": [_finite(a) for a in fit["sector_angles_deg"]],
        "mu": cfg["mu"], "mu_rolling": cfg["mu_rolling"], "n_particles": int(sim.n_particles),
        "kinetic_energy_ratio_at_measure": float(last[COL["ke_ratio"]]),
        "at_rest": result.stop == "at_rest",
        "stop": result.stop, "complete": complete,
        "wall_time_s": float(result.wall_time_s),
        "campaign": cfg["campaign"], "poly": cfg["poly"], "mode": cfg["mode"], "seed": cfg["seed"],
        "thesis_angle_deg": cfg["thesis_angle_deg"],
        "scaling": cfg["scaling"],
        "drop_at_rest": st.get("drop_at_rest"), "settle_at_rest": st.get("settle_at_rest"),
        "settled_fill_height_m": st.get("settled_top_m"),
        "heap_height_m": float(last[COL["heap_top_m"]]), "heap_toe_radius_m": float(prof["toe_m"]),
        "fit_range_m": fit["fit_range_m"], "fit_points": fit["fit_points"],
        "simulated_time_s": float(sim.time_s), "steps": int(sim.step_count), "dt_s": float(sim.dt_s),
        "max_overlap_ratio_run": float(np.nanmax(rows[:, COL["max_overlap_ratio"]])),
        "max_overlap_ratio_final": float(last[COL["max_overlap_ratio"]]),
        "Z_final": float(last[COL["Z"]]),
        "weight_on_base_rel": float(last[COL["base_force_N"]] / (np.sum(np.asarray(sim.masses_kg)) *
                                                                  cfg["gravity_m_per_s2"])),
        "parameters": {k: cfg[k] for k in sorted(cfg) if k not in ("scaling", "label")},
        "scene": info,
        "engine": {"version": getattr(ee, "__version__", None)},
        "units": "SI (m, s, J, N); angles in degrees from the horizontal; heights above the base plate",
    }
    atomic_write_text(outdir / "summary.json", json.dumps(s, indent=2, sort_keys=True, allow_nan=False))
    head = ["# surface of the heap: radial bins around the cylinder axis; height = highest particle top (z + r)",
            f"# per azimuthal sector ({cfg['n_sectors']}), mean over the sectors; fit over bins {cfg['trim_bins']} .. "
            f"{cfg['n_bins'] - cfg['trim_bins'] - 1} (0-based); units m",
            "r_centre_m,height_m," + ",".join(f"height_sector{k}_m" for k in range(cfg["n_sectors"]))]
    lines = [",".join(repr(float(v)) for v in (prof["centres_m"][b], prof["height_m"][b],
                                               *prof["height_by_sector_m"][:, b])) for b in range(cfg["n_bins"])]
    atomic_write_text(outdir / "profile.csv", "\n".join(head + lines) + "\n")
    from studies.interop.vtk_export import write_spheres_vtk
    write_spheres_vtk(str(outdir / "heap.vtk"), x, r, velocities_m_per_s=sim.velocities_m_per_s,
                      title="angle-of-repose heap (SI units; z up from the base plate)")
    if figures:
        from studies.repose.figures import heap_figures
        heap_figures(outdir, cfg, info, x, r, prof, fit, rows)
    write_readme(outdir, cfg, s)
    return s


def write_readme(outdir: Path, cfg, s):
    ang = "not measured (the run stopped early: rerun to resume)" if s["angle_deg"] is None else (
        f"**{s['angle_deg']:.2f}°** ± {s['angle_fit_error_deg']:.2f}° (fit), azimuthal spread "
        f"{s['angle_azimuthal_spread_deg']:.2f}° (thesis, campaign {cfg['campaign']}: {cfg['thesis_angle_deg']}°)")
    txt = f"""# Angle of repose: {cfg['label']}

Campaign {cfg['campaign']} particles ({'polydisperse, Toyoura x10 cut at 1.06 mm' if cfg['poly'] else
f"d = {cfg['diameter_m'] * 1e3:g} mm"}), mu = {cfg['mu']:g}, mu_r = {cfg['mu_rolling']:g}, seed {cfg['seed']},
{s['n_particles']} particles, {cfg['mode']} mode.

Angle: {ang}.

- Scaling against the thesis's scene: {cfg['scaling']}.
- Stop: `{s['stop']}`; kinetic energy at the measure {s['kinetic_energy_ratio_at_measure']:.2e} of its peak
  (at rest below {cfg['rest_fraction']:g}); weight carried by the base {s['weight_on_base_rel']:.4f} of the fill's.
- Heap height {s['heap_height_m'] * 1e3:.3f} mm, toe radius {s['heap_toe_radius_m'] * 1e3:.3f} mm; fit over
  r = {s['fit_range_m'][0] * 1e3:.3f} .. {s['fit_range_m'][1] * 1e3:.3f} mm.
- {s['steps']} steps of dt = {s['dt_s']:.4g} s ({s['simulated_time_s']:.4g} s); wall time {s['wall_time_s']:.0f} s.
- Walls: {cfg['walls']}.

Files: `timeseries.csv` (one row per output; units in its header), `profile.csv` (the surface heights),
`summary.json`, `heap.vtk` (ParaView), `heap_profile.png`, `heap.png`, `history.png`.
Reproduce: `yade -n -x studies/angle_of_repose.py --campaign {cfg['campaign']} --mu-rolling {cfg['mu_rolling']:g}
--seed {cfg['seed']} --{cfg['mode']}` (add `--cylinder-ratio`/`--stiffness-number` if the name carries them).
"""
    atomic_write_text(outdir / "README.md", txt)
