"""The thesis's box in the bench (issue 30): the six-wall deforming box at the thesis's 16,672
spheres (or 17,053) beside a periodic specimen of about the same N, on campaign 1's law and time step
under a campaign-1 path, 1 and 2 threads alternating, in one run.

    /usr/bin/python3 -m bench.box [--steps 1500] [--repeat 3] [--path Rayleigh_RSN0]

- The box: the thesis-way box specimen at the thesis's size (studies.campaign1.thesis_search,
  reference size: 10 mm, 16,672 spheres at e = 0.79 or 17,053 at 0.75), the chosen specimen
  of e = 0.79 if it exists, else of 0.75, else the latest reference trial's final state. A
  fresh clone has none (a reference trial takes about an hour: the command is printed) and the
  bench then skips the box. Tiling the quick box 2 x 2 x 2 was tried as a stand-in and
  rejected: its wall layers meet at the seams with twice the wall overlap, and the tiled box
  lost 70 % of p' in 200 steps (100 -> 30 kPa, Z 4.38 -> 2.83) where the quick box kept it.
- The periodic specimen: the bench's 2000-sphere K0 specimen tiled 2 x 2 x 2 (16,000), under
  the same law, dt formula and path.
- Both run with campaign 1's options (rolling and twisting on, no damping, creation order: as
  a campaign runs a path). The box also runs as campaign 1 runs it, with the energy
  bookkeeping on (its RNDE "dissipation" column).
- The reference path's wall time (box, 16,672 spheres, 5 Hz, 70 cycles) follows from the box's
  throughput as the campaigns run it, on 1 thread and on 2.

Results go to bench/out/box.json and bench/BOX.md; `/usr/bin/python3 -m bench` runs the same
measurement and merges its keys into bench.json and its table into bench/RESULTS.md."""
from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import engine_ext as ee

from bench.common import OUT, REFERENCE_PATH


class NoBoxSpecimen(RuntimeError):
    pass


def reference_box_state():
    """(positions_m, box edges (3,), description) of the reference-size thesis-way box specimen
    (module text); NoBoxSpecimen naming the command that makes one where there is none."""
    from engine_ext import state_io
    from studies.campaign1 import thesis_search
    folder = thesis_search.folder(None, "reference")
    idx = thesis_search.index(None, "reference")
    for label in ("e0.79", "e0.75"):
        if label in idx:
            st, _, _ = state_io.load(str(folder / idx[label]["file"]).replace(".npz", ".engine_state.npz"))
            return np.asarray(st["positions_m"], float), np.diag(np.asarray(st["cell_H_m"], float)).copy(), \
                f"the chosen reference thesis-way specimen {label} ({idx[label]['file']})"
    trials = sorted((folder / "trials").glob("*.state.npz"), key=lambda q: q.stat().st_mtime)
    if trials:
        st, _, _ = state_io.load(trials[-1])
        return np.asarray(st["positions_m"], float), np.diag(np.asarray(st["cell_H_m"], float)).copy(), \
            f"the reference thesis-way trial {trials[-1].name} (final state)"
    raise NoBoxSpecimen("bench.box: no reference-size thesis-way box specimen in " + str(folder) + "; make one "
                        "with /usr/bin/python3 -m studies.campaign1.thesis_search --trial --size reference --e 0.79 "
                        "--mu-rolling-compaction 0 (about an hour on one core)")


def campaign_scene(x, r, H, threads, walled, path, energy=False):
    """campaign 1's law, dt (Eq. 3.23, N = 15) and options; its path at the quick frequency,
    without the ramp (the bench times full amplitude)."""
    from studies.campaign1 import paths
    from studies.campaign1.config import CAMPAIGN as C, STEPS_PER_CYCLE_N
    opt = ee.options(rolling=True, twisting=True, local_damping=0.0, threads=int(threads), energy=bool(energy))
    kw = dict(periodic=(False, False, False), walls=ee.box_walls(young_Pa=C.wall_young_Pa)) if walled else {}
    sim = ee.simulation(x, r, H, material=C.material(), options=opt, steps_per_cycle_N=STEPS_PER_CYCLE_N, **kw)
    amp = paths.path_amplitudes(path)
    f = paths.quick_frequency()[0]
    sim.set_strain_path(paths.make_strain_path(amp, f, ramp_cycles=0.0))
    return sim, f


def timed(x, r, H, threads, walled, path, steps, warmup=200, energy=False):
    sim, f = campaign_scene(x, r, H, threads, walled, path, energy)
    sim.run(warmup)
    b0 = sim.neighbor_rebuilds
    t0 = time.perf_counter()
    sim.run(steps)
    wall = time.perf_counter() - t0
    st = sim.contact_stats()
    return dict(pps=len(r) * steps / wall, wall_s=wall, steps=steps, n=len(r), dt_s=float(sim.dt_s),
                frequency_hz=f, Z=st["Z"], n_contacts=st["n_contacts"], rebuilds=sim.neighbor_rebuilds - b0,
                bytes_per_particle=sim.bytes / len(r), p_kPa=float(np.trace(sim.stress_Pa())) / 3e3)


def contacts_per_particle(runs):
    return statistics.median(q["n_contacts"] / q["n"] for q in runs)


def measure(steps=1500, repeat=3, path="Rayleigh_RSN0", quiet=False):
    from bench.common import specimen, tiled
    from studies.campaign1.config import CAMPAIGN as C
    xb, edges, source = reference_box_state()
    Hb = np.diag(edges)
    rb = np.full(len(xb), C.diameter_m / 2)
    pack = dict(np.load(specimen()))
    xp, rp, Hp = tiled(pack, (2, 2, 2))
    runs = {k: [] for k in ("box_1t", "box_2t", "per_1t", "per_2t", "box_energy_1t", "box_energy_2t")}
    for k in range(repeat):   # every variant once per repeat: the machine's noise falls on all alike
        for key, args in (("box_1t", (xb, rb, Hb, 1, True)), ("per_1t", (xp, rp, Hp, 1, False)),
                          ("box_2t", (xb, rb, Hb, 2, True)), ("per_2t", (xp, rp, Hp, 2, False)),
                          ("box_energy_1t", (xb, rb, Hb, 1, True)), ("box_energy_2t", (xb, rb, Hb, 2, True))):
            res = timed(*args, path, steps, energy=key.startswith("box_energy"))
            runs[key].append(res)
            if not quiet:
                print(f"[bench.box] repeat {k + 1} {key:14s} N = {res['n']:6d}: {res['pps'] / 1e6:6.2f} M "
                      f"particle-steps/s (Z {res['Z']:.2f}, {res['rebuilds']} rebuilds)", flush=True)
    med = {k: statistics.median(q["pps"] for q in v) for k, v in runs.items()}
    dt = runs["box_1t"][0]["dt_s"]
    ref_steps = REFERENCE_PATH["cycles"] / (REFERENCE_PATH["frequency_hz"] * dt)
    wall_h = lambda pps: REFERENCE_PATH["n"] * ref_steps / pps / 3600.0  # noqa: E731  (at 16,672 spheres)
    return dict(
        box_specimen=dict(source=source, n=len(rb), edge_m=float(Hb[0, 0]), Z=runs["box_1t"][0]["Z"]),
        periodic_specimen=dict(source="the bench specimen tiled 2 x 2 x 2", n=len(rp), Z=runs["per_1t"][0]["Z"]),
        # box_-prefixed: python3 -m bench merges these keys beside its own 2000-sphere dt, steps, ...
        box_path=path, box_frequency_hz=runs["box_1t"][0]["frequency_hz"], box_steps=steps, box_repeat=repeat,
        box_dt_s=dt,
        box_pps_1t_16k=med["box_1t"], box_pps_2t_16k=med["box_2t"],
        periodic_c1_pps_1t_16k=med["per_1t"], periodic_c1_pps_2t_16k=med["per_2t"],
        box_energy_pps_1t_16k=med["box_energy_1t"], box_energy_pps_2t_16k=med["box_energy_2t"],
        box_over_periodic_1t=med["box_1t"] / med["per_1t"], box_over_periodic_2t=med["box_2t"] / med["per_2t"],
        # per force-carrying contact: the two specimens carry different Z under the path
        box_over_periodic_per_contact_1t=(med["box_1t"] * contacts_per_particle(runs["box_1t"]))
        / (med["per_1t"] * contacts_per_particle(runs["per_1t"])),
        contacts_per_particle_box=contacts_per_particle(runs["box_1t"]),
        contacts_per_particle_periodic=contacts_per_particle(runs["per_1t"]),
        box_thread_speedup_16k=med["box_2t"] / med["box_1t"],
        box_energy_cost_1t=med["box_1t"] / med["box_energy_1t"],
        reference_path=dict(REFERENCE_PATH, steps=ref_steps, dt_s=dt),
        reference_path_wall_h_box_1t=wall_h(med["box_energy_1t"]),
        reference_path_wall_h_box_2t=wall_h(med["box_energy_2t"]),
        reference_path_wall_h_box_1t_energy_off=wall_h(med["box_1t"]),
        reference_path_wall_h_box_2t_energy_off=wall_h(med["box_2t"]),
        box_runs={k: [{a: q[a] for a in ("pps", "n", "Z", "n_contacts", "rebuilds", "bytes_per_particle", "p_kPa")}
                      for q in v] for k, v in runs.items()})


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.box", description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=1500, help="timed steps per run (after 200 of warm-up)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--path", default="Rayleigh_RSN0")
    a = ap.parse_args(argv)
    if a.steps < 1 or a.repeat < 1:
        raise SystemExit(f"bench.box: --steps = {a.steps}, --repeat = {a.repeat}: allowed >= 1")
    try:
        out = measure(a.steps, a.repeat, a.path)
    except NoBoxSpecimen as exc:
        raise SystemExit(str(exc))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "box.json").write_text(json.dumps(out, indent=2))
    from bench.common import machine
    from bench.results import box_lines
    m = machine()
    head = ["# The thesis's box in the bench", "",
            f"Command: `/usr/bin/python3 -m bench.box --steps {a.steps} --repeat {a.repeat} --path {a.path}`, one run "
            f"on {m['cpu']} ({m['cores']} cores), engine_ext by {m.get('compiler', 'unknown')}, pair loop "
            f"{m.get('kernel_isa_auto', 'sse2')}. All figures: bench/out/box.json.", ""]
    (OUT.parent / "BOX.md").write_text("\n".join(head + box_lines(out)[1:]))
    print(json.dumps({k: v for k, v in out.items() if isinstance(v, (int, float))}, indent=2))


if __name__ == "__main__":
    main()
