"""A LAMMPS run of an exported campaign-1 deck (studies.interop.lammps_path), read back into the
campaign's own run folder: timeseries.csv with campaign 1's columns (engine axes, compression-
positive), summary.json, rose files, figures and README, so that studies/campaign1/report.py
and the figures work on it unchanged; and the figure of its stress path beside engine_ext's.

Columns as the engine writes them (studies.campaign1.measures), with these sources:
stresses from the virial pressure tensor; F from the box; W and eps*_eqv from the deck's
per-step sums; Z, Zm, N0, N1, f_s, f_r, the fabric and the overlaps from the contact dump of
that output (force-carrying contacts: F_n > 0, as the engine counts them). At outputs without
a dump, Z is the overlap count (`compute contact/atom`) and the other contact columns are NaN.
f_s: |F_t| at mu F_n; f_r: LAMMPS's rolling force at its own limit mu_r F_n (LAMMPS caps
rolling and twisting apart; the engine caps one moment, Eq. 3.21).
"""
from __future__ import annotations

import json
import math
import re
import types
from pathlib import Path

import numpy as np

from studies.core import runner
from studies.interop import lammps
from studies.interop.lammps_export import CONTACTS, CONTACTS_FINAL, MANIFEST, PERM, velocity_gradient
from studies.physics.fabric import deviator_fabric, principal_values_desc, rose, shear_rate_of, von_mises

SLIDING_TOL = 1e-6       # a contact is at its Coulomb (rolling) limit within this relative margin


def read_thermo(log_path, names) -> np.ndarray:
    """Rows of every thermo block with these column names, in step order; a step printed twice
    (the end of one run and the start of the next) is kept once, the first time."""
    head = r"\s+".join(re.escape(_thermo_name(n)) for n in names)
    rows, seen = [], set()
    for block in lammps.thermo_blocks(Path(log_path).read_text(), head):
        for r in block:
            if r[0] not in seen:
                seen.add(r[0])
                rows.append(r)
    rows.sort(key=lambda r: r[0])
    return np.asarray(rows, float).reshape(-1, len(names))


def _thermo_name(n):
    return {"step": "Step", "time": "Time", "lx": "Lx", "ly": "Ly", "lz": "Lz", "xy": "Xy", "xz": "Xz", "yz": "Yz"}.get(n, n)


def read_local_dump(path) -> dict:
    """{step: array (M, 9)} of a contact dump: i, j, dist, F_n, |F_t|, |F_roll|, dx, dy, dz
    (LAMMPS axes)."""
    out = {}
    p = Path(path)
    if not p.exists():
        return out
    lines = p.read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            n = int(lines[k + 3])
            start = k + 9                      # TIMESTEP, step, NUMBER, n, BOX, 3 bounds, ENTRIES
            a = np.array([ln.split() for ln in lines[start:start + n]], dtype=float).reshape(n, 9)
            out[step] = a
            k = start + n
        else:
            k += 1
    return out


def contact_measures(a, n_particles, mu, mu_r, diameter_m):
    """The engine's contact_stats from one dump block (engine axes); overlaps as the engine
    gives them, (r_i + r_j - dist) / (r_i + r_j), for equal spheres of diameter_m."""
    a = a[a[:, 3] > 0.0]                          # force-carrying, as the engine counts
    nc = len(a)
    cnt = np.bincount(a[:, :2].astype(np.int64).ravel() - 1, minlength=n_particles) if nc else np.zeros(n_particles, int)
    n0, n1 = int((cnt == 0).sum()), int((cnt == 1).sum())
    stable = n_particles - n0 - n1
    nrm = a[:, 6:9] / a[:, 2:3] if nc else np.zeros((0, 3))
    nrm = nrm[:, list(PERM)]                      # to engine axes
    fab = (nrm.T @ nrm) / nc if nc else np.zeros((3, 3))
    return dict(n_contacts=nc, Z=2.0 * nc / n_particles, Zm=(2 * nc - n1) / stable if stable > 0 else 0.0,
                n0=n0, n1=n1, fabric=fab, normals=nrm, normal_force_N=a[:, 3],
                sliding_fraction=float((a[:, 4] >= mu * a[:, 3] * (1 - SLIDING_TOL)).mean()) if nc else 0.0,
                rolling_limit_fraction=float((a[:, 5] >= mu_r * a[:, 3] * (1 - SLIDING_TOL)).mean()) if nc else 0.0,
                overlap_ratio=(diameter_m - a[:, 2]) / diameter_m)


def rows_from_lammps(thermo, dumps, man, p0_Pa=None):
    """campaign-1 rows (studies.campaign1.measures.COLUMNS) from the thermo rows and dumps."""
    from studies.campaign1.config import CAMPAIGN as C
    from studies.campaign1.measures import COLUMNS
    cfg = man["config"]
    f, R, dt, N = cfg["frequency_hz"], cfg["ramp_cycles"], man["dt_s"], man["n_particles"]
    d_m = man["law"]["diameter_m"]
    H0_inv = np.linalg.inv(np.asarray(man["cell_H0_m_engine"]))
    col = {n: k for k, n in enumerate(man["thermo_columns"])}
    v0 = thermo[0]
    out = []
    for r in thermo:
        xx, yy, zz, xy, xz, yz = (r[col[f"c_stress[{k}]"]] for k in range(1, 7))
        PL = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        s = PL[np.ix_(PERM, PERM)]
        HL = np.array([[r[col["lx"]], r[col["xy"]], r[col["xz"]]], [0.0, r[col["ly"]], r[col["yz"]]],
                       [0.0, 0.0, r[col["lz"]]]])
        F = HL[np.ix_(PERM, PERM)] @ H0_inv
        p = float(np.trace(s) / 3.0)
        if p0_Pa is None:
            p0_Pa = p
        step, t = int(round(r[col["step"]])), float(r[col["time"]])
        nsamp = step + 1                                  # fix ave/time samples steps 0..step
        W = dt * (nsamp * r[col["f_acc[1]"]] - 0.5 * (v0[col["v_Wr"]] + r[col["v_Wr"]]))
        eqv = dt * (nsamp * r[col["f_acc[2]"]] - 0.5 * (v0[col["v_er"]] + r[col["v_er"]]))
        sp = principal_values_desc(s)
        L = velocity_gradient(cfg["amplitudes"], cfg["phases_rad"], f, R, t)
        rate = shear_rate_of(L)
        I = rate * C.diameter_m * math.sqrt(C.density_kg_m3 / p) if p > 0 else float("inf")
        cm = contact_measures(dumps[step], N, C.mu, C.mu_rolling, d_m) if step in dumps else None
        if cm is not None:
            phi = principal_values_desc(cm["fabric"])
            ov = cm["overlap_ratio"] if cm["n_contacts"] else np.zeros(1)
            contact = [cm["Z"], cm["Zm"], cm["n0"] / N, cm["n1"] / N, cm["sliding_fraction"],
                       cm["rolling_limit_fraction"], deviator_fabric(phi) if cm["n_contacts"] else 0.0,
                       phi[0], phi[1], phi[2], I, float(ov.mean()), float(ov.max()), float(cm["n_contacts"]),
                       (cm["n0"] + cm["n1"]) / N]
            fab = 0.5 * (cm["fabric"] + cm["fabric"].T)
            contact += [fab[0, 0], fab[1, 1], fab[2, 2], fab[0, 1], fab[1, 2], fab[2, 0]]
        else:
            nan = float("nan")
            contact = [r[col["c_ncont"]] / N] + [nan] * 9 + [I] + [nan] * 10
        out.append([t, t * f, float(step), s[0, 0] / 1e3, s[1, 1] / 1e3, s[2, 2] / 1e3, s[0, 1] / 1e3,
                    s[1, 2] / 1e3, s[2, 0] / 1e3, p / 1e3, (sp[0] - sp[2]) / 1e3,
                    (s[2, 2] - 0.5 * (s[0, 0] + s[1, 1])) / 1e3,
                    (s[0, 0] + s[1, 1]) / (2 * s[2, 2]) if s[2, 2] != 0 else float("nan"),
                    1.0 - p / p0_Pa, von_mises(s) / 1e3, -math.log(F[0, 0]), -math.log(F[1, 1]), -math.log(F[2, 2]),
                    F[1, 0], F[1, 2], F[0, 2], eqv, W, W / p0_Pa] + contact)
    assert len(out[0]) == len(COLUMNS)
    return out, p0_Pa


def write_run(deck_dir, res, out=None, figures=True, quiet=False) -> dict:
    """Reads a finished run of the deck in deck_dir (res: lammps.run_deck's result) into
    out (default deck_dir/<label>); returns the summary (summary.json)."""
    from studies.campaign1 import figures as figs
    from studies.campaign1 import outputs
    from studies.campaign1.config import CAMPAIGN as C
    from studies.campaign1.measures import COL, COLUMNS, ROSE_CYCLES, PTTracker
    deck_dir = Path(deck_dir)
    man = json.loads((deck_dir / MANIFEST).read_text())
    cfg = man["config"]
    outdir = Path(out) if out else deck_dir / cfg["label"]
    outdir.mkdir(parents=True, exist_ok=True)
    thermo = read_thermo(res["log"], man["thermo_columns"])
    if len(thermo) < 2:
        raise ValueError(f"{res['log']}: fewer than two thermo rows; the run did not get going")
    dumps = read_local_dump(deck_dir / CONTACTS)
    final = read_local_dump(deck_dir / CONTACTS_FINAL)
    last_step = int(round(thermo[-1][0]))
    if final:
        dumps[last_step] = next(iter(final.values()))
    rows, p0 = rows_from_lammps(thermo, dumps, man)
    opc = 1.0 / (cfg["output_interval_s"] * cfg["frequency_hz"])
    pt = PTTracker(opc)
    for k in range(1, len(rows)):
        pt.update(rows, k, p0 / 1e3, cfg["liquefaction_p_Pa"] / 1e3)
    liquefied = rows[-1][COL["p_kPa"]] * 1e3 < cfg["liquefaction_p_Pa"]
    stop = "liquefied" if liquefied else "max_cycles"
    roses = {}
    steps = sorted(dumps)
    for c in ROSE_CYCLES:
        want = c / cfg["frequency_hz"] / man["dt_s"]
        st = min(steps, key=lambda s: abs(s - want)) if steps else None
        if st is not None and abs(st - want) <= man["steps_per_output"] / 2 and (c == 0 or st != steps[0]):
            cm = contact_measures(dumps[st], man["n_particles"], C.mu, C.mu_rolling, man["law"]["diameter_m"])
            roses["0" if c == 0 else str(int(round(c * opc)))] = dict(
                cycle=c, t_s=st * man["dt_s"], **rose(cm["normals"], cm["normal_force_N"]))
    if last_step in dumps:
        cm = contact_measures(dumps[last_step], man["n_particles"], C.mu, C.mu_rolling, man["law"]["diameter_m"])
        roses["final"] = dict(cycle=rows[-1][COL["cycle"]], t_s=rows[-1][COL["t_s"]], **rose(cm["normals"], cm["normal_force_N"]))
    title = "campaign 1 time series (LAMMPS): " + cfg["label"]
    lines = [f"engine: LAMMPS pair_style granular from {deck_dir / 'in.path'} (studies/interop/lammps_path.py), "
             f"{res['ranks']} MPI rank(s); read back in engine axes",
             f"path {cfg['path']}, f = {cfg['frequency_hz']:g} Hz, ramp {cfg['ramp_cycles']:g} cycles, "
             f"p'0 = {p0 / 1e3:.6g} kPa; N = {man['n_particles']} (tile {man['tile']}), e = {man['e_specimen']:.5f}",
             "Z at outputs without a contact dump: overlap count (compute contact/atom); other contact columns NaN there"]
    with open(outdir / "timeseries.csv", "w", encoding="utf-8") as fh:
        fh.write(runner.csv_header(title, COLUMNS, lines))
        for r in rows:
            fh.write(runner.format_row(r) + "\n")
    loops = [lp for lp in res.get("loops", [res]) if lp["steps"] > 0]   # not the last step's run 0
    wall_s, n_steps = sum(lp["wall_s"] for lp in loops), sum(lp["steps"] for lp in loops)
    pps = man["n_particles"] * n_steps / wall_s if wall_s > 0 else float("nan")
    sim = types.SimpleNamespace(step_count=last_step, n_particles=man["n_particles"], dt_s=man["dt_s"])
    s = outputs.summary(cfg, rows, pt, stop, p0, man["e_specimen"], None, sim, wall_s, man["specimen_file"],
                        man["specimen_sha256"], None, opc,
                        res["process_wall_s"] if math.isfinite(res.get("process_wall_s", float("nan"))) else wall_s)
    s["engine"] = "lammps"
    s["lammps"] = dict(deck=str(deck_dir / "in.path"), ranks=res["ranks"], atoms=res["atoms"], steps=n_steps,
                       loop_wall_s=wall_s, particle_steps_per_s=pps, tile=man["tile"],
                       law_differences=man["law_differences"], contacts_every_outputs=man["contacts_every_outputs"])
    outputs.write_summary(outdir, s)
    outputs.write_rose(outdir, roses)
    if figures:
        figs.make_figures(outdir, rows, roses, cfg)
    outputs.write_readme(outdir, cfg, s)
    with open(outdir / "README.md", "a", encoding="utf-8") as fh:
        fh.write("\n## This run is LAMMPS's\nRun by LAMMPS from the exported deck (studies/interop/lammps_path.py) and read "
                 "back by studies/interop/lammps_readback.py; there is no engine state or checkpoint. Where its law "
                 "differs from the thesis's: summary.json, `lammps.law_differences`.\n")
    return s


def _series(d):
    from studies.campaign1.report import _read_series
    got = _read_series(d)
    if got is None:
        raise FileNotFoundError(f"{d}/timeseries.csv: missing or empty")
    return got


def compare_figure(lammps_run, engine_runs, out=None) -> Path:
    """p' and the path's shear stresses against cycles, and q against p', of the LAMMPS run beside
    engine_ext's run(s); writes lammps_vs_engine.png and .json (max differences over the first
    cycle and the whole common run, t > 0, relative to LAMMPS's p'0) next to the LAMMPS run (or in out)."""
    from matplotlib.figure import Figure
    runs = [("LAMMPS", Path(lammps_run))] + [(f"engine_ext: {Path(e).parent.name}/{Path(e).name}", Path(e)) for e in engine_runs]
    data = [(lab, _series(d)) for lab, d in runs]
    fam = json.loads((Path(lammps_run) / "summary.json").read_text())["family"]
    shear = ("szx_kPa", "sv_minus_sh_kPa") if fam == "rayleigh" else ("sxy_kPa", "syz_kPa")
    fig = Figure(figsize=(11, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 2)
    for (lab, c), style in zip(data, ("r-", "k-", "b--", "g:")):
        axes[0, 0].plot(c["cycle"], c["p_kPa"], style, lw=0.8, label=lab)
        axes[0, 1].plot(c["cycle"], c[shear[0]], style, lw=0.8, label=lab)
        axes[1, 0].plot(c["cycle"], c[shear[1]], style, lw=0.8, label=lab)
        axes[1, 1].plot(c["p_kPa"], c["q_kPa"], style, lw=0.7, label=lab)
    for ax, (xl, yl) in zip(axes.ravel(), (("cycle", "p' [kPa]"), ("cycle", shear[0]), ("cycle", shear[1]),
                                           ("p' [kPa]", "q [kPa]"))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{Path(lammps_run).name}: LAMMPS against engine_ext (compression-positive)", fontsize=9)
    out = Path(out) if out else Path(lammps_run)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "lammps_vs_engine.png", dpi=110)
    c0 = data[0][1]
    p0 = c0["p_kPa"][0]
    diffs = {}
    for lab, c in data[1:]:
        for horizon in (1.0, float("inf")):
            # t > 0: at t = 0 each engine reports the stress it starts from (engine_ext's as stored with
            # the specimen, LAMMPS's from its first force evaluation)
            m = (c0["cycle"] > 0) & (c0["cycle"] <= min(horizon, c["cycle"][-1], c0["cycle"][-1]))
            d = {k: float(np.max(np.abs(np.interp(c0["cycle"][m], c["cycle"], c[k]) - c0[k][m])) / p0)
                 for k in ("p_kPa",) + shear}
            diffs[f"{lab} | {'first cycle' if horizon == 1.0 else 'whole common run'}"] = d
    (out / "lammps_vs_engine.json").write_text(json.dumps(dict(p0_kPa=p0, max_abs_diff_over_p0=diffs), indent=1))
    return out / "lammps_vs_engine.png"
