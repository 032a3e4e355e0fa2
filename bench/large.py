"""Large specimens: engine_ext (1 and 2 threads, reordered) against LAMMPS on 1 and 2 MPI ranks,
on periodic replicas of the bench specimen, and the size at which the MPI route is the faster.

    /usr/bin/python3 -m bench.large [--sizes 2 16 128] [--particle-steps 2.5e7]

Each size N = 2000 k (k a cube, or k = 2 for 4000 ...) is the bench specimen tiled k times
(bench.tiled), under the bench's constant-volume shear; every engine runs the same number of
particle-steps (steps = particle_steps / N, at least 100). LAMMPS memory is its own "per MPI
rank memory allocation" summed over ranks; engine_ext's is its arrays (sim.bytes). Results go
to bench/out/large.json and bench/LARGE.md.
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

from bench.__main__ import FREQ_HZ, GAMMA0, OUT, PARAMS, ROOT, engine_run, machine, specimen, tiled
from bench.peers import run_lammps

_MEM = re.compile(r"Per MPI rank memory allocation \(min/avg/max\) = [0-9.]+ \| ([0-9.]+) \| [0-9.]+ Mbytes")


def reps_for(k):
    """Replication counts (a, b, c) with a b c = k, as even as possible."""
    best = None
    for a in range(1, k + 1):
        for b in range(1, k + 1):
            if k % (a * b):
                continue
            c = k // (a * b)
            key = max(a, b, c) - min(a, b, c)
            if best is None or key < best[0]:
                best = (key, (a, b, c))
    return best[1]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.large", description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64], help="replicas of the 2000-sphere specimen")
    ap.add_argument("--particle-steps", type=float, default=2.5e7, help="per engine and size")
    ap.add_argument("--results", default=str(ROOT / "bench" / "LARGE.md"))
    a = ap.parse_args(argv)
    if any(k < 1 for k in a.sizes) or a.particle_steps <= 0:
        raise SystemExit("bench.large: --sizes must be >= 1 and --particle-steps > 0")
    pack = dict(np.load(specimen()))
    rows = []
    for k in a.sizes:
        xs, rs, Hs = tiled(pack, reps_for(k))
        n = len(rs)
        steps = max(100, int(a.particle_steps / n))
        row = dict(n=n, replicas=reps_for(k), steps=steps)
        for th in (1, 2):
            res = engine_run(xs, rs, Hs, steps, th)
            row[f"ext_pps_{th}t"] = res["pps"]
            row["ext_bytes"] = res["bytes_per_particle"] * n
            row["dt_s"] = res["dt_s"]
            print(f"[large] N = {n}: engine_ext {th} thread(s) {res['pps']/1e6:.2f} M particle-steps/s", flush=True)
        big = dict(positions_m=xs, radii_m=rs, cell_H_m=Hs)
        for ranks in (1, 2):
            res = run_lammps(big, PARAMS, steps, ranks, row["dt_s"], GAMMA0, FREQ_HZ, OUT / f"large_{n}_{ranks}")
            mem = _MEM.findall(Path(OUT / f"large_{n}_{ranks}" / "log.lammps").read_text())
            row[f"lammps_pps_{ranks}r"] = res["pps"]
            row[f"lammps_bytes_{ranks}r"] = float(mem[-1]) * 2 ** 20 * ranks if mem else None
            print(f"[large] N = {n}: LAMMPS {ranks} rank(s) {res['pps']/1e6:.2f} M particle-steps/s", flush=True)
        row["lammps_over_ext_2core"] = row["lammps_pps_2r"] / row["ext_pps_2t"]
        rows.append(row)
    out = dict(machine=machine(), gamma0=GAMMA0, frequency_hz=FREQ_HZ, rows=rows)
    # "faster" beyond this machine's minute-to-minute noise (about 10 %)
    out["mpi_faster_at_n"] = [r["n"] for r in rows if r["lammps_over_ext_2core"] > 1.1]
    out["threads_faster_at_n"] = [r["n"] for r in rows if r["lammps_over_ext_2core"] < 1 / 1.1]
    (OUT / "large.json").write_text(json.dumps(out, indent=2))
    write(out, a, Path(a.results))
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, indent=2))


def write(o, a, path):
    m = lambda v: f"{v/1e6:.2f}" if isinstance(v, (int, float)) else "n/a"  # noqa: E731
    mb = lambda v: f"{v/2**20:.0f}" if isinstance(v, (int, float)) else "n/a"  # noqa: E731
    lines = ["# One large specimen on two cores: engine_ext threads against LAMMPS MPI ranks", "",
             f"Command: `/usr/bin/python3 -m bench.large --sizes {' '.join(map(str, a.sizes))} "
             f"--particle-steps {a.particle_steps:g}`. One run, on {o['machine']['cpu']} ({o['machine']['cores']} cores). "
             "The bench specimen tiled periodically, and the bench's constant-volume shear (bench/RESULTS.md). "
             "Figures are M particle-steps/s, memory in MB.", "",
             "| N | steps | engine_ext 1 thread | engine_ext 2 threads | LAMMPS 1 rank | LAMMPS 2 ranks | "
             "LAMMPS 2 ranks / engine_ext 2 threads | engine_ext MB | LAMMPS MB (2 ranks) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in o["rows"]:
        lines.append(f"| {r['n']} | {r['steps']} | {m(r['ext_pps_1t'])} | {m(r['ext_pps_2t'])} | {m(r['lammps_pps_1r'])} | "
                     f"{m(r['lammps_pps_2r'])} | {r['lammps_over_ext_2core']:.2f} | {mb(r['ext_bytes'])} | "
                     f"{mb(r['lammps_bytes_2r'])} |")
    mpi, thr = o["mpi_faster_at_n"], o["threads_faster_at_n"]
    ties = [r["n"] for r in o["rows"] if r["n"] not in mpi + thr]
    lines += ["", "Faster by more than this machine's noise (10 %), for one specimen on two cores:",
              f"- LAMMPS on 2 ranks at N = {', '.join(map(str, mpi)) or 'none of the sizes run'};",
              f"- engine_ext on 2 threads at N = {', '.join(map(str, thr)) or 'none of the sizes run'};",
              f"- a tie at N = {', '.join(map(str, ties)) or 'none'}.",
              "- On one machine the MPI route does not become the faster one with size here. It is the route "
              "beyond one machine (more ranks than one node's cores), which engine_ext's threads cannot take.",
              "- engine_ext memory is its own arrays; LAMMPS's is its reported allocation (ghosts, bins, "
              "neighbour lists included).",
              "- LAMMPS runs the mapped law of studies/interop/lammps.py (its differences from the thesis's law: "
              "bench/RESULTS.md).", ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    main()
