"""What a pair list's memory traffic costs alone (docs/performance_scaling.md):

    /usr/bin/python3 -m bench.stream_floor [--tiles 1,1,1 4,4,2] [--sweeps 100] [--repeat 3]

For each size (periodic replicas of the bench specimen, --tiles), builds the bench's shear scene
with reordered particles, runs 50 steps and writes its pair list to bench/out/. Then
bench/native/pair_stream_floor.cpp (g++ -O2 -march=native, built into bench/out/) walks that list
doing only what any pair loop must per pair and step: stream its identity and constants, read
and write its history, write its force and torques, and, in the second variant, read x, v and w
of both particles through the list's indices. Prints ns per pair, best of --sweeps passes, per
size and variant; the sizes alternate in each repeat. Against the engine's own pair phase per
pair (bench/RESULTS.md, `sim.phase_times_s()`), this says how much of the engine's growth with N
the traffic explains."""
import argparse
import re
import subprocess
from pathlib import Path

import numpy as np

from bench.__main__ import bench_scene, specimen, tiled

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "bench" / "native" / "pair_stream_floor.cpp"
OUT = ROOT / "bench" / "out"
EXE = OUT / "pair_stream_floor"


def build() -> Path:
    OUT.mkdir(parents=True, exist_ok=True)
    if not EXE.exists() or EXE.stat().st_mtime < SRC.stat().st_mtime:
        subprocess.run(["g++", "-O2", "-march=native", "-o", str(EXE), str(SRC)], check=True)
    return EXE


def pair_file(tiles) -> Path:
    """The reordered bench scene's pair list after 50 steps, as the C++ reads it."""
    x, r, H = tiled(dict(np.load(specimen())), tiles)
    sim = bench_scene(x, r, H, threads=1)
    sim.run(50)
    st = sim.get_state()  # slots, as the engine holds them
    ij = np.asarray(st["pair_ij"], dtype=np.int32)
    path = OUT / f"pairs_{len(r)}.bin"
    with open(path, "wb") as f:
        np.array([len(r), len(ij)], dtype=np.int32).tofile(f)
        ij.tofile(f)
        (np.asarray(st["pair_flags"]) & 1).astype(np.int32).tofile(f)
    return path


def ns_per_pair(path: Path, sweeps: int, particle_reads: bool) -> float:
    out = subprocess.run([str(build()), str(path), str(sweeps), "1" if particle_reads else "0"], check=True,
                         capture_output=True, text=True).stdout
    return float(re.search(r"([0-9.]+) ns per pair", out).group(1))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.stream_floor", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tiles", nargs="+", default=["1,1,1", "4,4,2"], help="replicas per size, e.g. 1,1,1 4,4,2")
    ap.add_argument("--sweeps", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    tiles = [tuple(int(t) for t in s.split(",")) for s in a.tiles]
    if any(len(t) != 3 or min(t) < 1 for t in tiles) or a.sweeps < 1 or a.repeat < 1:
        ap.error("--tiles takes triples of positive integers; --sweeps and --repeat must be >= 1")
    files = {t: pair_file(t) for t in tiles}
    for k in range(a.repeat):
        cells = []
        for t, path in files.items():
            n = 2000 * t[0] * t[1] * t[2]
            cells.append(f"N = {n}: {ns_per_pair(path, a.sweeps, False):.2f} ns streams only, "
                         f"{ns_per_pair(path, a.sweeps, True):.2f} ns with particle reads")
        print(f"[stream_floor] repeat {k + 1}/{a.repeat}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
