"""The Verlet skin against speed, pairs and memory (docs/performance_history.md, "Skin"):

    /usr/bin/python3 -m bench.skin [--skins 0.15,0.05,0.03] [--steps 10000] [--repeat 3] [--tiles 2,2,2]
                                   [--reorder] [--threads 1] [--json PATH]
    /usr/bin/python3 -m bench.skin --path [--skins 0.15,0.05] [--repeat 2]

Without --path: the bench's 2000-sphere K0 specimen (or its periodic replicas, --tiles), CV cyclic
simple shear as in `python3 -m bench`, each skin once per repeat in turn (the noise of this shared
machine then falls on all alike), in this one process. Prints M particle-steps/s, Verlet pairs and
bytes per particle, neighbour rebuilds and digests of the final positions and stress per skin.

With --path: campaign 1's quick Rayleigh path (RSN = 1, the README's command's second path) to
liquefaction, once per skin and repeat, each in its own process: the campaign's own code, with
every engine_ext.options() it makes given the skin. Prints the path's wall time, its pair and
integration phases, rebuilds, bytes per particle and the cycles to liquefaction."""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import engine_ext as ee
from bench.__main__ import ROOT, engine_run, specimen, tiled


def shear_run(x, r, H, skin, steps, threads=1, reorder=False) -> dict:
    """One timing run of the bench's shear at this skin."""
    q = engine_run(x, r, H, steps, threads, reorder=reorder, skin_fraction=skin)
    return dict(pps=q["pps"], pairs_per_particle=q["n_pairs"] / q["n"], bytes_per_particle=q["bytes_per_particle"],
                rebuilds=q["rebuilds"], positions=q["positions_sha1"], stress=q["stress_sha1"])


def path_run(skin) -> dict:
    """Campaign 1's quick RSN = 1 path at this skin, in a fresh process (path_worker)."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-m", "bench.skin", "--path-worker", repr(skin)], cwd=ROOT, env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def path_worker(skin: float) -> None:
    import tempfile
    sims = []
    options, simulation = ee.options, ee.simulation

    def with_skin(**kw):
        kw.setdefault("skin_fraction", skin)
        return options(**kw)

    def recorded(*a, **kw):
        sims.append(simulation(*a, **kw))
        return sims[-1]

    ee.options, ee.simulation = with_skin, recorded
    from studies.campaign1 import run_script
    with tempfile.TemporaryDirectory() as d:
        sys.argv = ["rayleigh.py", "--rsn", "1", "--out", d, "--no-figures", "--fresh", "--quiet"]
        t0 = time.perf_counter()
        try:
            run_script("rayleigh")
        except SystemExit:
            pass
        wall = time.perf_counter() - t0
        summary = json.loads(next(Path(d).glob("*/summary.json")).read_text())
    s = sims[-1]
    ph = s.phase_times_s()
    print(json.dumps(dict(skin=skin, wall_s=wall, pairs_s=ph["pairs"], integrate_s=ph["integrate"],
                          rebuild_s=ph["rebuild"], steps=s.step_count, rebuilds=s.neighbor_rebuilds,
                          pairs_per_particle=s.n_pairs / s.n_particles, bytes_per_particle=s.bytes / s.n_particles,
                          cycles=summary.get("cycles_to_liquefaction"))))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.skin", description=__doc__.split("\n\n")[0])
    ap.add_argument("--skins", default="0.15,0.05,0.03", help="skin fractions of the largest diameter, comma-separated")
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tiles", default="1,1,1", help="periodic replicas along x, y, z (2,2,2: 16,000 particles)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--reorder", action="store_true")
    ap.add_argument("--path", action="store_true", help="campaign 1's quick RSN = 1 path instead of the bench shear")
    ap.add_argument("--path-worker", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    if a.path_worker is not None:
        return path_worker(a.path_worker)
    skins = [float(s) for s in a.skins.split(",")]
    for s in skins:
        if not 0 < s <= 2:
            ap.error(f"--skins: {s} is outside (0, 2]")
    if a.repeat < 1 or a.steps < 1:
        ap.error("--repeat and --steps must be >= 1")
    runs = {s: [] for s in skins}
    if a.path:
        for k in range(a.repeat):
            for s in skins:
                runs[s].append(path_run(s))
                q = runs[s][-1]
                print(f"[skin] repeat {k + 1}/{a.repeat} skin {s}: path {q['wall_s']:.1f} s (pairs {q['pairs_s']:.1f} s, "
                      f"integration {q['integrate_s']:.1f} s, rebuilds {q['rebuilds']} in {q['steps']} steps: "
                      f"{q['rebuild_s']:.2f} s), {q['pairs_per_particle']:.3f} pairs and {q['bytes_per_particle']:.0f} B "
                      f"per particle, liquefied after {q['cycles']} cycles", flush=True)
    else:
        x, r, H = tiled(dict(np.load(specimen())), tuple(int(t) for t in a.tiles.split(",")))  # 1,1,1: the specimen
        for k in range(a.repeat):
            for s in skins:
                runs[s].append(shear_run(x, r, H, s, a.steps, a.threads, a.reorder))
                q = runs[s][-1]
                print(f"[skin] repeat {k + 1}/{a.repeat} skin {s}: {q['pps'] / 1e6:.3f} M particle-steps/s (N = {len(r)}), "
                      f"{q['pairs_per_particle']:.3f} pairs and {q['bytes_per_particle']:.1f} B per particle, "
                      f"{q['rebuilds']} rebuilds, positions {q['positions']}, stress {q['stress']}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(dict(args=vars(a), runs={str(s): v for s, v in runs.items()}), indent=1))


if __name__ == "__main__":
    main()
