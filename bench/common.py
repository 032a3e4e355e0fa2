"""What the bench modules share: the bench specimen (made once, cached), its periodic tiling,
the machine's description, and where results go."""
from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np

import engine_ext as ee

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
PARAMS = dict(diameter_m=1.8e-3, young_Pa=1e9, density_kg_m3=2650.0, mu=0.5, mu_rolling=0.3, restitution=0.3)
# The thesis's campaign-1 specimen and programme (campaigns.md): 16,672 particles, 5 Hz, ~70 cycles.
REFERENCE_PATH = dict(n=16672, frequency_hz=5.0, cycles=70)


def specimen(n=2000, seed=0):
    """K0-consolidated packing, made once by engine_ext and cached as a packing npz."""
    path = OUT / f"specimen_{n}_seed{seed}.npz"
    if path.exists():
        return path
    from studies.specimen.prepare import make_specimen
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


def machine():
    model = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return dict(cpu=model, cores=os.cpu_count(), python=platform.python_version(), platform=platform.platform(),
                compiler=getattr(ee._core, "compiler", "unknown"),
                kernel_isas=list(getattr(ee._core, "kernel_isas", ["sse2"])),
                kernel_isa_auto=ee._core.kernel_isa_used() if hasattr(ee._core, "kernel_isa_used") else "sse2")
