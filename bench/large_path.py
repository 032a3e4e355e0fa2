"""One campaign-1 path on a large periodic specimen: the exported LAMMPS deck on MPI ranks
against engine_ext on threads, from the same state, for the same steps.

    /usr/bin/python3 -m bench.large_path [--path Rayleigh_RSN1] [--tile 4] [--cycles 0.25] [--ranks 2]

The quick campaign-1 specimen (2000 spheres, e = 0.79) is tiled tile^3 times
(studies.interop.lammps_path.export); LAMMPS runs the deck (F(t), streaming, liquefaction check,
per-step W and eps*_eqv, contact dumps every --contacts-every outputs) and is read back into
the campaign's time-series format; engine_ext runs the same path on the same tiled state with
its springs at zero (as LAMMPS's data file must start) on --ranks threads. Memory: LAMMPS's
"per MPI rank memory allocation" summed over ranks, engine_ext's arrays (sim.bytes).
Results: bench/out/large_path/ (the deck, the LAMMPS run folder) and bench/LARGE_PATH.md.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "large_path"


def engine_run(deck_dir, man, threads):
    """engine_ext on the deck's own specimen, for the deck's steps."""
    from studies.interop.lammps_path import engine_simulation
    sim = engine_simulation(deck_dir, threads)
    n = man["n_particles"]
    t0 = time.perf_counter()
    done = 0
    while done < man["n_steps"]:
        m = min(20000, man["n_steps"] - done)
        sim.run(m)
        done += m
    wall = time.perf_counter() - t0
    return dict(threads=threads, steps=done, wall_s=wall, pps=n * done / wall, bytes=int(sim.bytes),
                p_kPa=float(np.trace(sim.stress_Pa())) / 3e3)


def main(argv=None):
    from studies.campaign1.config import run_config
    from studies.interop import lammps_path
    from bench.large import _MEM
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.large_path", description=__doc__.split("\n\n")[0])
    ap.add_argument("--path", default="Rayleigh_RSN1")
    ap.add_argument("--tile", type=int, default=4)
    ap.add_argument("--cycles", type=float, default=0.25)
    ap.add_argument("--ranks", type=int, default=2, help="LAMMPS MPI ranks, and engine_ext threads")
    ap.add_argument("--contacts-every", type=int, default=6)
    ap.add_argument("--cache", default=None)
    ap.add_argument("--results", default=str(ROOT / "bench" / "LARGE_PATH.md"))
    a = ap.parse_args(argv)
    if a.ranks < 1 or a.cycles <= 0:
        raise SystemExit("bench.large_path: --ranks must be >= 1 and --cycles > 0")
    cfg = run_config(a.path, 0.79, cache_dir=a.cache)
    deck = OUT / f"{cfg['label']}_tile{a.tile}"
    man = lammps_path.export(cfg, deck, tile=a.tile, contacts_every=a.contacts_every, cycles=a.cycles)
    print(f"[large_path] {man['n_particles']} spheres, {man['n_steps']} steps ({a.cycles:g} cycles)", flush=True)
    s = lammps_path.run(deck, ranks=a.ranks)
    log = (deck / "log.lammps").read_text()
    mem = _MEM.findall(log)
    lmp_mb = float(mem[0]) * a.ranks if mem else float("nan")
    print(f"[large_path] LAMMPS {a.ranks} ranks: {s['lammps']['particle_steps_per_s'] / 1e6:.3f} M pps", flush=True)
    eng = engine_run(deck, man, a.ranks)
    print(f"[large_path] engine_ext {a.ranks} threads: {eng['pps'] / 1e6:.3f} M pps", flush=True)
    o = dict(path=cfg["path"], n_particles=man["n_particles"], tile=a.tile, cycles=a.cycles, steps=man["n_steps"],
             dt_s=man["dt_s"], lammps=dict(ranks=a.ranks, pps=s["lammps"]["particle_steps_per_s"],
                                           wall_s=s["lammps"]["loop_wall_s"], memory_MB=lmp_mb,
                                           p_end_kPa=s["min_p_kPa"] if s["liquefied"] else None,
                                           run_folder=str(deck / cfg["label"])),
             engine_ext=dict(eng, memory_MB=eng["bytes"] / 1e6))
    o["ratio_engine_over_lammps"] = eng["pps"] / o["lammps"]["pps"]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "large_path.json").write_text(json.dumps(o, indent=1))
    L = o["lammps"]
    md = [f"# One campaign-1 path on {o['n_particles']} spheres: LAMMPS MPI against engine_ext threads", "",
          f"`/usr/bin/python3 -m bench.large_path --path {a.path} --tile {a.tile} --cycles {a.cycles:g} --ranks {a.ranks}`",
          "", f"Path {cfg['path']} at {cfg['frequency_hz']:g} Hz, the quick e = 0.79 specimen tiled {a.tile}^3 times, "
          f"{o['steps']} steps of {o['dt_s']:.4g} s ({a.cycles:g} cycles), both from the same state with the springs "
          "at zero.", "",
          "| engine | cores | M particle-steps/s | wall s | memory MB |", "|---|---|---|---|---|",
          f"| LAMMPS (exported deck) | {a.ranks} ranks | {L['pps'] / 1e6:.3f} | {L['wall_s']:.0f} | {lmp_mb:.0f} |",
          f"| engine_ext | {a.ranks} threads | {eng['pps'] / 1e6:.3f} | {eng['wall_s']:.0f} | {eng['bytes'] / 1e6:.0f} |",
          "", f"engine_ext / LAMMPS: {o['ratio_engine_over_lammps']:.2f}. The LAMMPS run's time series: "
          f"`{L['run_folder']}/timeseries.csv`. The deck's per-step extras (the virial every step for W, the "
          "liquefaction check, the streaming force) are in LAMMPS's figure and not in the bench deck's "
          "(bench/LARGE.md)."]
    Path(a.results).write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
