"""The angle-of-repose scene on the engine: a base plate, a hollow cylinder standing on it and
the particles inside, under gravity. Nothing else is modelled: the cell is open (no periodic
axis: it only bins particles), there is no strain path and no cell controller.

The fill: particles on a loose jittered square lattice inside the cylinder (spacing 1.1 d_max,
seeded jitter and, for a grading, seeded assignment of sizes), dropped and left to settle under
gravity with the cylinder held. The cylinder is as tall as that loose column needs; the settled
column is shorter (its height is reported).
"""
from __future__ import annotations

import math

import numpy as np

import engine_ext as ee
from studies.repose.config import particles_of

LATTICE_SPACING = 1.1      # x d_max
JITTER = 0.04              # x d_max, uniform in each direction
BASE, CYLINDER = 0, 1      # wall indices


def fill_radii(cfg) -> np.ndarray:
    """The particles' radii: monodisperse d, or the campaign-3 grading sampled by number."""
    C = particles_of(cfg["campaign"])
    if C.poly:
        from studies.specimen.procedure import specimen_radii
        return np.asarray(specimen_radii(C, cfg["n_particles"], cfg["seed"]), dtype=float)
    return np.full(cfg["n_particles"], 0.5 * cfg["diameter_m"])


def lattice_fill(n, radius_m, r_max_m, seed):
    """n lattice sites (x, y, z) inside a cylinder of radius radius_m on the axis x = y = 0,
    from z = r_max up, layer by layer; a particle of radius r_max at a site clears the
    cylinder by 5 % of r_max."""
    a = LATTICE_SPACING * 2 * r_max_m
    reach = radius_m - 1.05 * r_max_m - JITTER * 2 * r_max_m
    if reach < 0:
        raise ValueError(f"cylinder_ratio: the cylinder (radius {radius_m:.4g} m) is too narrow for particles "
                         f"of radius {r_max_m:.4g} m")
    m = int(math.floor(reach / a))
    ij = [(i, j) for i in range(-m, m + 1) for j in range(-m, m + 1) if math.hypot(i * a, j * a) <= reach]
    per_layer = len(ij)
    layers = -(-n // per_layer)
    sites = np.array([(i * a, j * a, r_max_m * 1.05 + k * a) for k in range(layers) for (i, j) in ij])[:n]
    rng = np.random.default_rng(seed)
    return sites + rng.uniform(-JITTER, JITTER, sites.shape) * 2 * r_max_m


def domain(cfg, r_max_m, top_m):
    """The open cell that bins the particles: centred on the cylinder, wide enough for a heap of
    the whole fill at 15 degrees (wider heaps still run: a particle outside is binned at the edge)."""
    n, rbar = cfg["n_particles"], 0.5 * cfg["diameter_m"]
    bulk = n * 4.0 / 3.0 * math.pi * rbar ** 3 / 0.6
    r_heap = (3.0 * bulk / (math.pi * math.tan(math.radians(15.0)))) ** (1.0 / 3.0)
    half = max(1.3 * r_heap, 2 * cfg["cylinder_radius_m"]) + 4 * r_max_m
    return 2 * half, top_m + 4 * r_max_m


def build(cfg):
    """(sim, info): the filled cylinder before settling. info: the axis point, the cylinder's
    length, the loose column's top, the domain and the largest radius."""
    r = fill_radii(cfg)
    r_max = float(r.max())
    R = cfg["cylinder_radius_m"]
    x = lattice_fill(len(r), R, r_max, cfg["seed"])
    rng = np.random.default_rng(cfg["seed"] + 7919)
    r = r[rng.permutation(len(r))]   # sizes to sites at random (no size layering)
    top = float((x[:, 2] + r).max())
    length = top + 2 * r_max
    L, Hz = domain(cfg, r_max, length)
    axis = np.array([0.5 * L, 0.5 * L, 0.0])
    x = x + axis
    mat = ee.material(density_kg_m3=cfg["density_kg_m3"], young_Pa=cfg["young_Pa"],
                      restitution=cfg["restitution"], stiffness_ratio=cfg["stiffness_ratio"],
                      mu_static=cfg["mu"], mu_dynamic=cfg["mu"], mu_rolling=cfg["mu_rolling"])
    walls = [ee.plane_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), young_Pa=cfg["wall_young_Pa"], mu=cfg["mu"],
                           mu_rolling=cfg["mu_rolling"]),
             ee.cylinder_wall(tuple(axis), (0.0, 0.0, 1.0), R, length_m=length, young_Pa=cfg["wall_young_Pa"],
                              mu=cfg["mu"], mu_rolling=cfg["mu_rolling"])]
    opts = ee.options(rolling=True, twisting=True, gravity_m_per_s2=(0.0, 0.0, -cfg["gravity_m_per_s2"]),
                      threads=int(cfg["threads"]))
    sim = ee.simulation(x, r, np.diag([L, L, Hz]), material=mat, options=opts, walls=walls,
                        periodic=(False, False, False), steps_per_cycle_N=cfg["steps_per_cycle_N"])
    return sim, dict(axis_m=axis.tolist(), cylinder_length_m=length, loose_top_m=top, domain_m=[L, L, Hz],
                     r_max_m=r_max)

