"""Specimen preparation with engine_ext: a loose periodic cloud, isotropic compaction, and
K0 consolidation (model.md section 5). Compression-positive stresses throughout.

The procedure, as a method section would state it:
1. Random sequential addition of spheres into a cubic periodic cell at a low solid
   fraction (default 0.30), from a seeded generator.
2. Isotropic compaction by a mean-stress servo to a pre-stress, with the compaction
   friction mu_compaction (lower mu gives a denser packing) and Cundall local damping
   (numerical, preparation only).
3. K0 consolidation: lateral strains held at zero, a servo on sigma_z (or on p'), with the
   study's friction restored, until the stress is within tolerance and the unbalanced-force
   ratio is below its limit for a number of consecutive checks.
"""
from __future__ import annotations

import time

import numpy as np

import engine_ext as ee
from studies.core.parameters import PREPARATION_SKIN_FRACTION  # a specimen is a function of its key


def random_cloud(n: int, radii_m, solid_fraction: float = 0.30, seed: int = 0, max_tries: int = 2000):
    """n non-overlapping spheres in a cubic periodic cell; returns (positions_m, radii_m, H).

    Random sequential addition gets slow near its jamming limit (~0.38); if a sphere cannot be
    placed, the cloud is restarted at 0.9x the solid fraction (printed), same seed."""
    while True:
        try:
            return _random_cloud(n, radii_m, solid_fraction, seed, max_tries)
        except _CloudFull:
            if solid_fraction * 0.9 < 0.01:
                raise
            print(f"[random_cloud] solid fraction {solid_fraction:.3f} too dense for RSA with n = {n}; "
                  f"retrying at {solid_fraction*0.9:.3f}", flush=True)
            solid_fraction *= 0.9


class _CloudFull(RuntimeError):
    pass


def _random_cloud(n, radii_m, solid_fraction, seed, max_tries):
    from scipy.spatial import cKDTree
    if n < 1:
        raise ValueError(f"n = {n}: must be >= 1")
    if not 0.01 <= solid_fraction <= 0.45:
        raise ValueError(f"solid_fraction = {solid_fraction}: allowed range [0.01, 0.45]")
    rng = np.random.default_rng(seed)
    radii = np.broadcast_to(np.asarray(radii_m, float), (n,)).copy()
    if np.any(~np.isfinite(radii)) or np.any(radii <= 0):
        raise ValueError("radii_m: every radius must be finite and > 0")
    radii = np.sort(radii)[::-1]  # place large spheres first
    side = (np.sum(4.0 / 3.0 * np.pi * radii**3) / solid_fraction) ** (1.0 / 3.0)
    rmax = radii.max()
    placed = np.empty((n, 3))
    count = 0
    tree, tree_count = None, 0
    for k in range(n):
        for _ in range(max_tries):
            x = rng.random(3) * side
            if count:
                if tree is None or count - tree_count > 64:
                    tree, tree_count = cKDTree(placed[:count], boxsize=side), count
                idx = tree.query_ball_point(x, radii[k] + rmax)
                d = placed[:tree_count][idx] - x
                d -= side * np.round(d / side)
                if idx and np.any(np.sum(d * d, 1) < (radii[k] + radii[idx]) ** 2):
                    continue
                d = placed[tree_count:count] - x
                d -= side * np.round(d / side)
                if len(d) and np.any(np.sum(d * d, 1) < (radii[k] + radii[tree_count:count]) ** 2):
                    continue
            placed[count] = x
            count += 1
            break
        else:
            raise _CloudFull(f"random_cloud: could not place sphere {k} after {max_tries} tries; "
                               f"lower solid_fraction (now {solid_fraction})")
    return placed, radii, np.eye(3) * side


def void_ratio(sim) -> float:
    r = np.asarray(sim.radii_m)
    solid = np.sum(4.0 / 3.0 * np.pi * r**3)
    return sim.volume_m3 / solid - 1.0


def _progress(label, sim, t0, extra=""):
    s = sim.stress_Pa()
    print(f"[{label}] step {sim.step_count:8d}  p' = {np.trace(s)/3e3:9.3f} kPa  sigma_z = {s[2,2]/1e3:9.3f} kPa"
          f"  e = {void_ratio(sim):.4f}  Z = {sim.contact_stats()['Z']:.3f}  unb = {sim.unbalanced_force_ratio():.3g}"
          f"  {sim.step_count/(time.perf_counter()-t0+1e-9):.0f} steps/s {extra}", flush=True)


def consolidate(sim, target_Pa: float, axes=(False, False, True), on_mean_stress=False,
                max_strain_rate_per_s: float = 2.0, max_steps: int = 400_000, report_every: int = 20_000,
                label: str = "K0", quiet: bool = False, unbalanced_tolerance=0.01, stress_tolerance=5e-3,
                hold_steps=2000, info=None):
    """Runs a stress servo until it converges (stress tolerance and unbalanced force).

    hold_steps counts consecutive servo checks inside both tolerances (the engine checks
    every 50 steps). If `info` is a dict it receives steps, stop_reason and
    last_velocity_gradient_per_s (the servo's last strain rate, before the cell is stopped)."""
    sim.set_stress_servo(ee.stress_servo(target_Pa, axes=axes, on_mean_stress=on_mean_stress,
                                         max_strain_rate_per_s=max_strain_rate_per_s,
                                         stress_tolerance=stress_tolerance, unbalanced_tolerance=unbalanced_tolerance,
                                         hold_steps=hold_steps))
    t0 = time.perf_counter()
    done, stop = 0, "steps_done"
    while done < max_steps:
        steps, stop = sim.run(min(report_every, max_steps - done))
        done += steps
        if not quiet:
            _progress(label, sim, t0)
        if stop == "servo_converged":
            break
    if info is not None:
        info.update(steps=done, stop_reason=stop,
                    last_velocity_gradient_per_s=np.array(sim.velocity_gradient_per_s, dtype=float))
    sim.set_velocity_gradient(np.zeros((3, 3)))
    return stop == "servo_converged"


def boxed_cloud(x, r, H):
    """A periodic cloud (positions in [0, side)^3) moved into a box one largest diameter wider,
    so that no sphere touches a face: (positions_m, H_box)."""
    rmax = float(np.max(r))
    x = np.mod(np.asarray(x, float), np.diag(H))  # the cloud's periodic images back into the cell
    return x + rmax, np.asarray(H, float) + 2 * rmax * np.eye(3)


def make_specimen(n: int = 2000, diameter_m: float = 1.8e-3, young_Pa: float = 1e9, density_kg_m3: float = 2650.0,
                  mu: float = 0.5, mu_rolling: float = 0.3, restitution: float = 0.3, mu_compaction: float = 0.1,
                  target_Pa: float = 1e5, k0_on_mean_stress: bool = False, seed: int = 0, threads: int = 1,
                  local_damping: float = 0.2, quiet: bool = False, radii_m=None, box_wall_young_Pa=None):
    """A K0-consolidated specimen; returns (sim, record). Rates are scaled to keep the inertial
    number quasi-static during preparation. Periodic by default; with box_wall_young_Pa, in a
    box of six frictionless walls that are the faces of the cell (the cell's servos move them,
    and the walls push the particles)."""
    radii = np.full(n, diameter_m / 2) if radii_m is None else np.asarray(radii_m, float)
    x, r, H = random_cloud(n, radii, seed=seed)
    mat = ee.material(density_kg_m3=density_kg_m3, young_Pa=young_Pa, restitution=restitution,
                      stiffness_ratio=1.0, mu=mu_compaction, mu_rolling=mu_rolling)
    opt = ee.options(rolling=True, twisting=True, local_damping=local_damping, threads=threads,
                     skin_fraction=PREPARATION_SKIN_FRACTION)
    if box_wall_young_Pa is None:
        sim = ee.simulation(x, r, H, material=mat, options=opt)
    else:
        x, H = boxed_cloud(x, r, H)
        sim = ee.simulation(x, r, H, material=mat, options=opt, periodic=(False, False, False),
                            walls=ee.box_walls(young_Pa=box_wall_young_Pa))
    t0 = time.perf_counter()
    consolidate(sim, 0.5 * target_Pa, axes=(True, True, True), on_mean_stress=True, label="iso",
                max_strain_rate_per_s=5.0, quiet=quiet, unbalanced_tolerance=0.05, hold_steps=500)
    sim.material = ee.material(density_kg_m3=density_kg_m3, young_Pa=young_Pa, restitution=restitution,
                               stiffness_ratio=1.0, mu=mu, mu_rolling=mu_rolling)
    ok = consolidate(sim, target_Pa, axes=(False, False, True), on_mean_stress=k0_on_mean_stress,
                     max_strain_rate_per_s=0.5, label="K0", quiet=quiet)
    o = sim.options
    o.local_damping = 0.0
    sim.options = o
    # procedure: the name as first recorded in specimen provenance (kept; this module moved from studies/prepare.py)
    record = dict(procedure="studies.prepare.make_specimen", n=n, diameter_m=diameter_m, young_Pa=young_Pa,
                  density_kg_m3=density_kg_m3, mu=mu, mu_rolling=mu_rolling, restitution=restitution,
                  mu_compaction=mu_compaction, target_Pa=target_Pa, seed=seed, converged=ok,
                  boundary="periodic" if box_wall_young_Pa is None else "box of six cell-face walls",
                  box_wall_young_Pa=box_wall_young_Pa,
                  wall_time_s=time.perf_counter() - t0, e=void_ratio(sim), steps=sim.step_count,
                  timestep=sim.timestep_record)
    return sim, record
