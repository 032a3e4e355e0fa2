"""The floor a streamed pair list sets on the cost exponent (docs/performance.md, "Why the cost
still grows with N"):

    /usr/bin/python3 -m bench.stream_floor [--sizes 2000,64000] [--sweeps 200] [--repeat 3]

Compiles bench/native/pair_stream_floor.cpp (g++ -O2 -march=native) into bench/out/ and runs it at
each size: a loop that does nothing but what any pair loop must do per Verlet pair and step, read
the pair's identity and constants (24 B), read and write its history (72 B) and write its force
(24 B), for 3.33 pairs per particle (the bench specimen at skin 0.05). Prints ns per pair, best of
--sweeps passes, for each size and repeat (the sizes alternate). The floor on the exponent from
2000 to 64,000 is then log(t_64k / t_2k_engine) / log(32) + 1 for an engine whose 2000-particle cost
per pair is t_2k_engine, should its 64,000-particle cost be this stream alone."""
import argparse
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "bench" / "native" / "pair_stream_floor.cpp"
EXE = ROOT / "bench" / "out" / "pair_stream_floor"


def build() -> Path:
    EXE.parent.mkdir(parents=True, exist_ok=True)
    if not EXE.exists() or EXE.stat().st_mtime < SRC.stat().st_mtime:
        subprocess.run(["g++", "-O2", "-march=native", "-o", str(EXE), str(SRC)], check=True)
    return EXE


def ns_per_pair(n_particles: int, sweeps: int) -> float:
    out = subprocess.run([str(build()), str(n_particles), str(sweeps)], check=True, capture_output=True,
                         text=True).stdout
    return float(re.search(r"([0-9.]+) ns per pair", out).group(1))


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.stream_floor", description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="2000,64000")
    ap.add_argument("--sweeps", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",")]
    if any(n < 10 for n in sizes) or a.sweeps < 1 or a.repeat < 1:
        ap.error("--sizes must be >= 10 particles each, --sweeps and --repeat >= 1")
    for k in range(a.repeat):
        row = {n: ns_per_pair(n, a.sweeps) for n in sizes}
        print(f"[stream_floor] repeat {k + 1}/{a.repeat}: " + ", ".join(f"N = {n}: {t:.2f} ns per pair"
                                                                       for n, t in row.items()), flush=True)


if __name__ == "__main__":
    main()
