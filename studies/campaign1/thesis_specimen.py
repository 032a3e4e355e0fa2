"""The thesis's own campaign-1 specimen, made the thesis's way (section 4.3.2), in engine_ext's
box of six frictionless cell-face walls:

1. a cuboid L x L x 2L (L = 10 mm in the thesis) holding n spheres dispersed at random, at
   rest, through its whole height, as the inlet below the top wall disperses them;
2. the pour: they fall under g = 0.1 m/s^2 (the thesis's value) with the study's sliding
   friction (mu = 0.5) and the compaction's rolling resistance mu_r,c, until the bed has
   settled (below);
3. the compaction: the top wall moves down at a constant speed until the box is a cube of
   edge L (the thesis: 0.2 mm/s; here scaled by `wall_speed_factor`, stated with the inertial
   number it gives). The lid's travel through empty space above the bed is made fast, since it
   touches nothing there;
4. gravity off, mu_r set back to 0.35, and the held cube relaxes until the unbalanced-force
   ratio is below 0.01.

No void ratio is converted or searched: n and L give e. mu_r,c is the one knob, searched
(studies.campaign1.thesis_search) so that the central cube (the middle 9 mm of 10, fractional
0.05-0.95, as the thesis measures) ends at p' = 100 kPa.

Compression-positive stresses. The state is checkpointed (exact engine state) every few
minutes of wall time, so that a reference-size preparation resumes where it stopped."""
from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

import engine_ext as ee
from engine_ext import state_io
from engine_ext.atomic_io import atomic_write_text

from studies.campaign1.config import CAMPAIGN as C
from studies.core.parameters import PREPARATION_SKIN_FRACTION
from studies.core.runner import log as _log

THESIS_EDGE_M = 10e-3                      # the thesis's cube, 25 d
THESIS_N = {0.79: 16672, 0.75: 17053}      # section 4.3.2: the count sets e in the 10 mm cube
QUICK_EDGE_M = 5e-3                        # half the edge (12.5 d): the count scaled by volume
SIZES = {"reference": THESIS_EDGE_M, "quick": QUICK_EDGE_M}
POUR_GRAVITY_M_S2 = 0.1                    # "so that they rebound slightly and settle homogeneously"
THESIS_WALL_SPEED_M_S = 0.2e-3
MEASUREMENT_CUBE = ((0.05, 0.05, 0.05), (0.95, 0.95, 0.95))   # the central 9 mm of 10 mm
SETTLED_KE_RATIO = 0.01      # pour settled: mean kinetic energy below this share of m g d per particle
RELAXED_UNBALANCED = 0.01
MIN_EDGE_D = 6.0
PROCEDURE = "studies.campaign1.thesis_specimen (thesis section 4.3.2: pour under g = 0.1, lid compaction)"
PROCEDURE_VERSION = 1
CHECKPOINT_WALL_S = 300.0


class PreparationError(ValueError):
    """Input outside its range, refused with one line naming the parameter."""


@dataclasses.dataclass(frozen=True)
class Recipe:
    size: str                     # 'quick' or 'reference'
    e_label: float                # the thesis's e this count stands for (0.79 or 0.75)
    n: int
    edge_m: float
    mu_rolling_compaction: float
    wall_speed_factor: float = 50.0
    seed: int = 0

    @property
    def wall_speed_m_s(self):
        return THESIS_WALL_SPEED_M_S * self.wall_speed_factor

    def key(self):
        return (f"c1thesis_{self.size}_n{self.n}_mur{self.mu_rolling_compaction:.4f}"
                f"_v{self.wall_speed_factor:g}_s{self.seed}")


def thesis_count(e_label, size):
    """The particle count of the thesis's e in a box of this size: the thesis's count at 10 mm,
    scaled by volume (rounded) at half the edge."""
    e = min(THESIS_N, key=lambda x: abs(x - float(e_label)))
    if abs(e - float(e_label)) > 1e-9:
        raise PreparationError(f"e = {e_label}: the thesis gives counts for e in {sorted(THESIS_N)} only")
    return int(round(THESIS_N[e] * (SIZES[size] / THESIS_EDGE_M) ** 3))


def recipe(size, e_label, mu_rolling_compaction, wall_speed_factor=50.0, seed=0, n=None):
    if size not in SIZES:
        raise PreparationError(f"size = {size!r}: allowed quick, reference")
    n = thesis_count(e_label, size) if n is None else int(n)
    return check(Recipe(size, float(e_label), n, SIZES[size], float(mu_rolling_compaction),
                        float(wall_speed_factor), int(seed)))


RANDOM_CLOSE_PACKING = 0.64   # no random packing of equal spheres is denser; walls only lower it


def check(rc: Recipe) -> Recipe:
    d = C.diameter_m
    if not rc.edge_m / d >= MIN_EDGE_D:
        raise PreparationError(f"edge = {rc.edge_m:g} m = {rc.edge_m / d:.2f} d: the box must be >= {MIN_EDGE_D:g} d")
    phi = rc.n * math.pi / 6.0 * d ** 3 / rc.edge_m ** 3
    phi_max = RANDOM_CLOSE_PACKING
    if not 1 <= rc.n or phi > phi_max:
        raise PreparationError(f"n = {rc.n}: solid fraction {phi:.3f} in the {rc.edge_m * 1e3:g} mm cube; allowed "
                               f"1 <= n with solid fraction <= {phi_max:.3f} (random close packing)")
    if not 0.0 <= rc.mu_rolling_compaction <= 1.0:
        raise PreparationError(f"mu_rolling_compaction = {rc.mu_rolling_compaction}: allowed [0, 1]")
    if not 0.1 <= rc.wall_speed_factor <= 1000.0:
        raise PreparationError(f"wall_speed_factor = {rc.wall_speed_factor}: allowed [0.1, 1000] x 0.2 mm/s")
    return rc


def inlet_cloud(n, edge_m, radius_m, seed):
    """n non-overlapping spheres at rest, uniform through the L x L x 2L cuboid, no centre
    closer than r to a wall (random sequential addition, seeded)."""
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(seed)
    lo = np.full(3, radius_m)
    hi = np.array([edge_m, edge_m, 2 * edge_m]) - radius_m
    placed = np.empty((n, 3))
    count, tree, tree_n = 0, None, 0
    tries = 0
    while count < n:
        tries += 1
        if tries > 2000 * n:
            raise PreparationError(f"n = {n}: the inlet cloud could not be placed in the cuboid")
        x = lo + rng.random(3) * (hi - lo)
        if tree is not None and tree.query_ball_point(x, 2 * radius_m):
            continue
        if count > tree_n and np.any(np.sum((placed[tree_n:count] - x) ** 2, 1) < (2 * radius_m) ** 2):
            continue
        placed[count] = x
        count += 1
        if count - tree_n > 64:
            tree, tree_n = cKDTree(placed[:count]), count
    return placed


def _material(mu_rolling):
    return C.material(mu_rolling=mu_rolling)


def inertial_number(speed_m_s, edge_m, p_Pa=100e3):
    """I (Eq. 3.32) of the compaction at its end: strain rate v / L, at p'."""
    return speed_m_s / edge_m * C.diameter_m * math.sqrt(C.density_kg_m3 / p_Pa)


def new_simulation(rc: Recipe, threads=1):
    r = C.diameter_m / 2
    x = inlet_cloud(rc.n, rc.edge_m, r, rc.seed)
    opt = ee.options(rolling=True, twisting=True, local_damping=0.0, threads=int(threads),
                     skin_fraction=PREPARATION_SKIN_FRACTION, gravity_m_per_s2=(0.0, 0.0, -POUR_GRAVITY_M_S2))
    return ee.simulation(x, np.full(rc.n, r), np.diag([rc.edge_m, rc.edge_m, 2 * rc.edge_m]),
                         material=_material(rc.mu_rolling_compaction), options=opt, periodic=(False, False, False),
                         walls=ee.box_walls(young_Pa=C.wall_young_Pa))


def _mean_ke_ratio(sim):
    m = C.density_kg_m3 * math.pi / 6 * C.diameter_m ** 3
    return sim.energy()["kinetic_J"] / sim.n_particles / (m * POUR_GRAVITY_M_S2 * C.diameter_m)


def _top_z(sim):
    return float(np.max(np.asarray(sim.positions_m)[:, 2])) + C.diameter_m / 2


class _Run:
    """The phases as a resumable state machine: phase and its record in a JSON beside the
    exact engine state."""

    def __init__(self, rc, sim, ck, quiet):
        self.rc, self.sim, self.ck, self.quiet = rc, sim, ck, quiet
        self.rec = dict(phase="pour", pour=None, compaction=None, relax=None)
        self.t_ck = time.perf_counter()

    def save(self, force=False):
        if self.ck is None or (not force and time.perf_counter() - self.t_ck < CHECKPOINT_WALL_S):
            return
        state_io.save(self.ck, self.sim.get_state(), {"recipe": dataclasses.asdict(self.rc)})
        atomic_write_text(str(self.ck) + ".json", json.dumps(self.rec, indent=1))
        self.t_ck = time.perf_counter()

    @classmethod
    def resume(cls, rc, ck, threads, quiet):
        sim = new_simulation(rc, threads)
        if ck is not None and Path(ck).is_file() and Path(str(ck) + ".json").is_file():
            try:
                st, meta, _ = state_io.load(ck)
                if meta.get("recipe") == dataclasses.asdict(rc):
                    sim.set_state(st)
                    run = cls(rc, sim, ck, quiet)
                    run.rec = json.loads(Path(str(ck) + ".json").read_text())
                    _log(f"[thesis specimen] resumed {ck} in phase {run.rec['phase']} at step {sim.step_count}", quiet)
                    if run.rec["phase"] == "relax":  # the material is not part of the state
                        sim.material = _material(C.mu_rolling)
                    return run
            except state_io.StateFileError as exc:
                _log(f"[thesis specimen] checkpoint {ck} unusable ({exc}); starting again", quiet)
        return cls(rc, sim, ck, quiet)

    def pour(self, chunk=5000):
        sim, rc = self.sim, self.rc
        t_min = math.sqrt(2 * rc.edge_m / POUR_GRAVITY_M_S2)     # the top of the cloud reaches the bed's height
        t0 = time.perf_counter()
        while True:
            sim.run(chunk)
            ke = _mean_ke_ratio(sim)
            if sim.step_count % (40 * chunk) == 0:
                _log(f"[pour {rc.key()}] t = {sim.time_s:.4f} s  step {sim.step_count}  KE/(m g d) = {ke:.3g}  "
                     f"top {_top_z(sim) * 1e3:.3f} mm  Z = {sim.contact_stats()['Z']:.2f}  "
                     f"{sim.step_count / (time.perf_counter() - t0 + 1e-9):.0f} steps/s", self.quiet)
            if sim.time_s >= t_min and ke < SETTLED_KE_RATIO:
                break
            if sim.time_s > 20 * t_min:
                raise RuntimeError(f"pour of {rc.key()} has not settled after {sim.time_s:.3f} s (KE ratio {ke:.3g})")
            self.save()
        self.rec["pour"] = dict(t_s=float(sim.time_s), steps=int(sim.step_count), bed_top_m=_top_z(sim),
                                ke_ratio=ke, settled_time_min_s=t_min)
        self.rec["phase"] = "lid"
        self.save(force=True)

    def compact(self, chunk=500):
        """The lid (the cell's z face) down to z = L: fast through empty space, then at the
        recipe's speed, with the velocity gradient L_zz = -v / H_zz set each chunk."""
        sim, rc = self.sim, self.rc
        dt = sim.dt_s
        fast = 1.0                                              # m/s, above the bed only
        start = None
        while True:
            H = float(np.asarray(sim.cell_H_m)[2, 2])
            if H <= rc.edge_m * (1 + 1e-12):
                break
            gap = H - _top_z(sim)
            v = fast if (self.rec["phase"] == "lid" and gap > 0.25 * C.diameter_m) else rc.wall_speed_m_s
            if v != fast and self.rec["phase"] == "lid":
                self.rec["phase"] = "compaction"
                self.rec["compaction_start"] = dict(H_m=H, step=int(sim.step_count), t_s=float(sim.time_s))
            n = chunk
            Lzz = -v / H
            if H * math.exp(Lzz * n * dt) < rc.edge_m:              # the last chunk lands on L exactly
                n = max(1, int(math.ceil(math.log(rc.edge_m / H) / (Lzz * dt))))
                Lzz = math.log(rc.edge_m / H) / (n * dt)
            Lg = np.zeros((3, 3))
            Lg[2, 2] = Lzz
            sim.set_velocity_gradient(Lg)
            sim.run(n)
            if start is None:
                start = time.perf_counter()
            if self.rec["phase"] == "compaction" and sim.step_count % (10 * chunk) < n:
                p = float(np.trace(sim.region_stress(*MEASUREMENT_CUBE)["stress_Pa"]) / 3e3)
                self.rec.setdefault("trajectory", []).append([float(np.asarray(sim.cell_H_m)[2, 2]), p])
                if sim.step_count % (200 * chunk) < n:
                    _log(f"[lid {rc.key()}] H = {H * 1e3:.4f} mm  v = {v * 1e3:.3g} mm/s  p'_cube = {p:.3f} kPa  "
                         f"step {sim.step_count}", self.quiet)
            self.save()
        sim.set_velocity_gradient(np.zeros((3, 3)))
        cs = self.rec.get("compaction_start") or {}
        s = np.asarray(sim.region_stress(*MEASUREMENT_CUBE)["stress_Pa"])
        self.rec["compaction"] = dict(start_H_m=cs.get("H_m"), trajectory_H_m_p_cube_kPa=self.rec.pop("trajectory", []),
                                      steps=int(sim.step_count) - int(cs.get("step", 0)),
                                      t_s=float(sim.time_s) - float(cs.get("t_s", 0.0)),
                                      p_cube_end_kPa=float(np.trace(s) / 3e3),
                                      wall_speed_m_s=rc.wall_speed_m_s, wall_speed_factor=rc.wall_speed_factor,
                                      inertial_number_at_100kPa=inertial_number(rc.wall_speed_m_s, rc.edge_m))
        self.rec["phase"] = "relax"
        sim.set_gravity((0.0, 0.0, 0.0))
        sim.material = _material(C.mu_rolling)
        self.save(force=True)

    def relax(self, chunk=2000, max_steps=400_000):
        sim = self.sim
        done, unb = 0, float("nan")
        while done < max_steps:
            sim.run(chunk)
            done += chunk
            unb = sim.unbalanced_force_ratio()
            if unb < RELAXED_UNBALANCED:
                break
        self.rec["relax"] = dict(steps=done, unbalanced=float(unb), converged=bool(unb < RELAXED_UNBALANCED))
        self.rec["phase"] = "done"


def prepare(rc: Recipe, threads=1, checkpoint=None, quiet=False):
    """(sim, record) of a recipe: pour, lid compaction, relaxation (module text). checkpoint: a
    file for the exact state (resumed if it holds this recipe)."""
    check(rc)
    t0 = time.perf_counter()
    run = _Run.resume(rc, checkpoint, threads, quiet)
    if run.rec["phase"] == "pour":
        run.pour()
    if run.rec["phase"] in ("lid", "compaction"):
        run.compact()
    if run.rec["phase"] == "relax":
        run.relax()
    rec = dict(run.rec, recipe=dataclasses.asdict(rc), procedure=PROCEDURE, procedure_version=PROCEDURE_VERSION,
               gravity_m_s2=POUR_GRAVITY_M_S2, mu=C.mu, mu_rolling_after=C.mu_rolling,
               wall_young_Pa=C.wall_young_Pa, young_Pa=C.young_Pa, dt_s=float(run.sim.dt_s),
               steps_total=int(run.sim.step_count), wall_time_s=time.perf_counter() - t0)
    return run.sim, rec
