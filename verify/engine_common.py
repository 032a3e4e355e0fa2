"""Shared helpers of the engine checks (verify/engine_checks.py and its helper modules).

* `ee()`: the engine_ext module, or raises ImportError.
* `material(...)`, `options(...)`: keyword builders with this suite's defaults
  (campaign-2-like: d = 1.8 mm, rho = 2650 kg/m^3, E = 1 GPa, r_k = 1).
* `pair_dt(...)`: Eq. 3.23, dt = pi/(2N) sqrt(m*/k_n) for one pair or one wall contact.
* `specimen(kind)`: a small dense periodic specimen, made once and cached on disk
  (default folder /tmp/dem_verify_cache, or $DEM_VERIFY_CACHE), restored exactly with
  Simulation.set_state (contact history included).
* `fit_order(N, err)`: observed order p of |err| ~ C N^-p (least squares in log-log).
* `write_packing_npz(sim, path)`: the interchange packing (docs/CONVENTIONS.md).

SI units; stresses compression-positive (the engine's convention).
"""
from __future__ import annotations

import fcntl
import json
import math
import os
import time
from pathlib import Path

import numpy as np

D_M = 1.8e-3           # particle diameter of the engine checks (campaign 2)
R_M = 0.5 * D_M
RHO = 2650.0           # kg/m^3
E_PA = 1.0e9           # Pa
CACHE_DIR = Path(os.environ.get("DEM_VERIFY_CACHE", "/tmp/dem_verify_cache"))


def ee():
    """The engine module (raises ImportError with the reason if it is not built)."""
    import engine_ext  # noqa: F401
    return engine_ext


def sphere_mass(r_m, rho=RHO):
    return rho * 4.0 / 3.0 * math.pi * r_m ** 3


def pair_kn(r1, r2, E=E_PA):
    """Eq. 3.7-3.8: series of k = E d of each body."""
    k1, k2 = E * 2 * r1, E * 2 * r2
    return k1 * k2 / (k1 + k2)


def wall_kn(r, E=E_PA, E_wall=E_PA):
    """Eq. 3.9: series of E d and E_wall d of the touching particle."""
    return pair_kn(r, r, E) if E_wall == E else (E * 2 * r) * (E_wall * 2 * r) / (E * 2 * r + E_wall * 2 * r)


def pair_dt(m_eff, kn, N):
    """Eq. 3.23 for one contact: dt = pi/(2N) sqrt(m*/k_n) (N steps per quarter period)."""
    return math.pi / (2.0 * N) * math.sqrt(m_eff / kn)


def material(restitution=0.3, mu=0.5, mu_rolling=0.3, eta=None, E=E_PA, rho=RHO, r_k=1.0, **kw):
    e = ee()
    return e.material(density_kg_m3=rho, young_Pa=E, restitution=restitution, stiffness_ratio=r_k,
                      mu=mu, mu_rolling=mu_rolling,
                      damping_ratio_override=-1.0 if eta is None else float(eta), **kw)


def options(rolling=True, twisting=True, energy=False, threads=1, **kw):
    # The suite measures stability limits on purpose, so the engine's refusal of an unstable
    # damped timestep is off here.
    kw.setdefault("refuse_unstable_damping", False)
    return ee().options(rolling=rolling, twisting=twisting, energy=energy, threads=threads, **kw)


def fit_order(N, err, n_min=None, n_max=None):
    """Observed order p in |err| = C N^-p, least squares on log|err| vs log N over
    n_min <= N <= n_max (points with err == 0 are skipped). Returns (p, C, n_points)."""
    N = np.asarray(N, float)
    err = np.abs(np.asarray(err, float))
    m = np.isfinite(err) & (err > 0)
    if n_min is not None:
        m &= N >= n_min
    if n_max is not None:
        m &= N <= n_max
    if m.sum() < 2:
        return float("nan"), float("nan"), int(m.sum())
    A = np.vstack([np.ones(m.sum()), -np.log(N[m])]).T
    c, p = np.linalg.lstsq(A, np.log(err[m]), rcond=None)[0]
    return float(p), float(math.exp(c)), int(m.sum())


def stress_invariants(s):
    """(p, q, |deviator|_F) of a compression-positive stress tensor."""
    s = 0.5 * (np.asarray(s, float) + np.asarray(s, float).T)
    p = np.trace(s) / 3.0
    dev = s - p * np.eye(3)
    q = math.sqrt(1.5 * float(np.sum(dev * dev)))
    return float(p), q, float(np.linalg.norm(dev))


def write_packing_npz(sim, path, with_velocities=True):
    d = {"positions_m": np.asarray(sim.positions_m), "radii_m": np.asarray(sim.radii_m, float),
         "cell_H_m": np.asarray(sim.cell_H_m)}
    if with_velocities:
        d["velocities_m_per_s"] = np.asarray(sim.velocities_m_per_s)
        d["spins_rad_per_s"] = np.asarray(sim.spins_rad_per_s)
    np.savez(path, **d)
    return path


# ------------------------------------------------------------------------------------
# cached specimens
# ------------------------------------------------------------------------------------
SPECIMENS = {
    # made by studies.specimen.prepare.make_specimen (isotropic compaction at mu 0.1, then K0 to 100 kPa
    # with mu 0.5, mu_r 0.3, restitution 0.3): the specimen of the verify checks
    "quick": dict(maker="make_specimen", n=300, seed=1, target_Pa=1e5),
    "full": dict(maker="make_specimen", n=500, seed=1, target_Pa=1e5),
    # fast isotropic preparation (tests): isotropic servo to 100 kPa at mu 0.1, then mu 0.5
    "test": dict(maker="fast_iso", n=200, seed=2, target_Pa=1e5),
}
# law of every cached specimen after preparation
SPECIMEN_LAW = dict(E=E_PA, rho=RHO, d=D_M, mu=0.5, mu_rolling=0.3, restitution=0.3, r_k=1.0)


def _fast_iso(n, seed, target_Pa, radii=None):
    from studies.specimen.prepare import consolidate, random_cloud
    e = ee()
    x, r, H = random_cloud(n, R_M if radii is None else radii, solid_fraction=0.30, seed=seed)
    sim = e.simulation(x, r, H, material=material(mu=0.1, mu_rolling=0.3),
                       options=options(local_damping=0.3))
    ok = consolidate(sim, target_Pa, axes=(True, True, True), on_mean_stress=True, max_strain_rate_per_s=20.0,
                     quiet=True, unbalanced_tolerance=0.02, hold_steps=200, stress_tolerance=0.01)
    sim.material = material(mu=SPECIMEN_LAW["mu"], mu_rolling=SPECIMEN_LAW["mu_rolling"])
    consolidate(sim, target_Pa, axes=(True, True, True), on_mean_stress=True, max_strain_rate_per_s=2.0,
                quiet=True, unbalanced_tolerance=0.02, hold_steps=200, stress_tolerance=0.01)
    sim.options = options()
    return sim, {"procedure": "verify.engine_common._fast_iso (isotropic servo, mu 0.1 then 0.5)",
                 "converged": bool(ok)}


def _make(spec):
    if spec["maker"] == "make_specimen":
        from studies.specimen.prepare import make_specimen
        sim, rec = make_specimen(n=spec["n"], diameter_m=D_M, young_Pa=E_PA, density_kg_m3=RHO,
                                 mu=SPECIMEN_LAW["mu"], mu_rolling=SPECIMEN_LAW["mu_rolling"],
                                 restitution=SPECIMEN_LAW["restitution"], target_Pa=spec["target_Pa"],
                                 seed=spec["seed"], quiet=True)
        rec = {k: v for k, v in rec.items() if isinstance(v, (int, float, str, bool))}
        return sim, rec
    return _fast_iso(spec["n"], spec["seed"], spec["target_Pa"])


def cached_sim(name, key, make, cache_dir=None, rebuild=False):
    """A Simulation made by make() -> (sim, info, law, opts) once and cached on disk as
    <cache>/<name>.state.npz (engine_ext.state_io: the exact state, radii as an extra, the key
    and info in the header); later calls restore it exactly. `key` (JSON-able) identifies the
    recipe: a different key rebuilds. law: dict with E, rho, mu, mu_rolling, restitution, r_k;
    opts: dict with rolling, twisting."""
    from engine_ext import state_io   # lazily, like ee(): the theory checks run without the engine
    cdir = Path(cache_dir) if cache_dir else CACHE_DIR
    cdir.mkdir(parents=True, exist_ok=True)
    key = json.dumps({"key": key, "v": 4}, sort_keys=True)
    path = cdir / f"{name}.state.npz"
    lock = open(cdir / f"{name}.lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another process may be making the same one
        if path.exists() and not rebuild:
            try:
                st, meta, extra = state_io.load(path)
                if meta.get("key") == key:
                    info = meta["info"]
                    sim = from_state(st, extra["radii_m"].tolist(), info["law"], options(**info["opts"]))
                    info["cached"] = str(path)
                    return sim, info
            except (state_io.StateFileError, KeyError):  # a stale or broken cache is rebuilt
                pass
        t0 = time.perf_counter()
        sim, info, law, opts = make()
        info = dict(info, law=law, opts=opts, made_wall_s=time.perf_counter() - t0,
                    p_Pa=float(np.trace(sim.stress_Pa()) / 3.0))
        state_io.save(path, sim.get_state(), meta={"key": key, "info": info},
                      extra={"radii_m": np.asarray(sim.radii_m, float)})
        st, _, extra = state_io.load(path)     # the run continues from what the file holds
        sim = from_state(st, extra["radii_m"].tolist(), law, options(**opts))
        info["cached"] = str(path)
        info["made_now"] = True
        return sim, info
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


def specimen_iso(n, seed=2, target_Pa=1e5, cache_dir=None):
    """A fast isotropic specimen of n particles (the 'test' recipe at another size), cached."""
    if n == SPECIMENS["test"]["n"] and seed == SPECIMENS["test"]["seed"] and target_Pa == SPECIMENS["test"]["target_Pa"]:
        return specimen("test", cache_dir)
    spec = dict(maker="fast_iso", n=int(n), seed=int(seed), target_Pa=float(target_Pa))

    def make():
        sim, rec = _make(spec)
        return sim, dict(rec, kind=f"iso_n{n}", n=int(n)), dict(SPECIMEN_LAW), {"rolling": True, "twisting": True}
    return cached_sim(f"specimen_iso_n{n}_s{seed}", {"spec": spec, "law": SPECIMEN_LAW}, make, cache_dir)


def specimen(kind="quick", cache_dir=None, rebuild=False):
    """(sim, info) for a cached specimen (see SPECIMENS). The first call makes it (tens of
    seconds) and writes <cache>/specimen_<kind>.npz; later calls restore it exactly."""
    if kind not in SPECIMENS:
        raise ValueError(f"kind must be one of {sorted(SPECIMENS)}, got {kind!r}")
    spec = SPECIMENS[kind]

    def make():
        sim, rec = _make(spec)
        return sim, dict(rec, kind=kind, n=spec["n"]), dict(SPECIMEN_LAW), {"rolling": True, "twisting": True}
    return cached_sim(f"specimen_{kind}", {"spec": spec, "law": SPECIMEN_LAW}, make, cache_dir, rebuild)


def from_state(st, radii_m, law=None, opts=None):
    """A Simulation restored exactly from a get_state() dict (radii and law given)."""
    e = ee()
    lw = dict(SPECIMEN_LAW if law is None else law)
    sim = e.simulation(np.asarray(st["positions_m"]), list(radii_m), np.asarray(st["cell_H_m"]),
                       material=material(restitution=lw["restitution"], mu=lw["mu"], mu_rolling=lw["mu_rolling"],
                                         E=lw["E"], rho=lw["rho"], r_k=lw["r_k"]),
                       options=opts or options())
    sim.set_state({k: v for k, v in st.items() if not k.startswith("_")})
    return sim
