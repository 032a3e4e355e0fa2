"""Throughput of two engine_ext builds on the same specimen and load, in one run.

    /usr/bin/python3 -m bench.compare_builds OLD_BUILD_PYTHON_DIR [NEW_BUILD_PYTHON_DIR]
        [--steps N] [--repeat K] [--threads T] [--tiles 4,4,2] [--reorder] [--json PATH]
        [--kernel-isa-old auto|sse2|avx2|avx512] [--kernel-isa-new auto|sse2|avx2|avx512]

Each build is a folder holding the engine_ext package (e.g. build/python of a checkout of an
older commit). Both run the bench's case (the 2000-sphere K0 specimen of `/usr/bin/python3 -m bench`,
CV cyclic simple shear gamma_xy = 1 % at 5 Hz, Eq. 3.23 with N = 15, rolling on) in fresh
subprocesses, alternating OLD, NEW, OLD, NEW ... K times, so that the noise of a shared machine
falls on both alike; the ratio of the medians is reported with every value. Each run also
reports the stress after its steps, so a change of physics shows next to a change of speed.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def worker(build, pack_path, steps, threads, tiles=(1, 1, 1), reorder=False, kernel_isa=None, rolling=True):
    """Runs in a subprocess whose PYTHONPATH puts `build` first (ahead of the .pth of setup): the
    bench's own engine run (bench.__main__.engine_run: its material, load and warm-up)."""
    import engine_ext as ee
    if Path(ee.__file__).resolve().parent.parent != Path(build).resolve():
        raise RuntimeError(f"engine_ext came from {ee.__file__}, not from {build}")
    from bench.__main__ import engine_run, tiled
    pk = dict(np.load(pack_path))
    x, r, H = tiled(pk, tiles)  # (1, 1, 1): the specimen itself
    # Creation order unless asked: builds before issue 13 have no reorder option.
    res = engine_run(x, r, H, steps, threads, rolling=rolling, reorder=reorder, kernel_isa=kernel_isa)
    return dict(pps=res["pps"], wall_s=res["wall_s"], engine=ee.__file__, n=len(r),
                phase_us_per_step=res.get("phase_us_per_step", {}),
                stress_Pa=[[v * 1e3 for v in row] for row in res["stress_kPa"]])


def _spawn(build, pack_path, steps, threads, tiles=(1, 1, 1), reorder=False, kernel_isa=None, rolling=True):
    cmd = [sys.executable, "-m", "bench.compare_builds", "--worker", str(build), "--pack", str(pack_path),
           "--steps", str(steps), "--threads", str(threads), "--tiles", ",".join(map(str, tiles))]
    if reorder:
        cmd.append("--reorder")
    if not rolling:
        cmd.append("--rolling-off")
    if kernel_isa:
        cmd += ["--kernel-isa-new", kernel_isa]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(build).resolve()), str(ROOT)]),
           "OMP_NUM_THREADS": str(threads)}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env, cwd=str(ROOT)).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.compare_builds", description=__doc__.split("\n\n")[0])
    ap.add_argument("old", nargs="?")
    ap.add_argument("new", nargs="?", default=str(ROOT / "build" / "python"))
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--results", default=None, help="also write a Markdown summary here")
    ap.add_argument("--tiles", default="1,1,1",
                    help="periodic replicas of the specimen along x,y,z (4,4,2: 64,000 particles)")
    ap.add_argument("--reorder", action="store_true", help="particles in spatial order (as the bench runs)")
    ap.add_argument("--rolling-off", action="store_true", help="the rolling slot off (the bench's rolling-off row)")
    ap.add_argument("--kernel-isa-old", default=None, choices=("auto", "sse2", "avx2", "avx512"),
                    help="the old build's pair-kernel instruction set (builds with the four-lane kernel only)")
    ap.add_argument("--kernel-isa-new", default=None, choices=("auto", "sse2", "avx2", "avx512"),
                    help="the same for the new build (OLD and NEW may be one build: compares the two)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--pack", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    try:
        tiles = tuple(int(v) for v in a.tiles.split(","))
        if len(tiles) != 3 or min(tiles) < 1:
            raise ValueError
    except ValueError:
        ap.error(f"--tiles = {a.tiles!r}: three integers >= 1, as 4,4,2")
    if a.worker:
        print(json.dumps(worker(a.worker, a.pack, a.steps, a.threads, tiles, a.reorder, a.kernel_isa_new,
                                not a.rolling_off)))
        return
    if not a.old:
        ap.error("OLD_BUILD_PYTHON_DIR is required")
    for b in (a.old, a.new):
        if not (Path(b) / "engine_ext").is_dir():
            ap.error(f"{b}: no engine_ext package there (give a build/python folder)")
    if a.repeat < 1 or a.steps < 1:
        ap.error("--repeat and --steps must be >= 1")
    from bench.__main__ import specimen  # made once by the current build, cached in bench/out/
    pack_path = specimen()
    runs = {"old": [], "new": []}
    for k in range(a.repeat):
        for name, build, isa in (("old", a.old, a.kernel_isa_old), ("new", a.new, a.kernel_isa_new)):
            res = _spawn(build, pack_path, a.steps, a.threads, tiles, a.reorder, isa, not a.rolling_off)
            runs[name].append(res)
            ph = " ".join(f"{p} {res['phase_us_per_step'][p]:.0f} us" for p in ("pairs", "gather", "integrate")
                          if p in res["phase_us_per_step"])
            print(f"[compare] repeat {k + 1}/{a.repeat} {name}: {res['pps'] / 1e6:.3f} M particle-steps/s"
                  f" (N = {res['n']}{'; per step: ' + ph if ph else ''})", flush=True)
    med = {n: statistics.median(q["pps"] for q in runs[n]) for n in runs}
    s_old, s_new = (np.array(runs[n][-1]["stress_Pa"]) for n in ("old", "new"))
    out = dict(old=a.old, new=a.new, kernel_isa_old=a.kernel_isa_old, kernel_isa_new=a.kernel_isa_new,
               steps=a.steps, threads=a.threads, repeat=a.repeat, tiles=list(tiles),
               reorder=a.reorder, rolling=not a.rolling_off, n_particles=runs["new"][-1]["n"],
               phase_us_per_step_old=[q["phase_us_per_step"] for q in runs["old"]],
               phase_us_per_step_new=[q["phase_us_per_step"] for q in runs["new"]],
               median_pps_old=med["old"], median_pps_new=med["new"], ratio_new_over_old=med["new"] / med["old"],
               all_pps_old=[q["pps"] for q in runs["old"]], all_pps_new=[q["pps"] for q in runs["new"]],
               stress_max_abs_diff_Pa=float(np.abs(s_new - s_old).max()), specimen=str(pack_path))
    print(json.dumps(out, indent=2))
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2))
    if a.results:
        Path(a.results).write_text(markdown(out))


def markdown(o):
    f = lambda v: ", ".join(f"{x / 1e6:.3f}" for x in v)  # noqa: E731
    return "\n".join([
        "# Two engine builds on the bench case", "",
        f"Command: `/usr/bin/python3 -m bench.compare_builds {o['old']} {o['new']} --repeat {o['repeat']} "
        f"--steps {o['steps']} --threads {o['threads']}"
        + (f" --tiles {','.join(map(str, o['tiles']))}" if o.get("tiles", [1, 1, 1]) != [1, 1, 1] else "")
        + (" --reorder" if o.get("reorder") else "") + (" --rolling-off" if not o.get("rolling", True) else "")
        + f"`. Both builds ran the bench's 2000-sphere K0 specimen (N = {o.get('n_particles', 2000)} with its "
        "periodic replicas; `/usr/bin/python3 -m bench`), CV cyclic simple shear gamma_xy = 1 % at 5 Hz, Eq. 3.23 with N = 15, "
        + ("rolling on, " if o.get("rolling", True) else "rolling off, ")
        + "in fresh subprocesses, alternating old and new; figures are medians of that one run.", "",
        "| build | median M particle-steps/s | all runs |", "|---|---|---|",
        f"| old: `{o['old']}` | {o['median_pps_old'] / 1e6:.3f} | {f(o['all_pps_old'])} |",
        f"| new: `{o['new']}` | {o['median_pps_new'] / 1e6:.3f} | {f(o['all_pps_new'])} |", "",
        f"- new / old: **{o['ratio_new_over_old']:.3f}**",
        f"- largest difference of the stress after the run: {o['stress_max_abs_diff_Pa']:.3g} Pa "
        "(0: the same physics to the last bit)", ""])


if __name__ == "__main__":
    main()
