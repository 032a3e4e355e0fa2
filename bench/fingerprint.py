"""Bitwise fingerprints of engine_ext trajectories, to compare two builds (or two commits).

    /usr/bin/python3 -m bench.fingerprint OUT.json          # the build on PYTHONPATH / the .pth
    PYTHONPATH=OLD/build/python /usr/bin/python3 -m bench.fingerprint old.json
    /usr/bin/python3 -m bench.fingerprint new.json --against old.json   # lists what differs
    /usr/bin/python3 -m bench.fingerprint sse2.json --kernel-isa sse2 --against new.json

On the bench's 2000-sphere specimen (`/usr/bin/python3 -m bench` caches it), each case shears
gamma_xy = 5 % at 50 Hz for 3000 steps and hashes (SHA-256, first 16 hex digits) the positions,
velocities, spins, forces, torques (in the user's particle order), the stress, the contacts and,
with energy on, the energy totals; it also resumes from a checkpoint taken at step 1500 and
hashes the result. Cases: default law (1 and 2 threads); energy on (1 and 2 threads); particles
reordered (1 and 2 threads; energy on and off); rolling off (energy on and off); twisting off. Equal
hashes: the same motion to the last bit.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext import state_io

CASES = [("base", {}, 1), ("energy", dict(energy=True), 1), ("energy_t2", dict(energy=True), 2),
         ("reorder_e", dict(energy=True, reorder=True), 2), ("noroll", dict(rolling=False, energy=True), 1),
         ("notwist", dict(twisting=False), 1), ("base_t2", {}, 2), ("reorder", dict(reorder=True), 2),
         ("noroll_noenergy", dict(rolling=False), 1), ("reorder_t1", dict(reorder=True), 1)]


def _h(a):
    return hashlib.sha256(np.ascontiguousarray(np.asarray(a, float)).tobytes()).hexdigest()[:16]


def _sim(pack, threads, kw, extra):
    mat = ee.material(young_Pa=1e9, density_kg_m3=2650, mu=0.5, mu_rolling=0.3, restitution=0.3)
    sim = ee.simulation(pack["positions_m"], pack["radii_m"], pack["cell_H_m"], material=mat,
                        options=ee.options(threads=threads, **kw, **extra))
    sim.set_strain_path(ee.strain_path(frequency_hz=50.0, ramp_cycles=0.0, gxy=0.05))
    return sim


def fingerprints(pack, extra=None):
    """extra: options added to every case (e.g. kernel_isa='sse2')."""
    out, extra = {}, dict(extra or {})
    for name, kw, threads in CASES:
        sim = _sim(pack, threads, kw, extra)
        sim.run(1500)
        checkpoint = sim.get_state()
        sim.run(1500)
        st = state_io.in_particle_order(sim.get_state())
        rec = {k: _h(st[k]) for k in ("positions_m", "velocities_m_per_s", "spins_rad_per_s", "forces_N", "torques_Nm")}
        rec["stress"] = _h(sim.stress_Pa())
        rec["contacts"] = {k: _h(v) for k, v in sim.contacts().items()}
        if kw.get("energy"):
            rec["energy"] = {k: float(v) for k, v in sim.energy().items()}
        again = _sim(pack, threads, kw, extra)
        again.set_state(checkpoint)
        again.run(1500)
        rec["resumed_positions_m"], rec["resumed_stress"] = _h(again.positions_m), _h(again.stress_Pa())
        out[name] = rec
        print(f"[fingerprint] {name}: positions {rec['positions_m']}, stress {rec['stress']}", flush=True)
    return out


def differences(a, b):
    return [f"{case}.{key}" for case in sorted(set(a) | set(b)) for key in sorted(set(a.get(case, {})) | set(b.get(case, {})))
            if a.get(case, {}).get(key) != b.get(case, {}).get(key)]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m bench.fingerprint", description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="where the fingerprints go (JSON)")
    ap.add_argument("--against", default=None, help="fingerprints of another build to compare with")
    ap.add_argument("--kernel-isa", default=None, choices=("auto", "sse2", "avx2", "avx512"),
                    help="the pair kernel's instruction set in every case (builds from issue 13's lanes on)")
    ap.add_argument("--skin-fraction", type=float, default=None,
                    help="the Verlet skin in every case (to compare with a build of another default skin: "
                         "the skin decides when positions are wrapped, hence round-off)")
    a = ap.parse_args(argv)
    from bench.__main__ import specimen
    fp = dict(engine=ee.__file__, compiler=getattr(ee._core, "compiler", "unknown"),
              kernel_isa=a.kernel_isa or "default", skin_fraction=a.skin_fraction or "default")
    extra = {"kernel_isa": a.kernel_isa} if a.kernel_isa else {}
    if a.skin_fraction is not None:
        extra["skin_fraction"] = a.skin_fraction
    fp["cases"] = fingerprints(dict(np.load(specimen())), extra)
    Path(a.out).write_text(json.dumps(fp, indent=1, sort_keys=True))
    if a.against:
        diff = differences(json.loads(Path(a.against).read_text())["cases"], fp["cases"])
        print("[fingerprint] bitwise the same as " + a.against if not diff else
              "[fingerprint] differs from " + a.against + ": " + ", ".join(diff))
        sys.exit(1 if diff else 0)


if __name__ == "__main__":
    main()
