"""Is the growth of the cost with N where the data lives, and nothing else?
(docs/performance_scaling.md)

    /usr/bin/python3 -m bench.cold_cache [--tiles 1,1,1 4,4,2] [--flush-mb 32 192 512]
        [--steps 400] [--repeat 2]

For each size (periodic replicas of the bench specimen, --tiles), the bench's shear scene with
reordered particles on one thread (bench.__main__.bench_scene, and engine_run's warm-up) runs
its steps one call at a time, in blocks that alternate --repeat times:
- warm: the steps follow one another, as in any run;
- cold, for each --flush-mb size F: before each step the process writes a buffer of F MB, which
  evicts the scene from the caches the more deeply the larger F is, so that every step fetches
  its data from further away.
The engine's own phase timers (sim.phase_times_s(), which count inside the step only, not the
writing of the buffer) give the pair phase in ns per Verlet pair and the gather and the
integration in ns per particle. The work per pair is the same warm and cold; so if a small
scene run cold costs per pair what a large one costs warm, the growth of the cost with N is the
working set leaving the caches, not work that grows.
Steps per block: --steps at 2000 particles, scaled by 2000 / N (at least 20).
"""
import argparse

import numpy as np

from bench.__main__ import bench_scene, specimen, tiled


def scene(tiles):
    sim = bench_scene(*tiled(dict(np.load(specimen())), tiles), threads=1)
    sim.run(200)  # engine_run's warm-up
    return sim


def block(sim, steps, flush):
    """Phase times per step (s) over `steps` single-step calls, with the buffer `flush` written
    before each (None: warm)."""
    before = dict(sim.phase_times_s())
    for _ in range(steps):
        if flush is not None:
            flush += 1  # reads and writes every line of the buffer
        sim.run(1)
    return {k: (v - before[k]) / steps for k, v in sim.phase_times_s().items()}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.cold_cache", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tiles", nargs="+", default=["1,1,1", "4,4,2"], help="replicas per size, e.g. 1,1,1 4,4,2")
    ap.add_argument("--flush-mb", nargs="+", type=int, default=[32, 192, 512],
                    help="sizes of the buffer written before each cold step, MB")
    ap.add_argument("--steps", type=int, default=400, help="steps per block at 2000 particles (scaled by 2000/N)")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args(argv)
    tiles = [tuple(int(t) for t in s.split(",")) for s in a.tiles]
    if any(len(t) != 3 or min(t) < 1 for t in tiles):
        ap.error("--tiles takes triples of positive integers, e.g. 1,1,1 4,4,2")
    if a.steps < 1 or a.repeat < 1:
        ap.error("--steps and --repeat must be >= 1")
    bad = [f for f in a.flush_mb if not 1 <= f <= 4096]
    if bad:
        ap.error(f"--flush-mb = {bad[0]} is out of range: 1 to 4096 (MB)")
    bufs = {f: np.zeros(f << 20, dtype=np.uint8) for f in a.flush_mb}
    sims = {t: scene(t) for t in tiles}
    print("[cold_cache] 1 thread, reordered; pair phase in ns per Verlet pair, gather and integration in ns per "
          "particle; cold F MB = a buffer of F MB written before each step", flush=True)
    for k in range(a.repeat):
        for sim in sims.values():
            n = sim.n_particles
            steps = max(20, a.steps * 2000 // n)
            row = []
            for kind, flush in [("warm", None)] + [(f"cold {f} MB", bufs[f]) for f in a.flush_mb]:
                ph = block(sim, steps, flush)
                row.append(f"{kind}: {1e9 * ph['pairs'] / sim.n_pairs:.1f} / {1e9 * ph['gather'] / n:.1f} / "
                           f"{1e9 * ph['integrate'] / n:.1f}")
            print(f"[cold_cache] repeat {k + 1}/{a.repeat}, N = {n} ({sim.n_pairs} pairs, {steps} steps), "
                  "pairs / gather / integrate ns: " + "; ".join(row), flush=True)


if __name__ == "__main__":
    main()
