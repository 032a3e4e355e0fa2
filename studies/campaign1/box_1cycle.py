"""Table of the nine campaign-1 paths for one cycle in the box of six walls (issue 8).

    /usr/bin/python3 -m studies.campaign1.box_1cycle results/campaign1/box_1cycle results/campaign1_box_1cycle

Reads each run's summary.json and timeseries.csv, copies them to OUT/runs/<label>/ and writes
OUT/README.md (compression-positive stresses, kPa)."""
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from studies.core.runner import read_columns as read


def main(src, out):
    src, out = Path(src), Path(out)
    rows = []
    for d in sorted(p for p in src.iterdir() if (p / "summary.json").is_file()):
        s = json.load(open(d / "summary.json"))
        c = read(d / "timeseries.csv")
        dest = out / "runs" / d.name
        dest.mkdir(parents=True, exist_ok=True)
        for f in ("summary.json", "timeseries.csv"):
            shutil.copy(d / f, dest / f)
        p, pw, pc = c["p_kPa"], c["p_wall_kPa"], c["p_cube_kPa"]
        rows.append((d.name, s["e_specimen"], p[0], p[-1], np.abs(pw - p).max(), np.abs(pc - p).max(),
                     c["n_cube"].min(), np.abs(c["box_volume_rel"]).max(), s["wall_time_s"],
                     max(np.abs(c[k]).max() for k in ("gxy", "gyz", "gzx")), np.abs(c["ezz"]).max()))
    lines = ["# Campaign 1, the nine paths for one cycle in the box of six walls", "",
             "Made by:", "",
             "    yade -n -x studies/rayleigh.py --boundary box --paths SHH SHV Love_AR0.25 Love_AR1 Love_AR4 \\",
             "        Rayleigh_RSN0 Rayleigh_RSN0.25 Rayleigh_RSN1 Rayleigh_RSN4 --cycles 1 --out results/campaign1/box_1cycle",
             "    /usr/bin/python3 -m studies.campaign1.box_1cycle results/campaign1/box_1cycle "
             "results/campaign1_box_1cycle", "",
             "Quick mode (240 Hz, 48 outputs per cycle, the first of the ten ramp cycles), 2000 particles in a box of six "
             "frictionless cell-face walls (E = 1e9 Pa) that deform with F(t); specimen made in the box "
             "(studies/campaign1/box.py, results/specimens/box/c1box_n2000_s0.npz). Stresses compression-positive, kPa. "
             "`p_wall` is the wall-force mean stress (-(1/V) sum f (x) x_c over wall contacts), `p_cube` the Love-Weber "
             "mean stress of the inner cube (the central half of the box along each edge), `p` the Love-Weber mean "
             "stress of all contacts over the box volume. `runs/<path>/` holds each summary.json and timeseries.csv.", "",
             "| path | e | p' start | p' end | max abs(p_wall - p) | max abs(p_cube - p) | min particles in cube "
             "| max abs(V / (det F V0) - 1) | max shear strain | max abs(eps_z) | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]:.4f} | {r[2]:.3f} | {r[3]:.3f} | {r[4]:.3g} | {r[5]:.3g} | {r[6]:.0f} | "
                     f"{r[7]:.1e} | {r[9]:.2e} | {r[10]:.2e} | {r[8]:.1f} |")
    (out / "README.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:3])
