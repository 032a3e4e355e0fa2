"""Benchmark: engine_ext against YADE, LAMMPS and LIGGGHTS on the same specimen.

    /usr/bin/python3 -m bench [--steps N] [--yade-steps N] [--no-yade] [--no-peers] [--quick]

Specimen: 2000 equal spheres, d = 1.8 mm, E = 1e9 Pa, mu = 0.5, mu_r = 0.3, K0-consolidated by
engine_ext (cached in bench/out/). Load: constant-volume cyclic simple shear
gamma_xy = 1 % sin(2 pi 5 Hz t), the same dt (Eq. 3.23, N = 15) on every engine.
- engine_ext: the thesis law, particles in spatial order (options reorder=True); 1 and 2 threads in
  one process, and 1 and 2 one-thread processes side by side (the process-per-job design).
- YADE: CohFrictMat + Law2_ScGeom6D_CohFrictPhys_CohesionMoment (alphaKr = 0.25, etaRoll = mu_r/2:
  the same k_r and rolling limit for equal spheres; no dashpot).
- LAMMPS (1 and 2 MPI ranks) and LIGGGHTS (1): the mapping of studies/interop, which records
  term by term where each peer's law differs from the thesis's.
Each figure is a ratio measured in this one run on this machine. Results go to bench/out/bench.json
and bench/RESULTS.md.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import engine_ext as ee

# the shared pieces live in bench.common (bench.box uses them too); kept importable from here
from bench.common import OUT, PARAMS, REFERENCE_PATH, ROOT, machine, specimen, tiled  # noqa: F401
GAMMA0, FREQ_HZ = 0.01, 5.0


def bench_scene(x, r, H, threads, rolling=True, dt_s=-1.0, reorder=True, kernel_isa=None, skin_fraction=None):
    """The bench's scene: its material and its CV cyclic shear (gamma_xy = GAMMA0 at FREQ_HZ)."""
    mat = ee.material(young_Pa=PARAMS["young_Pa"], density_kg_m3=PARAMS["density_kg_m3"], mu=PARAMS["mu"],
                      mu_rolling=PARAMS["mu_rolling"], restitution=PARAMS["restitution"])
    opts = dict(rolling=rolling, threads=threads)
    if skin_fraction is not None:  # bench.skin; otherwise the engine's default
        opts["skin_fraction"] = skin_fraction
    if reorder:  # only then: builds before issue 13 (bench.compare_builds) have no such option
        opts["reorder"] = True
    if kernel_isa:  # likewise: builds before the four-lane kernel have no kernel_isa
        opts["kernel_isa"] = kernel_isa
    sim = ee.simulation(x, r, H, material=mat, options=ee.options(**opts), dt_s=dt_s)
    sim.set_strain_path(ee.strain_path(frequency_hz=FREQ_HZ, ramp_cycles=0.0, gxy=GAMMA0))
    return sim


def engine_run(x, r, H, steps, threads, rolling=True, dt_s=-1.0, warmup=200, reorder=True, kernel_isa=None,
               skin_fraction=None):
    sim = bench_scene(x, r, H, threads, rolling=rolling, dt_s=dt_s, reorder=reorder, kernel_isa=kernel_isa,
                      skin_fraction=skin_fraction)
    sim.run(warmup)
    phases0 = dict(sim.phase_times_s()) if hasattr(sim, "phase_times_s") else {}  # older builds have none
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    phase_us = {k: 1e6 * (v - phases0[k]) / steps for k, v in sim.phase_times_s().items()} if phases0 else {}
    st = sim.contact_stats()
    return dict(pps=len(r) * steps / wall, wall_s=wall, steps=steps, n=len(r), dt_s=sim.dt_s, reorder=reorder,
                bytes_per_particle=sim.bytes / len(r), rebuilds=sim.neighbor_rebuilds, n_pairs=sim.n_pairs,
                n_contacts=st["n_contacts"], ns_per_contact_step=wall / steps / max(1, st["n_contacts"]) * 1e9,
                stress_kPa=(sim.stress_Pa() / 1e3).tolist(), Z=st["Z"],
                volume_rel_change=sim.volume_m3 / abs(np.linalg.det(H)) - 1.0, phase_us_per_step=phase_us,
                kernel_isa=getattr(sim.options, "kernel_isa", "n/a"), skin_fraction=sim.options.skin_fraction,
                positions_sha1=hashlib.sha1(np.ascontiguousarray(sim.positions_m).tobytes()).hexdigest()[:12],
                stress_sha1=hashlib.sha1(np.ascontiguousarray(sim.stress_Pa()).tobytes()).hexdigest()[:12])


def process_jobs(pack_path, steps, cpus, reorder=True):
    """1-thread engine_ext jobs started together in separate processes, one pinned to each CPU of
    `cpus` (the process-per-job design); returns each one's particle-steps/s."""
    cmd = [sys.executable, "-m", "bench.ext_job", str(pack_path), str(steps), "1", "1" if reorder else "0"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, cwd=ROOT, env=env,
                              preexec_fn=(lambda c=c: os.sched_setaffinity(0, {c})) if c is not None else None)
             for c in cpus]
    out = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    return [o["pps"] for o in out]


def job_cpus():
    """Two CPUs to pin the jobs to (None, None: unpinned where there are fewer)."""
    have = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return (have[0], have[1]) if len(have) >= 2 else (None, None)


def process_design_repeat(pack_path, steps):
    """One job alone on each of two CPUs, then one on each at once. The cores of a shared machine
    are not equally fast (another tenant takes one, then the other), so the speedup of a repeat is
    the pair's sum over the mean of the two lone runs on the same CPUs."""
    c0, c1 = job_cpus()
    alone = [process_jobs(pack_path, steps, [c0])[0], process_jobs(pack_path, steps, [c1])[0]]
    together = process_jobs(pack_path, steps, [c0, c1])
    return dict(alone=alone, together=together, speedup=sum(together) / (0.5 * sum(alone)))


def yade_run(pack_path, steps, threads, dt_s):
    from studies.interop.yade_runner import run_yade_cyclic_shear
    p = dict(young=PARAMS["young_Pa"], poisson=1.0, density=PARAMS["density_kg_m3"], mu=PARAMS["mu"],
             mu_r=PARAMS["mu_rolling"], dt=dt_s, n_steps=steps, warmup=200, gamma0=GAMMA0, freq=FREQ_HZ,
             ramp_cycles=0)
    res = run_yade_cyclic_shear(str(pack_path), threads, p)
    return res


def median(runs):
    return sorted(runs, key=lambda q: q["pps"])[len(runs) // 2]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=str(OUT / "bench.json"))
    ap.add_argument("--steps", type=int, default=20000, help="engine_ext and peer steps per timing run")
    ap.add_argument("--yade-steps", type=int, default=4000)
    ap.add_argument("--no-yade", action="store_true")
    ap.add_argument("--no-peers", action="store_true", help="skip LAMMPS and LIGGGHTS")
    ap.add_argument("--quick", action="store_true", help="fewer steps and no 64k scaling point")
    ap.add_argument("--repeat", type=int, default=3, help="alternating 1/2-thread engine runs (median reported)")
    ap.add_argument("--no-box", action="store_true", help="skip the six-wall box at 16,672 (bench.box)")
    ap.add_argument("--results", default=str(ROOT / "bench" / "RESULTS.md"))
    a = ap.parse_args(argv)
    steps = 4000 if a.quick else a.steps
    pack_path = specimen()
    pack = dict(np.load(pack_path))
    x, r, H = pack["positions_m"], pack["radii_m"], pack["cell_H_m"]
    out = dict(machine=machine(), specimen=str(pack_path.relative_to(ROOT)), n_particles=len(r),
               e=float(pack["e"]), gamma0=GAMMA0, frequency_hz=FREQ_HZ, steps=steps)
    # This shared machine is noisy: 1- and 2-thread runs alternate `repeat` times and the
    # medians are reported, with every value kept in the JSON.
    print(f"[bench] engine_ext, rolling on, 1 and 2 threads, {a.repeat} alternating repeats ...", flush=True)
    runs1, runs2, runs_off, runs_plain, runs_sse2, jobs = [], [], [], [], [], []
    for _ in range(a.repeat):  # every variant once per repeat, so that the noise falls on all alike
        runs1.append(engine_run(x, r, H, steps, 1))
        runs2.append(engine_run(x, r, H, steps, 2))
        runs_off.append(engine_run(x, r, H, steps, 1, rolling=False))
        runs_plain.append(engine_run(x, r, H, steps, 1, reorder=False))
        runs_sse2.append(engine_run(x, r, H, steps, 1, kernel_isa="sse2"))  # what a CPU without AVX2 runs
        jobs.append(process_design_repeat(pack_path, steps))  # the process-per-job design
    e1, e2, e1_off, e1_noreorder = median(runs1), median(runs2), median(runs_off), median(runs_plain)
    e1_sse2 = median(runs_sse2)
    out.update(ext_pps_1t=e1["pps"], ext_pps_2t=e2["pps"], ext_pps_1t_rolling_off=e1_off["pps"],
               ext_pps_1t_no_reorder=e1_noreorder["pps"], ext_pps_1t_sse2=e1_sse2["pps"],
               ext_pps_1t_sse2_all=[q["pps"] for q in runs_sse2], lanes_gain=e1["pps"] / e1_sse2["pps"],
               # Memory as the campaigns run (1 thread, creation order: the force sink, no per-pair
               # torques or gather lists), and with the gather (reordered, or threads).
               ext_bytes_per_particle=e1_noreorder["bytes_per_particle"],
               ext_bytes_per_particle_gather=e1["bytes_per_particle"], ext_ns_per_contact_step=e1["ns_per_contact_step"],
               dt_s=e1["dt_s"], ext_run_1t=e1, ext_run_2t=e2,
               ext_pps_1t_all=[q["pps"] for q in runs1], ext_pps_2t_all=[q["pps"] for q in runs2],
               ext_jobs=jobs, ext_jobs_pps_1_all=[q for j in jobs for q in j["alone"]],
               ext_jobs_pps_2_all=[sum(j["together"]) for j in jobs], jobs_cpus=list(job_cpus()),
               jobs_speedup_all=[j["speedup"] for j in jobs])
    out["ext_jobs_pps_1"] = statistics.median(out["ext_jobs_pps_1_all"])
    out["ext_jobs_pps_2"] = statistics.median(out["ext_jobs_pps_2_all"])
    out["jobs_speedup_ext"] = statistics.median(out["jobs_speedup_all"])
    if not a.no_yade:
        print("[bench] YADE CohFrictMat, 1 and 2 threads ...", flush=True)
        y1 = yade_run(pack_path, 1000 if a.quick else a.yade_steps, 1, e1["dt_s"])
        y2 = yade_run(pack_path, 1000 if a.quick else a.yade_steps, 2, e1["dt_s"])
        out.update(yade_pps_1t=y1["particle_steps_per_s"], yade_pps_2t=y2["particle_steps_per_s"],
                   yade_run_1t=y1, yade_run_2t=y2,
                   ratio_ext_over_yade_1t=e1["pps"] / y1["particle_steps_per_s"],
                   ratio_ext_over_yade_2t=e2["pps"] / y2["particle_steps_per_s"])
    if not a.no_peers:
        out.update(peer_runs(pack, steps, e1["dt_s"]))
        if "lammps_pps_1t" in out:
            out["ratio_ext_over_lammps_1t"] = e1["pps"] / out["lammps_pps_1t"]
            out["ratio_ext_over_lammps_2t"] = max(e2["pps"], out["ext_jobs_pps_2"]) / out["lammps_pps_2t"]
    out["thread_speedup_ext"] = e2["pps"] / e1["pps"]
    out["rolling_cost_ratio"] = e1_off["pps"] / e1["pps"]
    out["reorder_gain_2k"] = e1["pps"] / e1_noreorder["pps"]
    out.update(scaling_runs(pack, steps, e1["dt_s"], a.quick))
    out.update(thesis_size_threads(pack, steps, e1["dt_s"], 1 if a.quick else a.repeat))
    if not a.no_box:  # the thesis's box at 16,672 beside the periodic 16,000, campaign 1's law (bench.box)
        from bench import box
        print("[bench] the six-wall box at the thesis's size and the periodic 16,000, campaign 1's law ...", flush=True)
        try:
            out.update(box.measure(steps=500 if a.quick else 1500, repeat=1 if a.quick else a.repeat))
        except box.NoBoxSpecimen as exc:
            out["box_skipped"] = str(exc)
            print(f"[bench] {exc}", flush=True)
    out.update(reference_path_estimate(out))
    out["peak_rss_kB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(out, indent=2))
    from bench.results import write_results
    write_results(out, a, Path(a.results))
    print(json.dumps({k: v for k, v in out.items() if isinstance(v, (int, float, str))}, indent=2))


def peer_runs(pack, steps, dt_s):
    """LAMMPS at 1 and 2 MPI ranks and LIGGGHTS at 1, on the same specimen, dt and shear."""
    from bench.peers import run_lammps, run_liggghts
    from studies.interop.lammps import LammpsRunError, lammps_available
    from studies.interop.liggghts import liggghts_available
    out = {}
    if lammps_available():
        print("[bench] LAMMPS pair_style granular, 1 and 2 MPI ranks ...", flush=True)
        for ranks in (1, 2):
            try:
                res = run_lammps(pack, PARAMS, steps, ranks, dt_s, GAMMA0, FREQ_HZ, OUT / f"lammps_{ranks}")
                out[f"lammps_pps_{ranks}t"] = res["pps"]
                out[f"lammps_run_{ranks}t"] = res
            except LammpsRunError as exc:
                out[f"lammps_error_{ranks}t"] = str(exc)[:500]
    else:
        out["lammps_error_1t"] = "lmp not found (Debian package lammps)"
    if liggghts_available():
        print("[bench] LIGGGHTS pair_style gran, 1 rank ...", flush=True)
        try:
            res = run_liggghts(pack, PARAMS, steps, dt_s, GAMMA0, FREQ_HZ, OUT / "liggghts_1")
            out["liggghts_pps_1t"] = res["pps"]
            out["liggghts_run_1t"] = res
        except LammpsRunError as exc:
            out["liggghts_error_1t"] = str(exc)[:500]
    else:
        out["liggghts_error_1t"] = "liggghts not found (Debian package liggghts)"
    return out


def scaling_runs(pack, steps, dt_s, quick, passes=3):
    """Cost against N on periodic replicas of the specimen (2k ... 64k), 1 thread, reordered;
    the largest also without reordering. The sizes are run in turn `passes` times (1 with quick)
    and each keeps its fastest pass: another tenant of a shared machine only ever slows a run,
    and one slow minute on a single size would tilt the fitted exponent either way."""
    reps_list = [(1, 1, 1), (2, 1, 1), (2, 2, 1), (2, 2, 2), (4, 2, 2)] + ([] if quick else [(4, 4, 2)])
    packs = [tiled(pack, reps) for reps in reps_list]
    runs = [[] for _ in packs]
    steps_for = lambda n: max(500, int(steps * 2000 / n))  # noqa: E731  (the same particle-steps at every N)
    for k in range(1 if quick else passes):
        for (xs, rs, Hs), got in zip(packs, runs):
            n_steps = steps_for(len(rs))
            res = engine_run(xs, rs, Hs, n_steps, 1, dt_s=dt_s)
            got.append(dict(n=len(rs), seconds_per_step=res["wall_s"] / n_steps, pps=res["pps"],
                            bytes_per_particle=res["bytes_per_particle"],
                            ns_per_contact_step=res["ns_per_contact_step"]))
            print(f"[bench] pass {k + 1}, N = {len(rs):6d}: {res['pps']/1e6:6.2f} M particle-steps/s", flush=True)
    scaling = []
    for got in runs:
        best = dict(min(got, key=lambda g: g["seconds_per_step"]))
        best["pps_all"] = [g["pps"] for g in got]
        scaling.append(best)
    xs, rs, Hs = packs[-1]
    plain = engine_run(xs, rs, Hs, steps_for(len(rs)), 1, dt_s=dt_s, reorder=False)
    n_arr = np.array([s["n"] for s in scaling], float)
    t_arr = np.array([s["seconds_per_step"] for s in scaling])
    return dict(scaling=scaling, scaling_exponent=float(np.polyfit(np.log(n_arr), np.log(t_arr), 1)[0]),
                scaling_passes=len(runs[0]), reorder_gain_largest=scaling[-1]["pps"] / plain["pps"],
                largest_n=len(rs), largest_pps_no_reorder=plain["pps"])


def thesis_size_threads(pack, steps, dt_s, repeat):
    """1 and 2 threads, alternating `repeat` times, on the 8 replicas of the specimen (16,000
    particles, the thesis's size): at 2000 particles the two threads' halves of the Morton order
    share about 16 % of the particles across their boundary, at 16,000 half as many. In turn with
    them, 1 thread in creation order, as the campaigns run a path (one thread, no reordering:
    there the pair loop adds the forces itself, docs/performance.md, ForceSink)."""
    xs, rs, Hs = tiled(pack, (2, 2, 2))
    n_steps = max(500, int(steps * 2000 / len(rs)))
    one, two, plain = [], [], []
    for _ in range(repeat):
        one.append(engine_run(xs, rs, Hs, n_steps, 1, dt_s=dt_s)["pps"])
        two.append(engine_run(xs, rs, Hs, n_steps, 2, dt_s=dt_s)["pps"])
        plain.append(engine_run(xs, rs, Hs, n_steps, 1, dt_s=dt_s, reorder=False)["pps"])
    m1, m2, m0 = statistics.median(one), statistics.median(two), statistics.median(plain)
    print(f"[bench] N = {len(rs)}: 1 thread {m1/1e6:.2f} M, 2 threads {m2/1e6:.2f} M, 1 thread in creation order "
          f"{m0/1e6:.2f} M particle-steps/s", flush=True)
    return dict(threads_n=len(rs), ext_pps_1t_16k=m1, ext_pps_2t_16k=m2, ext_pps_1t_16k_all=one, ext_pps_2t_16k_all=two,
                thread_speedup_16k=m2 / m1, ext_pps_1t_16k_no_reorder=m0, ext_pps_1t_16k_no_reorder_all=plain)




def reference_path_estimate(o):
    """Wall time of one reference campaign-1 path from the measured throughput at N closest to
    the thesis's, at campaign 1's dt where bench.box ran (else the bench's)."""
    ref = REFERENCE_PATH
    near = min(o["scaling"], key=lambda s: abs(s["n"] - ref["n"]))
    # the path is campaign 1's: its dt where bench.box measured it, else the bench's (the same Eq. 3.23)
    steps = ref["cycles"] / (ref["frequency_hz"] * o.get("box_dt_s", o["dt_s"]))
    wall_s = ref["n"] * steps / near["pps"]
    out = dict(reference_path_steps=steps, reference_path_pps=near["pps"], reference_path_pps_at_n=near["n"],
               reference_path_wall_h=wall_s / 3600.0)
    if "ext_pps_2t_16k" in o:  # one path on both cores, at the measured 2-thread throughput of that size
        out["reference_path_wall_h_2t"] = ref["n"] * steps / o["ext_pps_2t_16k"] / 3600.0
    if "reference_path_wall_h_box_2t" in o:  # the thesis's path is run in its box: that is the figure
        out["reference_path_wall_h_2t_periodic"] = out.pop("reference_path_wall_h_2t", None)
        out["reference_path_wall_h_2t"] = o["reference_path_wall_h_box_2t"]
        out["reference_path_wall_h_1t_box"] = o["reference_path_wall_h_box_1t"]
    if "ext_pps_1t_16k_no_reorder" in o:  # as a campaign runs it: 1 thread, creation order
        out["reference_path_wall_h_campaign"] = ref["n"] * steps / o["ext_pps_1t_16k_no_reorder"] / 3600.0
    return out


if __name__ == "__main__":
    main()
