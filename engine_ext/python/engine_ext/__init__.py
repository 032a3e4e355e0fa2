"""engine_ext: the thesis contact law on periodic cells and between walls, in C++ (Eigen, OpenMP, Voro++).

Runs from plain /usr/bin/python3 and inside YADE's interpreter. The C++ core does the
physics (contact law, cell kinematics, neighbour search, integration, controllers,
measures); this package only builds objects from keywords and bridges to YADE
(engine_ext.yade_bridge). Outputs are SI and compression-positive.
"""
import os
import warnings

from ._core import (  # noqa: F401
    InputError, InstabilityError, Material, Options, Simulation, StrainComponent, Wall, WallShape,
    StrainPath, StressServo, carry_into_frame, damping_ratio_from_restitution,
    equivalent_strain_increment, matrix_exponential, min_stable_steps_per_cycle, restitution_from_damping_ratio,
    rolling_moment, tangential_force,
)

__version__ = "0.1.0"

_MATERIAL_KEYS = ("density_kg_m3", "young_Pa", "restitution", "stiffness_ratio", "mu_static",
                  "mu_dynamic", "mu_rolling", "damping_ratio_override")
_OPTION_KEYS = ("rolling", "twisting", "energy", "gravity_m_per_s2", "local_damping",
                "skin_fraction", "max_overlap_ratio", "threads", "refuse_unstable_damping", "reorder",
                "kernel_isa")


def _fill(obj, keys, kwargs, what):
    for k, v in kwargs.items():
        if k not in keys:
            raise ValueError(f"{what}: unknown parameter {k!r}; allowed: {', '.join(keys)}")
        setattr(obj, k, v)
    return obj


def material(**kwargs) -> Material:
    """Material(density_kg_m3, young_Pa, restitution, stiffness_ratio, mu_static, mu_dynamic, mu_rolling).

    mu=... sets both mu_static and mu_dynamic."""
    if "mu" in kwargs:
        mu = kwargs.pop("mu")
        kwargs.setdefault("mu_static", mu)
        kwargs.setdefault("mu_dynamic", mu)
    m = _fill(Material(), _MATERIAL_KEYS, kwargs, "material")
    m.validate()
    return m


_WARNED_THREADS = set()


def options(**kwargs) -> Options:
    """Options(...) from keywords. More threads than this machine's cores are accepted, with one
    warning per count: the results are the same bit for bit, only slower (docs/performance.md)."""
    o = _fill(Options(), _OPTION_KEYS, kwargs, "options")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if o.threads > cores and o.threads not in _WARNED_THREADS:
        _WARNED_THREADS.add(o.threads)
        warnings.warn(f"options: threads = {o.threads} exceeds the {cores} cores this process may use; accepted "
                      "(the motion is the same bit for bit), but the threads will share cores and run slower",
                      stacklevel=2)
    return o


def _wall_law(w, young_Pa, mu, mu_rolling, no_slip, no_roll, area_m2):
    w.young_Pa, w.mu, w.mu_rolling = float(young_Pa), float(mu), float(mu_rolling)
    w.no_slip, w.no_roll, w.area_m2 = bool(no_slip), bool(no_roll), float(area_m2)
    w.validate()
    return w


def plane_wall(point_m, normal, young_Pa=1e9, mu=0.0, mu_rolling=0.0, no_slip=False, no_roll=False,
               velocity_m_per_s=(0.0, 0.0, 0.0), area_m2=-1.0) -> Wall:
    """A plane through point_m; `normal` (made unit) points into the particle side. area_m2 <= 0:
    the area of its section of a cell periodic along two axes (for its stress)."""
    import numpy as np
    n = np.asarray(normal, float)
    w = Wall()
    w.shape, w.point_m, w.normal = WallShape.plane, list(map(float, point_m)), list(n / np.linalg.norm(n))
    w.velocity_m_per_s = list(map(float, velocity_m_per_s))
    return _wall_law(w, young_Pa, mu, mu_rolling, no_slip, no_roll, area_m2)


def wall(position_m, normal_sign, young_Pa=1e9, velocity_m_per_s=(0.0, 0.0, 0.0), no_slip=False,
         mu=0.0, mu_rolling=0.0) -> Wall:
    """A horizontal plane wall at z = position_m: normal_sign +1 is a bottom wall (normal +z), -1 a
    top wall. no_slip: particles neither slide nor roll on it."""
    if int(normal_sign) not in (1, -1):
        raise ValueError(f"normal_sign = {normal_sign!r} is out of range: +1 (bottom) or -1 (top)")
    return plane_wall((0.0, 0.0, float(position_m)), (0.0, 0.0, float(normal_sign)), young_Pa=young_Pa, mu=mu,
                      mu_rolling=mu_rolling, no_slip=no_slip, no_roll=no_slip, velocity_m_per_s=velocity_m_per_s)


def cell_face_wall(axis, side, young_Pa=1e9, mu=0.0, mu_rolling=0.0, no_slip=False, no_roll=False) -> Wall:
    """The face s_axis = side (0 or 1) of the cell, along a non-periodic axis: it moves and turns with
    the cell (strain paths, servos, velocity gradients deform the box; the particles follow the walls)."""
    w = Wall()
    w.shape, w.axis, w.side = WallShape.cell_face, int(axis), int(side)
    return _wall_law(w, young_Pa, mu, mu_rolling, no_slip, no_roll, -1.0)


def box_walls(young_Pa=1e9, mu=0.0, mu_rolling=0.0, axes=(0, 1, 2)) -> list:
    """The six faces of a non-periodic cell as walls (frictionless by default): the thesis's box."""
    return [cell_face_wall(a, s, young_Pa=young_Pa, mu=mu, mu_rolling=mu_rolling) for a in axes for s in (0, 1)]


def cylinder_wall(base_point_m, axis, radius_m, length_m=float("inf"), young_Pa=1e9, mu=0.0, mu_rolling=0.0,
                  no_slip=False, no_roll=False, velocity_m_per_s=(0.0, 0.0, 0.0)) -> Wall:
    """The inner surface of a cylinder: base_point_m is the centre of its lower rim, `axis` points
    from it to the upper rim; particles inside it and within its length touch it."""
    import numpy as np
    a = np.asarray(axis, float)
    w = Wall()
    w.shape, w.point_m, w.normal = WallShape.cylinder, list(map(float, base_point_m)), list(a / np.linalg.norm(a))
    w.radius_m, w.length_m = float(radius_m), float(length_m)
    w.velocity_m_per_s = list(map(float, velocity_m_per_s))
    return _wall_law(w, young_Pa, mu, mu_rolling, no_slip, no_roll, -1.0)


def simulation(positions_m, radii_m, cell_H_m, material=None, options=None, walls=(),
               periodic=(True, True, True), steps_per_cycle_N=15.0, dt_s=-1.0) -> Simulation:
    """Builds a Simulation; dt from thesis Eq. 3.23 with N = steps_per_cycle_N unless dt_s > 0."""
    import numpy as np
    return Simulation(np.asarray(positions_m, float), [float(r) for r in np.asarray(radii_m).ravel()],
                      np.asarray(cell_H_m, float), tuple(bool(p) for p in periodic),
                      material if material is not None else Material(),
                      options if options is not None else Options(), list(walls),
                      float(steps_per_cycle_N), float(dt_s))


def strain_path(frequency_hz=5.0, ramp_cycles=10.0, pure_shear=0.0, gxy=0.0, gyz=0.0, gzx=0.0,
                phases_rad=None, start_time_s=-1.0, liquefaction_p_Pa=-1.0, max_cycles=float("inf"),
                max_time_s=float("inf"), linear=(), max_abs_shear=float("inf")) -> StrainPath:
    """A prescribed strain path (see StrainPath). Amplitudes are fractions (0.01 = 1 %);
    components named in `linear` grow at that rate (1/s) instead of oscillating.
    Each sine component is A ramp(t) sin(2 pi f (t - t0) + phase); start_time_s < 0 means
    the path starts when it is set on a Simulation."""
    phases_rad = phases_rad or {}
    p = StrainPath()
    for name, amp in (("pure_shear", pure_shear), ("gxy", gxy), ("gyz", gyz), ("gzx", gzx)):
        setattr(p, name, StrainComponent(float(amp), float(phases_rad.get(name, 0.0)), name in linear))
    p.frequency_hz, p.ramp_cycles, p.start_time_s = frequency_hz, ramp_cycles, start_time_s
    p.liquefaction_p_Pa, p.max_cycles, p.max_time_s = liquefaction_p_Pa, max_cycles, max_time_s
    p.max_abs_shear = max_abs_shear
    p.validate()
    return p


def stress_servo(target_Pa, axes=(False, False, True), on_mean_stress=False, max_strain_rate_per_s=1.0,
                 relaxation_steps=2000.0, stress_tolerance=1e-3, unbalanced_tolerance=0.01, hold_steps=200) -> StressServo:
    s = StressServo()
    s.servo_axes, s.on_mean_stress, s.target_Pa = tuple(axes), on_mean_stress, target_Pa
    s.max_strain_rate_per_s, s.relaxation_steps = max_strain_rate_per_s, relaxation_steps
    s.stress_tolerance, s.unbalanced_tolerance, s.hold_steps = stress_tolerance, unbalanced_tolerance, hold_steps
    s.validate()
    return s
