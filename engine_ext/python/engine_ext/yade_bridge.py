"""Bridge between YADE scenes and engine_ext.

engine_ext takes the spheres, the walls and the periodic cell of a YADE scene (`O.bodies`,
`O.cell`), advances them with its own C++ stepper, and writes positions, velocities, spins, the
walls and the cell back, so YADE's viewer, yade.plot, exporters and yade-batch see the live
state, walls moving included. YADE's own engines do not run on the bridged bodies:
`Driver.install` replaces O.engines with one PyRunner that advances engine_ext. YADE's
interactions are not written back (the contact network lives in engine_ext; read it with
sim.contacts() and sim.wall_contacts()).

Walls: a YADE `Wall` body (utils.wall) becomes a plane wall normal to its axis, facing its
`sense` (or, for sense 0, the side the spheres are on); a `Box` body (utils.box, aabbWalls)
becomes a plane wall at its face towards the spheres, normal to its thinnest extent. Their
material gives the wall's E and friction (tan frictionAngle). A periodic YADE cell stays
periodic along the axes no wall faces; a scene that is not periodic gets a box domain around
its bodies, its origin moved to the domain's corner (written back on the way out).

YADE is tension-positive; engine_ext outputs are compression-positive.
"""
from __future__ import annotations

import math

import numpy as np

from . import material as make_material, options as make_options, plane_wall, simulation as make_simulation


class BodyMap(list):
    """The YADE ids of the bridged spheres (a list, in engine order), with the wall bodies (id and
    the offset from the engine wall's point to the body's position) and the origin shift."""

    def __init__(self, sphere_ids, walls=(), origin=(0.0, 0.0, 0.0)):
        super().__init__(sphere_ids)
        self.walls = list(walls)
        self.origin = np.asarray(origin, float)


def _bodies(O, kind):
    import yade
    cls = getattr(yade, kind)
    return [b for b in O.bodies if b is not None and isinstance(b.shape, cls)]


def _vec(v):
    return np.array([v[0], v[1], v[2]], float)


def _gravity(O):
    for e in O.engines:
        if type(e).__name__ == "NewtonIntegrator":
            return tuple(_vec(e.gravity))
    return (0.0, 0.0, 0.0)


def _walls_of(O, centroid):
    """(engine walls, [(body id, offset)]) for the scene's Wall and Box bodies."""
    walls, links = [], []

    def law(b):
        m = b.material
        return dict(young_Pa=float(m.young), mu=math.tan(float(m.frictionAngle)))

    for b in _bodies(O, "Wall"):
        a, pos = int(b.shape.axis), _vec(b.state.pos)
        sense = int(b.shape.sense) or (1 if centroid[a] > pos[a] else -1)
        n = np.zeros(3)
        n[a] = float(sense)
        walls.append(plane_wall(pos, n, **law(b)))
        links.append((b.id, np.zeros(3)))
    for b in _bodies(O, "Box"):
        ext, c = _vec(b.shape.extents), _vec(b.state.pos)
        a = int(np.argmin(ext))
        side = 1.0 if centroid[a] > c[a] else -1.0
        n = np.zeros(3)
        n[a] = side
        point = c + ext[a] * n  # the face towards the spheres
        walls.append(plane_wall(point, n, **law(b)))
        links.append((b.id, c - point))
    return walls, links


def from_yade(O=None, material=None, options=None, steps_per_cycle_N=15.0, dt_s=-1.0):
    """Builds a Simulation from the spheres, walls and cell of a YADE scene.

    Returns (sim, body_map): body_map lists the sphere ids in engine order and knows the wall
    bodies. The material defaults to the first sphere's YADE material: young, density, poisson
    (YADE's ks/kn ratio = r_k), frictionAngle (mu = tan). Gravity, unless the options set it, is
    the NewtonIntegrator's."""
    if O is None:
        from yade import O  # noqa: N811
    spheres = _bodies(O, "Sphere")
    if not spheres:
        raise ValueError("from_yade: the scene has no spheres")
    ids = [b.id for b in spheres]
    x = np.array([_vec(b.state.pos) for b in spheres])
    r = np.array([b.shape.radius for b in spheres])
    walls, links = _walls_of(O, x.mean(axis=0))
    origin = np.zeros(3)
    if O.periodic:
        H = np.array([[O.cell.hSize[i, j] for j in range(3)] for i in range(3)])
        L = np.array([[O.cell.velGrad[i, j] for j in range(3)] for i in range(3)])
        periodic = [True, True, True]
        for w in walls:  # no periodicity across a wall
            periodic[int(np.argmax(np.abs(w.normal)))] = False
    else:  # a box domain around every body, from its corner
        pts = np.vstack([x - r[:, None], x + r[:, None]] + [np.asarray(w.point_m)[None, :] for w in walls])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.25 * (hi - lo) + 4 * r.max()
        origin, H, L, periodic = lo - pad, np.diag(hi - lo + 2 * pad), np.zeros((3, 3)), [False] * 3
        for w in walls:
            w.point_m = list(np.asarray(w.point_m) - origin)
    if material is None:
        m = spheres[0].material
        material = make_material(density_kg_m3=m.density, young_Pa=m.young, stiffness_ratio=m.poisson,
                                 mu=math.tan(m.frictionAngle), restitution=0.3, mu_rolling=0.0)
    if options is None:
        options = make_options(gravity_m_per_s2=_gravity(O))
    sim = make_simulation(x - origin, r, H, material=material, options=options, walls=walls,
                          periodic=periodic, steps_per_cycle_N=steps_per_cycle_N, dt_s=dt_s)
    sim.velocities_m_per_s = np.array([_vec(b.state.vel) for b in spheres]) - sim.positions_m @ L.T
    sim.spins_rad_per_s = np.array([_vec(b.state.angVel) for b in spheres])
    return sim, BodyMap(ids, links, origin)


def to_yade(sim, O=None, ids=None):
    """Writes positions, total velocities (v' + L x), spins, the walls and the cell into the scene."""
    if O is None:
        from yade import O  # noqa: N811
    from yade import Matrix3, Vector3
    x, v, w = sim.positions_m, sim.velocities_m_per_s, sim.spins_rad_per_s
    L = sim.velocity_gradient_per_s
    v_total = v + x @ L.T
    origin = getattr(ids, "origin", np.zeros(3))
    ids = ids if ids is not None else range(len(x))
    for k, bid in enumerate(ids):
        s = O.bodies[bid].state
        s.pos = Vector3(*(x[k] + origin))
        s.vel = Vector3(*v_total[k])
        s.angVel = Vector3(*w[k])
    walls = sim.walls() if getattr(ids, "walls", None) else []
    H = sim.cell_H_m
    for (bid, offset), wall in zip(getattr(ids, "walls", []), walls):
        s = O.bodies[bid].state
        if wall["shape"] == "cell_face":  # a face of the cell: through the origin or the end of its cell vector
            point = np.zeros(3) if int(wall["side"]) == 0 else H[:, int(wall["axis"])]
        else:
            point = np.asarray(wall["point_m"])
            s.vel = Vector3(*np.asarray(wall["velocity_m_per_s"]))
        s.pos = Vector3(*(point + origin + offset))
    if O.periodic:
        O.cell.hSize = Matrix3(*sim.cell_H_m.ravel())


class Driver:
    """Makes O.run() advance engine_ext: each YADE iteration runs `substeps` engine steps and
    writes the state back. O.dt is set to substeps * sim.dt_s, so O.time is physical time."""

    def __init__(self, sim, ids=None, substeps=100, on_output=None):
        if substeps < 1:
            raise ValueError(f"substeps = {substeps}: allowed range [1, inf)")
        self.sim, self.ids, self.substeps, self.on_output = sim, ids, int(substeps), on_output
        self.stop_reason = None

    def install(self, O=None):
        import builtins
        if O is None:
            from yade import O  # noqa: N811
        from yade import PyRunner
        builtins._engine_ext_driver = self  # PyRunner commands run in __main__'s namespace
        O.engines = [PyRunner(command="_engine_ext_driver.advance()", iterPeriod=1, initRun=True)]
        O.dt = self.substeps * self.sim.dt_s
        self._O = O
        return self

    def advance(self):
        _, stop = self.sim.run(self.substeps)
        to_yade(self.sim, self._O, self.ids)
        if self.on_output is not None:
            self.on_output(self.sim)
        if stop not in ("steps_done", "none"):
            self.stop_reason = stop
            self._O.pause()
