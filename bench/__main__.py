"""Benchmark: engine_ext against YADE's closest built-in law on the same specimen.

    /usr/bin/python3 -m bench [--json PATH] [--steps N] [--yade-steps N] [--no-yade] [--quick]

Specimen: 2000 equal spheres, d = 1.8 mm, E = 1e9 Pa, mu = 0.5, mu_r = 0.3, K0-consolidated by
engine_ext to sigma_z = 100 kPa (cached in bench/out/). Load: constant-volume cyclic simple shear
gamma_xy = 1 % sin(2 pi 5 Hz t), the same dt (Eq. 3.23, N = 15) on both engines. YADE runs
CohFrictMat + Law2_ScGeom6D_CohFrictPhys_CohesionMoment (alphaKr = 0.25, etaRoll = mu_r/2: the same
k_r and rolling limit for equal spheres; no dashpot), engine_ext the thesis law (with dashpot).
Each figure is a ratio measured in this one run on this machine. Results go to bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import time
from pathlib import Path

import numpy as np

import engine_ext as ee

ROOT = Path(__file__).resolve().parents[1]

OUT = ROOT / "bench" / "out"
PARAMS = dict(diameter_m=1.8e-3, young_Pa=1e9, density_kg_m3=2650.0, mu=0.5, mu_rolling=0.3, restitution=0.3)
GAMMA0, FREQ_HZ = 0.01, 5.0


def specimen(n=2000, seed=0):
    """K0-consolidated packing, made once by engine_ext and cached as a packing npz."""
    path = OUT / f"specimen_{n}_seed{seed}.npz"
    if path.exists():
        return path
    from studies.prepare import make_specimen
    OUT.mkdir(parents=True, exist_ok=True)
    print(f"[bench] making the {n}-sphere K0 specimen (cached afterwards) ...", flush=True)
    sim, rec = make_specimen(n=n, seed=seed, target_Pa=1e5, quiet=True, threads=2, **PARAMS)
    np.savez(path, positions_m=sim.positions_m, radii_m=np.asarray(sim.radii_m), cell_H_m=sim.cell_H_m,
             e=rec["e"], sigma_z_Pa=sim.stress_Pa()[2, 2], converged=rec["converged"])
    print(f"[bench] specimen: e = {rec['e']:.4f}, sigma_z = {sim.stress_Pa()[2,2]/1e3:.2f} kPa, "
          f"{rec['wall_time_s']:.0f} s", flush=True)
    return path


def tiled(pack, reps):
    """Periodic replication of a packing (same local structure, N times prod(reps))."""
    x, r, H = pack["positions_m"], pack["radii_m"], pack["cell_H_m"]
    xs, rs = [], []
    for a in range(reps[0]):
        for b in range(reps[1]):
            for c in range(reps[2]):
                xs.append(x + H @ np.array([a, b, c], float))
                rs.append(r)
    return np.vstack(xs), np.concatenate(rs), H * np.array(reps, float)[None, :]


def engine_run(x, r, H, steps, threads, rolling=True, dt_s=-1.0, warmup=200):
    mat = ee.material(young_Pa=PARAMS["young_Pa"], density_kg_m3=PARAMS["density_kg_m3"], mu=PARAMS["mu"],
                      mu_rolling=PARAMS["mu_rolling"], restitution=PARAMS["restitution"])
    sim = ee.simulation(x, r, H, material=mat, options=ee.options(rolling=rolling, threads=threads), dt_s=dt_s)
    sim.set_strain_path(ee.strain_path(frequency_hz=FREQ_HZ, ramp_cycles=0.0, gxy=GAMMA0))
    sim.run(warmup)
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    return dict(pps=len(r) * steps / wall, wall_s=wall, steps=steps, n=len(r), dt_s=sim.dt_s,
                bytes_per_particle=sim.bytes / len(r), rebuilds=sim.neighbor_rebuilds,
                stress_kPa=(sim.stress_Pa() / 1e3).tolist(), Z=sim.contact_stats()["Z"],
                volume_rel_change=sim.volume_m3 / abs(np.linalg.det(H)) - 1.0)


def yade_run(pack_path, steps, threads, dt_s):
    from studies.yade_runner import run_yade_cyclic_shear
    p = dict(young=PARAMS["young_Pa"], poisson=1.0, density=PARAMS["density_kg_m3"], mu=PARAMS["mu"],
             mu_r=PARAMS["mu_rolling"], dt=dt_s, n_steps=steps, warmup=200, gamma0=GAMMA0, freq=FREQ_HZ,
             ramp_cycles=0)
    res = run_yade_cyclic_shear(str(pack_path), threads, p)
    return res


def machine():
    model = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(cpu=model, cores=os.cpu_count(), python=platform.python_version(), platform=platform.platform())


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=None)
    ap.add_argument("--steps", type=int, default=20000, help="engine_ext steps per timing run")
    ap.add_argument("--yade-steps", type=int, default=4000)
    ap.add_argument("--no-yade", action="store_true")
    ap.add_argument("--quick", action="store_true", help="fewer steps and no 64k scaling point")
    ap.add_argument("--repeat", type=int, default=3, help="alternating 1/2-thread engine runs (median reported)")
    ap.add_argument("--results", default=str(ROOT / "bench" / "RESULTS.md"))
    a = ap.parse_args(argv)
    steps = 4000 if a.quick else a.steps
    pack_path = specimen()
    pack = dict(np.load(pack_path))
    x, r, H = pack["positions_m"], pack["radii_m"], pack["cell_H_m"]
    out = dict(machine=machine(), specimen=str(pack_path.relative_to(ROOT)), n_particles=len(r),
               e=float(pack["e"]), gamma0=GAMMA0, frequency_hz=FREQ_HZ)
    # This shared machine is noisy: 1- and 2-thread runs alternate `repeat` times and the
    # medians are reported, with every value kept in the JSON.
    print(f"[bench] engine_ext, rolling on, 1 and 2 threads, {a.repeat} alternating repeats ...", flush=True)
    runs1, runs2 = [], []
    for _ in range(a.repeat):
        runs1.append(engine_run(x, r, H, steps, 1))
        runs2.append(engine_run(x, r, H, steps, 2))
    med = lambda runs: sorted(runs, key=lambda q: q["pps"])[len(runs) // 2]  # noqa: E731
    e1, e2 = med(runs1), med(runs2)
    e1_off = engine_run(x, r, H, steps, 1, rolling=False)
    out.update(ext_pps_1t=e1["pps"], ext_pps_2t=e2["pps"], ext_pps_1t_rolling_off=e1_off["pps"],
               ext_bytes_per_particle=e1["bytes_per_particle"], dt_s=e1["dt_s"], ext_run_1t=e1, ext_run_2t=e2,
               ext_pps_1t_all=[q["pps"] for q in runs1], ext_pps_2t_all=[q["pps"] for q in runs2])
    if not a.no_yade:
        print("[bench] YADE CohFrictMat, 1 and 2 threads ...", flush=True)
        y1 = yade_run(pack_path, 1000 if a.quick else a.yade_steps, 1, e1["dt_s"])
        y2 = yade_run(pack_path, 1000 if a.quick else a.yade_steps, 2, e1["dt_s"])
        out.update(yade_pps_1t=y1["particle_steps_per_s"], yade_pps_2t=y2["particle_steps_per_s"],
                   yade_run_1t=y1, yade_run_2t=y2,
                   ratio_ext_over_yade_1t=e1["pps"] / y1["particle_steps_per_s"],
                   ratio_ext_over_yade_2t=e2["pps"] / y2["particle_steps_per_s"])
    out["thread_speedup_ext"] = e2["pps"] / e1["pps"]
    out["rolling_cost_ratio"] = e1_off["pps"] / e1["pps"]
    # Cost against N, on periodic replicas of the specimen (2k ... 64k), 1 thread.
    reps_list = [(1, 1, 1), (2, 1, 1), (2, 2, 1), (2, 2, 2), (4, 2, 2)] + ([] if a.quick else [(4, 4, 2)])
    scaling = []
    for reps in reps_list:
        xs, rs, Hs = tiled(pack, reps)
        n_steps = max(500, int(steps * 2000 / len(rs)))
        res = engine_run(xs, rs, Hs, n_steps, 1, dt_s=e1["dt_s"])
        scaling.append(dict(n=len(rs), seconds_per_step=res["wall_s"] / n_steps, pps=res["pps"],
                            bytes_per_particle=res["bytes_per_particle"]))
        print(f"[bench] N = {len(rs):6d}: {res['pps']/1e6:6.2f} M particle-steps/s", flush=True)
    n_arr = np.array([s["n"] for s in scaling], float)
    t_arr = np.array([s["seconds_per_step"] for s in scaling])
    out["scaling"] = scaling
    out["scaling_exponent"] = float(np.polyfit(np.log(n_arr), np.log(t_arr), 1)[0])
    out["peak_rss_kB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=2))
    write_results(out, a, Path(a.results))
    print(json.dumps({k: v for k, v in out.items() if isinstance(v, (int, float, str))}, indent=2))


def write_results(o, a, path):
    f = lambda v: f"{v/1e6:.2f} M" if isinstance(v, (int, float)) else "n/a"  # noqa: E731
    lines = [
        "# Benchmark results", "",
        f"Command: `/usr/bin/python3 -m bench{' --quick' if a.quick else ''}` (from the repository root, after "
        "`bash scripts/setup.sh`). Every figure below comes from that one run; ratios are within the run.", "",
        f"Machine: {o['machine']['cpu']}, {o['machine']['cores']} cores; {o['machine']['platform']}.", "",
        f"Specimen: {o['n_particles']} equal spheres, d = 1.8 mm, E = 1e9 Pa, mu = 0.5, mu_r = 0.3, K0-consolidated "
        f"to sigma_z = 100 kPa by engine_ext (e = {o['e']:.4f}). Load: constant-volume cyclic simple shear "
        f"gamma_xy = {o['gamma0']*100:.0f} % sin(2 pi {o['frequency_hz']:.0f} Hz t), dt = {o['dt_s']:.4e} s "
        "(Eq. 3.23, N = 15) on both engines.", "",
        "| engine | threads | particle-steps/s |", "|---|---|---|",
        f"| engine_ext (thesis law, rolling on) | 1 | {f(o['ext_pps_1t'])} (median; all: "
        f"{', '.join(f'{v/1e6:.2f}' for v in o['ext_pps_1t_all'])}) |",
        f"| engine_ext (thesis law, rolling on) | 2 | {f(o['ext_pps_2t'])} (median; all: "
        f"{', '.join(f'{v/1e6:.2f}' for v in o['ext_pps_2t_all'])}) |",
        f"| engine_ext (rolling off) | 1 | {f(o['ext_pps_1t_rolling_off'])} |",
        f"| YADE 2023.02a CohFrictMat | 1 | {f(o.get('yade_pps_1t'))} |",
        f"| YADE 2023.02a CohFrictMat | 2 | {f(o.get('yade_pps_2t'))} |", "",
    ]
    if "ratio_ext_over_yade_1t" in o:
        lines += [f"- engine_ext / YADE, 1 thread: **{o['ratio_ext_over_yade_1t']:.1f}x** (target >= 10x); "
                  f"2 threads: {o['ratio_ext_over_yade_2t']:.1f}x."]
    lines += [f"- engine_ext thread speedup 1 -> 2 (ratio of medians): **{o['thread_speedup_ext']:.2f}x** (target >= 1.7x). "
              "Two threads only pay on an otherwise idle machine (docs/performance.md).",
              f"- Rolling off / rolling on throughput: {o['rolling_cost_ratio']:.2f} (the rolling slot is compiled out when off).",
              f"- engine_ext memory: **{o['ext_bytes_per_particle']:.0f} bytes per particle** (its own arrays: particles, "
              "pair list with history, gather lists, neighbour state; target < 1 KB).",
              f"- Cost against N (1 thread, periodic replicas): fitted exponent **{o['scaling_exponent']:.3f}** "
              "(time per step ~ N^exponent; 1 is linear).", "",
              "| N | M particle-steps/s | bytes/particle |", "|---|---|---|"]
    lines += [f"| {s['n']} | {s['pps']/1e6:.2f} | {s['bytes_per_particle']:.0f} |" for s in o["scaling"]]
    lines += ["", "Where the time goes: docs/performance.md (perf and callgrind profiles).", "",
              "The two engines do not run the identical law: YADE's CohFrictMat has no dashpot and caps its "
              "bending and twisting moments separately; engine_ext runs the thesis law with its dashpot. "
              "The stress after the run is recorded in the JSON (`--json`) for both.", ""]
    path.write_text("\n".join(lines))


if __name__ == "__main__":
    main()
