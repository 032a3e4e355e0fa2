"""Campaign 1 fidelity matrix (issue 9): one table and one figure per diagnostic cell, from the
runs its yade-batch tables wrote.

    /usr/bin/python3 -m studies.campaign1.fidelity [--out results/campaign1_fidelity]

Cells (each variant: a run folder and a filter on its summary.json files; tables in
studies/tables/):
- rate: SHV and RSN 0 at 240, 120, 60 Hz (campaign1_rate_e079.table);
- size: 2000 against 8000 periodic spheres (campaign1_size_e079.table);
- preparation: the default specimen search against the slow one (campaign1_prep_e079.table);
- e_meaning: the periodic e = 0.79 specimen, the thesis's six-wall box, and a periodic specimen
  at the box's interior e (campaign1_emeaning.table);
- density: the nine quick paths on periodic specimens of e = 0.79 and 0.75, the specimen's own e
  (campaign1_density_e079 / _e075.table);
- defaults: the nine quick paths on the chosen defaults, the thesis's e = 0.79 and 0.75 read as
  whole-box values (campaign1_quick_e079 / _e075.table).

Every row gives cycles to liquefaction, whether phase transformation occurs (and when), NDE and
RNDE at liquefaction, Z and Z without rattlers at the start of the collapse, I at phase
transformation, e (whole specimen and interior), boundary and preparation. Runs written before
these keys existed get them from their timeseries.csv (collapse = the output at the start of
the interval with the largest drop of log10 p'). Writes OUT/matrix.md, OUT/matrix.json and
OUT/<cell>_p_vs_cycle.png; the thesis-against-this-project rows of the defaults and density cells
come from studies.campaign1.report.findings."""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from studies import REPO_ROOT as ROOT
from studies.campaign1 import report as SC
from studies.campaign1.config import WALL_LAYER, interior_e_of_box, layer_share
from studies.campaign1.measures import collapse_index
from studies.campaign1.outputs import boundary_of, rnde_of

R = "results/campaign1/"
F240 = dict(root=R + "rate/f240")
CELLS = [
    ("rate", "Loading rate: SHV and Rayleigh RSN 0, 2000 spheres, e = 0.79 (cause 3)",
     [("240 Hz", F240), ("120 Hz", dict(root=R + "rate/f120")), ("60 Hz", dict(root=R + "rate/f60"))]),
    ("size", "Size: 2000 against 8000 periodic spheres at 240 Hz, e = 0.79 (cause 4)",
     [("N = 2000", F240), ("N = 8000", dict(root=R + "size/n8000"))]),
    ("preparation", "Preparation: the default specimen search (I = 1e-3, local damping 0.2) against the slow "
                    "one (I = 1e-4, no damping), e = 0.79, 240 Hz (cause 2)",
     [("default k0_search", F240), ("slow", dict(root=R + "prep"))]),
    ("e_meaning", "Meaning of e and boundary: periodic e = 0.79, the thesis's six-wall box, and a periodic "
                  "specimen at the box's interior e, 240 Hz (causes 1 and 5)",
     [("periodic e = 0.79", F240), ("six walls", dict(root=R + "emeaning", boundary="six_walls")),
      ("periodic e = 0.69", dict(root=R + "emeaning", e=0.69))]),
    ("density", "Density: the nine quick paths on periodic specimens of e = 0.79 and 0.75 (the specimen's own e), "
                "240 Hz",
     [("e = 0.79", dict(root=R + "density", e=0.79)), ("e = 0.75", dict(root=R + "density", e=0.75))]),
    ("defaults", "The chosen defaults: the nine quick paths at the thesis's e = 0.79 and 0.75 read as whole-box "
                 "values (--e-basis thesis_box: periodic specimens at the interior e 0.720 and 0.683), 240 Hz",
     [("thesis e = 0.79", dict(root=R + "quick", e=0.79, e_basis="thesis_box")),
      ("thesis e = 0.75", dict(root=R + "quick", e=0.75, e_basis="thesis_box"))]),
]


def _runs(variant):
    out = []
    for p in sorted((ROOT / variant["root"]).glob("*/summary.json")):
        try:
            s = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if "e" in variant and abs(float(s["e"]) - variant["e"]) > 1e-9:
            continue
        if boundary_of(s) != variant.get("boundary", "periodic"):
            continue
        if s.get("e_basis", "specimen") != variant.get("e_basis", "specimen"):
            continue
        s["_dir"] = p.parent
        out.append(s)
    return out


def _row(s, rnde):
    ser = SC._read_series(s["_dir"])
    liq = bool(s.get("liquefied"))
    jc = collapse_index(ser["p_kPa"]) if (liq and ser is not None) else None
    pt = s.get("phase_transformation")

    def at(col):
        return None if jc is None or col not in ser else float(ser[col][jc])
    rattler0 = s.get("rattler_fraction_initial")
    if rattler0 is None and ser is not None:
        rattler0 = float(ser["N0_frac"][0] + ser["N1_frac"][0])
    prep = s.get("preparation") or {}
    pp = (prep.get("parameters") or {}).get("procedure_parameters") or {}
    return dict(label=s["label"], path=s["path"], n=s["n_particles"], f_hz=s["frequency_hz"],
                e_specimen=s.get("e_specimen"), e_interior=s.get("e_interior"), boundary=boundary_of(s),
                preparation=(prep.get("name") or "studies.specimen.k0_compaction_friction_search") +
                (f" (I = {pp['compaction_inertial_number']:g}, damping {pp['local_damping']:g})" if pp else ""),
                stop=s.get("stop_reason"), liquefied=liq,
                cycles=s.get("cycles_to_liquefaction") if liq else s.get("cycles_run"),
                pt=pt is not None, pt_cycle=None if pt is None else pt["cycle"], I_pt=None if pt is None else pt["I"],
                nde=s.get("nde_at_liquefaction"), rnde=rnde,
                Z_collapse=s.get("Z_at_collapse", at("Z")), Zm_collapse=s.get("Z_no_rattlers_at_collapse", at("Zm")),
                rattler_initial=rattler0, K0=s.get("K0_initial"),
                wall_s=max(s.get("wall_time_total_s") or 0.0, s.get("wall_time_s") or 0.0),   # resumed: all parts
                _series=ser, _summary=s)


def _rnde(runs):
    return {s["label"]: rnde for s, (rnde, _) in zip(runs, rnde_of(runs))}


def _f(x, fmt="{:.3f}"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return fmt.format(x)


def gather():
    cells = []
    for key, title, variants in CELLS:
        vs = []
        for name, v in variants:
            runs = _runs(v)
            rn = _rnde(runs)
            rows = sorted((_row(s, rn[s["label"]]) for s in runs),
                          key=lambda r: (SC.FAMILY_ORDER.index(SC._family(r["path"])), SC._param(r["path"]) or 0.0))
            vs.append(dict(name=name, root=v["root"], rows=rows))
        cells.append(dict(key=key, title=title, variants=vs))
    return cells


def markdown(cells):
    L = ["# Campaign 1 fidelity matrix", "",
         "Written by `studies/campaign1/fidelity.py` from the runs of the tables in studies/tables/. Quick mode: "
         "2000 spheres unless N says otherwise, frequency as given (the thesis: 5 Hz, 16,672 spheres). p' in kPa, "
         "compression-positive. PT: the runner's operational phase transformation (summary.json "
         "`max_inertial_number_definition`). Collapse: the output at the start of the interval with the largest "
         "drop of log10 p'. Zm = Z without rattlers (fewer than 2 contacts). RNDE = NDE / NDE(SHV) within "
         "the same variant. Runs that hit 40 cycles without liquefying show their cycles run.", ""]
    for c in cells:
        L += [f"## {c['key']}: {c['title']}", "",
              "| variant | path | N | f [Hz] | e | e interior | K0 | liquefied at cycle | PT (cycle) | NDE | RNDE | "
              "Z / Zm at collapse | rattlers initially | I at PT | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for v in c["variants"]:
            if not v["rows"]:
                L.append(f"| {v['name']} | (no runs in {v['root']}) |" + " |" * 13)
            for r in v["rows"]:
                liq = _f(r["cycles"]) if r["liquefied"] else f"not by {_f(r['cycles'], '{:.1f}')} ({r['stop']})"
                L.append(f"| {v['name']} | {r['path']} | {r['n']} | {r['f_hz']:g} | {_f(r['e_specimen'], '{:.4f}')} | "
                         f"{_f(r['e_interior'], '{:.3f}')} | {_f(r['K0'])} | {liq} | "
                         f"{'yes (' + _f(r['pt_cycle'], '{:.2f}') + ')' if r['pt'] else 'no'} | {_f(r['nde'], '{:.4g}')} | "
                         f"{_f(r['rnde'])} | {_f(r['Z_collapse'])} / {_f(r['Zm_collapse'])} | "
                         f"{_f(r['rattler_initial'])} | {_f(r['I_pt'], '{:.1e}')} | {_f(r['wall_s'], '{:.0f}')} |")
        L.append("")
    return "\n".join(L)


def figure(cell, out):
    from matplotlib.figure import Figure
    paths = sorted({r["path"] for v in cell["variants"] for r in v["rows"]},
                   key=lambda p: (SC.FAMILY_ORDER.index(SC._family(p)), SC._param(p) or 0.0))
    if not paths:
        return None
    ncol = min(3, len(paths))
    nrow = int(math.ceil(len(paths) / ncol))
    fig = Figure(figsize=(4.2 * ncol, 3.2 * nrow), constrained_layout=True)
    for k, p in enumerate(paths):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        for v in cell["variants"]:
            for r in v["rows"]:
                if r["path"] == p and r["_series"] is not None:
                    ax.plot(r["_series"]["cycle"], r["_series"]["p_kPa"], lw=0.7,
                                label=v["name"])
        ax.axvline(10.0, color="0.5", lw=0.6, ls=":")
        ax.set_title(p, fontsize=8)
        ax.set_xlabel("cycle")
        ax.set_ylabel("p' [kPa]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6)
    fig.suptitle(f"{cell['key']}: p' against cycles (dotted: end of the amplitude ramp)", fontsize=9)
    f = Path(out) / f"{cell['key']}_p_vs_cycle.png"
    fig.savefig(f, dpi=110)
    return f


def thesis_rows(cells, key):
    """studies.campaign1.report.findings on one cell's runs (both densities)."""
    dens = next(c for c in cells if c["key"] == key)
    runs = []
    for v in dens["variants"]:
        for r in v["rows"]:
            s = dict(r["_summary"], rnde=r["rnde"], _family=SC._family(r["path"]), _param=SC._param(r["path"]))
            s["_esrr_fluct"] = SC.esrr_fluctuation(r["_series"], s.get("outputs_per_cycle"))
            s["_z_collapse"] = SC.z_at_collapse_start(r["_series"])
            runs.append(s)
    return SC.findings(runs) if runs else []


BOX_SPECIMEN = "results/specimens/box/c1box_n2000_s0.npz"
THESIS_BOX_D = WALL_LAYER["box_d"]   # the thesis's box: 10 mm of 0.4 mm spheres
LAYER_CUTS_D = (1.0, 2.0, 3.0)


def wall_layers(out):
    """The box specimen's solid fraction against the distance to the nearest wall, and what the
    same wall layer means for the thesis's 25 d box: its interior e for a whole-box e of 0.79 and
    0.75, the layer's solid-fraction deficit taken as measured here. Markdown lines, a dict and
    OUT/wall_layers.png; nothing when the box specimen is not made."""
    from studies.specimen import format as specimen_format
    from studies.campaign1 import box
    p = ROOT / BOX_SPECIMEN
    if not p.is_file():
        return [f"(no box specimen at {BOX_SPECIMEN}: run studies/tables/campaign1_emeaning.table)"], {}
    spec = specimen_format.load_specimen(str(p))
    L = np.diag(np.asarray(spec.cell_H_m))
    prof = box.wall_layer_profile(spec.positions_m, spec.radii_m, L)
    e_box = float(spec.summary()["void_ratio"])
    rows, res = [], dict(box_d=prof["box_d"].tolist(), e_box=e_box, cuts={})
    for cut in LAYER_CUTS_D:
        eg_box, ei = box.global_void_ratio_of_a_box(prof, float(np.mean(prof["box_d"])), cut)
        eg_25, _ = box.global_void_ratio_of_a_box(prof, THESIS_BOX_D, cut)
        f_in, f_layer = box.layer_split(prof, cut)
        deficit = f_in - f_layer
        w25 = layer_share(cut, THESIS_BOX_D)
        implied = {str(eg): interior_e_of_box(eg, deficit, cut, THESIS_BOX_D) for eg in (0.79, 0.75)}
        res["cuts"][str(cut)] = dict(e_interior=ei, e_global_this_box=eg_box, e_global_25d=eg_25,
                                     solid_fraction_deficit=deficit, layer_share_25d=w25,
                                     thesis_interior_e_for_global=implied)
        rows.append(f"| {cut:g} | {ei:.3f} | {eg_box:.3f} | {eg_25:.3f} | {deficit:.4f} | {w25:.3f} | "
                    f"{implied['0.79']:.3f} | {implied['0.75']:.3f} |")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(6.5, 3.8), constrained_layout=True)
    ax = fig.add_subplot(111)
    ed = prof["bin_edges_d"]
    ax.step(ed[:-1], prof["solid_fraction"], where="post", color="k", lw=0.9)
    ax.axhline(1.0 / (1.0 + e_box), color="b", ls=":", lw=0.8, label=f"whole box (e = {e_box:.3f})")
    ax.set_xlabel("distance to the nearest wall [d]")
    ax.set_ylabel("solid fraction")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(f"box specimen ({BOX_SPECIMEN}), {len(spec.radii_m)} spheres, "
                 f"{np.mean(prof['box_d']):.1f} d wide", fontsize=8)
    fig.savefig(Path(out) / "wall_layers.png", dpi=110)
    L_md = ["## Wall layers: the box specimen's e near and away from its walls", "",
            f"Solid fraction against the distance to the nearest wall (2e6 seeded Monte-Carlo points), box specimen "
            f"`{BOX_SPECIMEN}` ({np.mean(prof['box_d']):.1f} d wide, e = {e_box:.4f}); figure `wall_layers.png`. "
            "Each row splits the box at a distance `cut` from the walls: the interior's e, the whole-box e this "
            "split reproduces, the whole-box e the same layer and interior give in the thesis's 25 d box, the "
            "layer's solid-fraction deficit, its share of a 25 d box, and the interior e a 25 d box of whole-box "
            "e = 0.79 or 0.75 then has (the deficit taken as measured here).", "",
            "| cut [d] | e interior | e whole box (this box) | e whole box (25 d box) | solid deficit of the layer | "
            "layer share (25 d) | thesis interior e at e = 0.79 | at e = 0.75 |", "|---|---|---|---|---|---|---|---|"]
    return L_md + rows + [""], res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "campaign1_fidelity"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cells = gather()
    md = markdown(cells)
    th = {}
    for key, what in (("defaults", "the chosen defaults (thesis_box)"), ("density", "the specimen's own e")):
        th[key] = thesis_rows(cells, key)
        md += (f"\n## Thesis against this project: {what}, both quick campaigns\n\n| finding | thesis | this project "
               "| status |\n|---|---|---|---|\n" + "".join(f"| {f} | {t} | {r} | {st} |\n" for f, t, r, st in th[key]))
    wl_md, wl = wall_layers(out)
    md += "\n" + "\n".join(wl_md)
    (out / "matrix.md").write_text(md, encoding="utf-8")
    clean = [dict(c, variants=[dict(v, rows=[{k: x for k, x in r.items() if not k.startswith("_")} for r in v["rows"]])
                               for v in c["variants"]]) for c in cells]
    (out / "matrix.json").write_text(json.dumps(dict(cells=clean, wall_layers=wl, thesis={k: [dict(finding=f, thesis=t, this_project=r, status=st)
                                                                 for f, t, r, st in v] for k, v in th.items()}),
                                                indent=1, sort_keys=True, default=str), encoding="utf-8")
    for c in cells:
        figure(c, out)
    n = sum(len(v["rows"]) for c in cells for v in c["variants"])
    print(f"[fidelity] {n} runs in {len(cells)} cells -> {out / 'matrix.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
