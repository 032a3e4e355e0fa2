"""Demo: constant-volume cyclic simple shear of a small built-in specimen with engine_ext.

    /usr/bin/python3 studies/demo.py [--n 300] [--cycles 3] [--out results/demo]
    yade -n -x studies/demo.py   (same, inside YADE's interpreter)

A 300-sphere periodic specimen (d = 1.8 mm, E = 1e9 Pa, mu = 0.5, mu_r = 0.3, restitution 0.3) is
K0-consolidated to sigma_z = 100 kPa, then sheared at constant volume, gamma_xy = 0.5 % sin(2 pi f t).
It prints the stress path (compression-positive, kPa) and writes stress_path.csv and stress_path.png.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

import engine_ext as ee
from studies import REPO_ROOT as ROOT
from studies.specimen.prepare import make_specimen


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--cycles", type=float, default=3.0)
    ap.add_argument("--frequency", type=float, default=20.0, help="Hz (quasi-static at this size: I < 1e-3)")
    ap.add_argument("--amplitude", type=float, default=0.005, help="shear strain amplitude (fraction)")
    ap.add_argument("--out", default=str(ROOT / "results" / "demo"))
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"[demo] K0-consolidating {a.n} spheres (seed {a.seed}) ...", flush=True)
    sim, rec = make_specimen(n=a.n, seed=a.seed, quiet=True)
    print(f"[demo] specimen: e = {rec['e']:.4f}, dt = {sim.dt_s:.3e} s (Eq. 3.23, N = 15), {rec['wall_time_s']:.0f} s")
    sim.set_strain_path(ee.strain_path(frequency_hz=a.frequency, ramp_cycles=0.0, gxy=a.amplitude))
    steps_per_cycle = int(round(1.0 / (a.frequency * sim.dt_s)))
    every = max(1, steps_per_cycle // 40)
    p0 = np.trace(sim.stress_Pa()) / 3
    t_start = sim.time_s
    rows = []
    t0 = time.perf_counter()
    print(f"{'cycle':>6} {'gamma_xy %':>10} {'tau_xy kPa':>10} {'p kPa':>8} {'q kPa':>8} {'Z':>6}")
    for k in range(int(a.cycles * steps_per_cycle / every)):
        sim.run(every)
        s = sim.stress_Pa()
        p = np.trace(s) / 3
        dev = s - p * np.eye(3)
        q = np.sqrt(1.5 * np.sum(dev * dev))
        gamma = sim.cell_H_m[1, 0] / sim.cell_H_m[0, 0]  # cell tilt: u_y along x (thesis Eq. 4.2)
        tau = -s[1, 0]  # shear stress work-conjugate to gamma (positive along the imposed shear)
        Z = sim.contact_stats()["Z"]
        cycle = (sim.time_s - t_start) * a.frequency
        rows.append((sim.time_s - t_start, cycle, gamma, tau, p, q, Z))
        if k % 10 == 0:
            print(f"{cycle:6.2f} {gamma*100:10.4f} {tau/1e3:10.3f} {p/1e3:8.3f} {q/1e3:8.3f} {Z:6.3f}", flush=True)
    arr = np.array(rows)
    header = ("engine_ext demo: CV cyclic simple shear. Normal stresses compression-positive (Love-Weber), kPa;\n"
              "gamma_xy = cell tilt (u_y along x); tau_xy = shear stress positive along the imposed shear.\n"
              f"n = {a.n}, seed = {a.seed}, f = {a.frequency} Hz, amplitude = {a.amplitude}, dt = {sim.dt_s:.4e} s\n"
              "t_s, cycle, gamma_xy, tau_xy_kPa, p_kPa, q_kPa, Z")
    arr_out = arr.copy()
    arr_out[:, 3:6] /= 1e3
    np.savetxt(out / "stress_path.csv", arr_out, delimiter=",", header=header, fmt="%.8g")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(arr[:, 2] * 100, arr[:, 3] / 1e3)
    ax[0].set_xlabel("gamma_xy (%)"); ax[0].set_ylabel("tau_xy (kPa)"); ax[0].set_title("stress-strain")
    ax[1].plot(arr[:, 4] / 1e3, arr[:, 3] / 1e3)
    ax[1].set_xlabel("p' (kPa)"); ax[1].set_ylabel("tau_xy (kPa)"); ax[1].set_title("stress path (compression +)")
    fig.tight_layout()
    fig.savefig(out / "stress_path.png", dpi=120)
    print(f"[demo] p'0 = {p0/1e3:.2f} kPa -> p' = {arr[-1,4]/1e3:.2f} kPa after {a.cycles} cycles; "
          f"{sim.step_count} steps, {time.perf_counter()-t0:.1f} s of shear. Wrote {out}/stress_path.csv, .png")


if __name__ == "__main__":
    main(sys.argv[1:] if "yade" not in sys.argv[0] else [x for x in sys.argv[1:] if not x.endswith("demo.py")])
