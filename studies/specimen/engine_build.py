"""Which engine build a cached specimen may be reused with: the build string every cache key and
specimen file records (`engine_ext <version> build <SHA-256 of the binary>`), kept across builds
that move the same.

Any C++ edit (a rename, a comment in a header that moves a line number) changes the binary's
hash, and with it every cache key: hours of reference specimens would be made again for a
refactor that changes no number. So the engine is fingerprinted by what it does as well: a
short canonical run of each scene kind the preparations use (a periodic cell compressed by a
velocity gradient, with rolling, twisting, local damping and the energy bookkeeping; two walls
under gravity with the top wall's stress servo; the six cell-face walls of the box under a
shear), hashed bit for bit. ENGINE_BUILDS maps such a behaviour hash to the build string under
which specimens were first keyed; a build that moves the same reports that string, and the
caches hold. A build whose motion differs has a new behaviour hash and reports its own binary's
string, so nothing made by another motion is reused. Add an entry (`/usr/bin/python3 -m
studies.specimen engine-build --register`) only for a build checked to move bit for bit as the
old one on the bench's fingerprint cases too (docs/performance.md).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext.atomic_io import atomic_write_text

ENGINE_BUILDS = Path(__file__).with_name("engine_builds.json")
_MEMO = {}


def binary_build() -> str:
    """`engine_ext <version> build <first 16 hex of the binary's SHA-256>`."""
    if "bin" not in _MEMO:
        h = hashlib.sha256()
        with open(ee._core.__file__, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        _MEMO["bin"] = f"engine_ext {ee.__version__} build {h.hexdigest()[:16]}"
    return _MEMO["bin"]


def _material(mu=0.5):
    return ee.material(density_kg_m3=2650.0, young_Pa=1e8, restitution=0.3, stiffness_ratio=1.0,
                       mu_static=mu, mu_dynamic=mu, mu_rolling=0.3)


def _lattice(n_side, spacing_m, r_m, seed):
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) * spacing_m
    x = np.array([(a, b, c) for a in g for b in g for c in g]) + rng.uniform(-0.02, 0.02, (n_side ** 3, 3)) * spacing_m
    r = r_m * (1.0 + rng.uniform(-0.05, 0.05, n_side ** 3))
    return x, r


def canonical_states(mu=0.5):
    """The final engine states (get_state) of the three canonical runs; mu: the sliding friction
    (the tests move it to show the hash sees the law)."""
    L = 4e-3
    out = []
    # 1. periodic cell, isotropic compression by the velocity gradient
    x, r = _lattice(4, L / 4, 0.52e-3, 1)
    sim = ee.simulation(x, r, np.diag([L, L, L]), material=_material(mu), periodic=(True, True, True),
                        options=ee.options(rolling=True, twisting=True, local_damping=0.2, energy=True, threads=1))
    sim.set_velocity_gradient(np.diag([-2.0, -2.0, -2.0]))
    sim.run(1500)
    out.append(sim.get_state())
    # 2. two walls under gravity, the top one a stress servo
    x, r = _lattice(4, L / 4, 0.5e-3, 2)
    walls = [ee.plane_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), young_Pa=1e10),
             ee.plane_wall((0.0, 0.0, L), (0.0, 0.0, -1.0), young_Pa=1e10)]
    sim = ee.simulation(x, r, np.diag([L, L, L + 1e-3]), material=_material(mu), walls=walls,
                        periodic=(True, True, False),
                        options=ee.options(rolling=True, twisting=True, gravity_m_per_s2=(0.0, 0.0, -9.81), threads=1))
    sim.set_wall_servo(1, 5e3, max_speed_m_per_s=0.02, relaxation_steps=200.0, stress_tolerance=1e-3,
                       unbalanced_tolerance=0.01, hold_steps=50)
    sim.run(1500)
    out.append(sim.get_state())
    # 3. the six cell-face walls of the box under a simple shear
    x, r = _lattice(4, L / 4, 0.51e-3, 3)
    sim = ee.simulation(x, r, np.diag([L, L, L]), material=_material(mu), walls=ee.box_walls(young_Pa=1e10),
                        periodic=(False, False, False), options=ee.options(rolling=True, twisting=True, threads=1))
    sim.set_velocity_gradient(np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    sim.run(1500)
    out.append(sim.get_state())
    return out


def behaviour_hash(mu=0.5) -> str:
    """SHA-256 (first 16 hex) of the canonical runs' final states, every array's bytes in key order."""
    h = hashlib.sha256()
    for st in canonical_states(mu):
        for k in sorted(st):
            v = st[k]
            if isinstance(v, (np.ndarray, list, tuple)):
                a = np.ascontiguousarray(np.asarray(v))
                if a.dtype.kind in "fiub":
                    h.update(k.encode())
                    h.update(a.tobytes())
    return h.hexdigest()[:16]


def behaviour() -> str:
    """This build's behaviour hash, computed once per binary (cached in the system tmp)."""
    if "beh" not in _MEMO:
        memo = Path(tempfile.gettempdir()) / "dem_engine_behaviour" / (binary_build().split()[-1] + ".txt")
        if memo.is_file():
            _MEMO["beh"] = memo.read_text().strip()
        else:
            _MEMO["beh"] = behaviour_hash()
            memo.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(memo, _MEMO["beh"] + "\n")
    return _MEMO["beh"]


def known_builds() -> dict:
    return json.loads(ENGINE_BUILDS.read_text()) if ENGINE_BUILDS.is_file() else {}


def engine_build() -> str:
    """The build string caches are keyed by: the one first registered for this build's behaviour,
    else this binary's own."""
    return known_builds().get(behaviour(), binary_build())


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen engine-build",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--register", action="store_true", help="map this build's behaviour to its binary's string "
                    "(only where the behaviour hash is not registered yet)")
    a = ap.parse_args(argv)
    b, s = behaviour(), binary_build()
    known = known_builds()
    if a.register and b not in known:
        known[b] = s
        atomic_write_text(ENGINE_BUILDS, json.dumps(known, indent=1, sort_keys=True) + "\n")
    print(json.dumps(dict(binary=s, behaviour=b, keyed_as=known.get(b, s), registered=b in known), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
