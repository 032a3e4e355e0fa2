"""Campaign 1's outputs of one run besides the time series: summary.json, the rose files and
the README, and the RNDE that links a folder's runs to SHV at the same e."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext.atomic_io import atomic_savez, atomic_write_text

from studies.campaign1.config import E_TOLERANCE, PARTICLES
from studies.campaign1.measures import COL, COLUMNS, ROSE_BIN_DEG, ROSE_PLANES, collapse_index
from studies.campaign1.paths import I_LIMIT


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def summary(cfg, rows, pt, stop, p0_Pa, e_spec, warn_e, sim, wall, spec_path, spec_sha, resumed_from,
             outputs_per_cycle, wall_total):
    last = rows[-1]
    liq = stop == "liquefied"
    pt_row = rows[pt.pt_index] if pt.pt_index is not None else None
    steps = int(sim.step_count)
    jc = collapse_index([r[COL["p_kPa"]] for r in rows]) if liq else None
    return {
        "path": cfg["path"], "family": cfg["family"], "label": cfg["label"], "mode": cfg["mode"],
        "e": cfg["e_label"], "e_specimen": e_spec, "e_warning": warn_e,
        "e_basis": cfg.get("e_basis", "specimen"), "e_target": cfg.get("e_target", cfg["e_label"]),
        "e_basis_definition": ("thesis_box: e is the thesis's whole-box e of its 25 d box of six walls; the periodic "
                               "specimen is made at that box's interior e (e_target; studies.campaign1.config."
                               "WALL_LAYER). specimen: e is the specimen's own e (or a label for the box and --specimen)"),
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
        "phase_transformation_detected": pt_row is not None,
        "cycles_to_phase_transformation": None if pt_row is None else pt_row[COL["cycle"]],
        "collapse_start_cycle": None if jc is None else rows[jc][COL["cycle"]],
        "Z_at_collapse": None if jc is None else _finite_or_none(rows[jc][COL["Z"]]),
        "Z_no_rattlers_at_collapse": None if jc is None else _finite_or_none(rows[jc][COL["Zm"]]),
        "rattler_fraction_at_collapse": None if jc is None else _finite_or_none(rows[jc][COL["rattler_frac"]]),
        "Z_initial": _finite_or_none(rows[0][COL["Z"]]), "Z_no_rattlers_initial": _finite_or_none(rows[0][COL["Zm"]]),
        "rattler_fraction_initial": _finite_or_none(rows[0][COL["rattler_frac"]]),
        "collapse_definition": "the output at the start of the interval with the largest drop of log10 p'; Z "
                               "without rattlers is Zm (Eq. 4.22), rattlers have fewer than 2 contacts",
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
        "parameters": {"particles": PARTICLES, "amplitudes": cfg["amplitudes"], "phases_rad": cfg["phases_rad"],
                       "gamma_sh": cfg["gamma_sh"], "ramp_cycles": cfg["ramp_cycles"],
                       "liquefaction_p_Pa": cfg["liquefaction_p_Pa"], "max_cycles": cfg["max_cycles"],
                       "max_time_s": cfg["max_time_s"], "output_interval_s": cfg["output_interval_s"],
                       "threads": cfg["threads"], "amplitude_rule": "studies.wavepaths.equal_strain_amplitudes",  # as first recorded
                       "inertial_limit": I_LIMIT},
        "engine_version": ee.__version__,
        "conventions": "stresses and normal strains compression-positive; SI",
    }


def write_summary(outdir, s):
    atomic_write_text(Path(outdir) / "summary.json", json.dumps(s, indent=2, sort_keys=True, allow_nan=False))


def write_rose(outdir, roses):
    atomic_write_text(Path(outdir) / "rose.json", json.dumps(roses, indent=1, sort_keys=True))
    arrays = {}
    for tag, r in roses.items():
        for pl in ROSE_PLANES:
            arrays[f"{tag}__{pl}__share"] = np.asarray(r[pl]["share"])
            arrays[f"{tag}__{pl}__mean_projected_normal_force_N"] = np.asarray(r[pl]["mean_projected_normal_force_N"])
        arrays[f"{tag}__cycle"] = np.asarray(r["cycle"])
    arrays["bin_edges_deg"] = np.arange(0.0, 180.0 + ROSE_BIN_DEG / 2, ROSE_BIN_DEG)
    atomic_savez(Path(outdir) / "rose.npz", arrays)


def boundary_of(s):
    """A summary's boundary, 'periodic' or 'six_walls' (summaries before the rename say 'box')."""
    b = s.get("boundary", "periodic")
    return "six_walls" if b == "box" else b


def rnde_group(s):
    """The runs whose NDE one SHV run normalises: the same e, meaning of e and boundary."""
    return float(s["e"]), s.get("e_basis", "specimen"), boundary_of(s)


def rnde_of(summaries):
    """[(rnde, reference SHV summary or None)] for each summary, in order: NDE / NDE(SHV of the
    same rnde_group), where both liquefied; None otherwise."""
    shv = {rnde_group(s): s for s in summaries if s.get("path") == "SHV" and s.get("liquefied")}
    out = []
    for s in summaries:
        ref = shv.get(rnde_group(s))
        ok = ref is not None and s.get("liquefied") and ref.get("nde_at_liquefaction")
        out.append((s["nde_at_liquefaction"] / ref["nde_at_liquefaction"] if ok else None, ref))
    return out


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
    n = 0
    for (p, s), (val, ref) in zip(sums.items(), rnde_of(list(sums.values()))):
        if val != s.get("rnde"):
            s["rnde"] = val
            s["rnde_reference"] = None if ref is None else ref["label"]
            atomic_write_text(p, json.dumps(s, indent=2, sort_keys=True, allow_nan=False))
            n += 1
    return n


def write_readme(outdir, cfg, summary):
    cols = "\n".join(f"| `{n}` | {u} | {d} |" for n, u, d in ((c.name, c.unit, c.meaning) for c in COLUMNS))
    sc = cfg["frequency_scaling"]
    scal = ("" if sc is None else
            f"\nQuick-mode frequency: {sc['frequency_hz']:g} Hz ({sc['scale_vs_thesis']:g} x the thesis's 5 Hz); "
            f"rule: {sc['rule']}. Limiting path {sc['limiting_path']}: f_max = {sc['f_max_hz']:.4g} Hz; at "
            f"{sc['frequency_hz']:g} Hz its peak shear strain rate is {sc['peak_shear_rate_per_s']:.4g} 1/s, "
            f"I = {sc['I_at_100kPa']:.3e} at p' = 100 kPa.\n")
    text = f"""# Campaign 1 run: {cfg['label']}

Path **{cfg['path']}** at e = {cfg['e_label']:g} ({'the thesis whole-box e; periodic specimen made at its interior e = ' + format(cfg['e_target'], 'g') if cfg.get('e_basis') == 'thesis_box' else 'the specimen e'}; specimen e = {summary['e_specimen']:.4f}, selected by
{summary['specimen_selected_by']}: `{summary['specimen_file']}`),
{cfg['mode']} mode, f = {cfg['frequency_hz']:g} Hz, amplitudes (fractions) {json.dumps(cfg['amplitudes'])},
phases {json.dumps(cfg['phases_rad'])} rad, ramp over {cfg['ramp_cycles']:g} cycles, stop at
p' < {cfg['liquefaction_p_Pa'] / 1e3:g} kPa or after {cfg['max_cycles']:g} cycles. Result: stop reason
**{summary['stop_reason']}**, liquefied = {summary['liquefied']}.
{'' if summary['e_warning'] is None else chr(10) + '**Note:** ' + summary['e_warning'] + '.' + chr(10)}{scal}
Written by `studies/campaign1/` (on `studies/core/runner.py`). Units SI unless a name says kPa. **Stresses and normal
strains are compression-positive.** Shear strains are displacement-gradient components
(γ_xy: u_y along x; γ_yz: u_y along z; γ_zx: u_x along z), relative to the consolidated cell.

## Files
| file | content |
|---|---|
| `timeseries.csv` | one row per output interval ({cfg['output_interval_s']:.4g} s), `#` header lines state units and conventions; columns below |
| `summary.json` | path, e, liquefied, cycles_to_liquefaction, nde_at_liquefaction, rnde (NDE / NDE of SHV at the same e; null until SHV has run alongside in the same --out), phase_transformation_detected and cycles_to_phase_transformation, Z and Z without rattlers (Zm) initially and at the start of the collapse, rattler fractions, boundary (periodic or six_walls), preparation (procedure and parameters), e_global and e_interior (the central half of the cell, by particle centres), the directions findings, z_at_liquefaction, max_inertial_number, frequency_hz, n_particles, wall_time_s, parameters, seed, specimen file and checksum |
| `rose.json`, `rose.npz` | rose data: contact normals projected on the xy, yz, zx planes, 10° bins over [0°, 180°) (n and −n are one direction); per bin the share of contacts and the mean projected normal force (N). Snapshots: `0` (before loading), the outputs nearest cycles 0.25, 0.5, 0.75, 1 (1st cycle) and 10.25 … 11 (11th cycle), and `final`. npz keys `<snapshot>__<plane>__share`, `<snapshot>__<plane>__mean_projected_normal_force_N`, `<snapshot>__cycle`, `bin_edges_deg` |
| `final_state.npz` | the engine state at the end (`sim.get_state()`, keys `state__*`); absent after a wall-clock stop |
| `checkpoint.npz` | only while a run is unfinished: engine state, time-series rows, controller and run parameters; a rerun resumes from it |
| `stress_path_3d.png` | 3-D stress path: (τxy, τyz, p') for SH/Love, ((σz−σx)/2, τzx, p') for Rayleigh |
| `esrr_vs_eqv.png`, `vonmises_vs_p.png`, `esrr_vs_nde.png` | ESRR vs ε*_eqv; von Mises vs p'; ESRR vs NDE |
| `z_vs_time_and_p.png` | Z and Zm vs time; Z vs p' (log) |
| `phid_vs_time.png` | Φ_d vs time, with the zero-strain and extreme-strain positions marked |
| `fs_vs_time.png` | f_s and f_r vs time |
| `inertial_vs_time.png` | inertial number vs time with the 1e-3 and 2.5e-3 limits |
| `rose.png` | rose diagrams (share of contacts) per snapshot and plane, the in-plane σ1 direction in red |
| `directions.csv`, `directions.json`, `directions.png` | principal directions (degrees, folded to (−90°, 90°]) of σ, ε, Φ and their increments Δσ, Δε, ΔΦ on the xy, yz, zx planes at every output; the json holds the initial tilts of σ1 and Φ1 from z, the 3-D angles (Δε)1–(ΔΦ)1, (Δσ)1–(ΔΦ)1, ε1–Φ1, σ1–Φ1 at the start of the collapse, and Φ_d every half cycle (studies/campaign1/directions.py) |
| `phid_halfcycle.png` | Φ_d every half cycle, against cycles and against ESRR |
| `network/<snapshot>.npz`, `network.png` | the contact network at each rose snapshot (centre of i, branch i→j in m, normal force in N) and force-chain pictures of a slab 2 d thick through the centre on the xz and yz planes, width and colour by normal force |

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
    atomic_write_text(Path(outdir) / "README.md", text)


