"""YADE reference runs of the thesis contact law (CohFrictMat), run INSIDE yade.

    yade -n -j1 -x studies/interop/yade_reference.py --mode bench    --packing P.npz --params '{...}' --out R.json
    yade -n -j1 -x studies/interop/yade_reference.py --mode dump1    --packing P.npz --params '{...}' --out C.npz
    yade -n -j1 -x studies/interop/yade_reference.py --mode makepack --params '{"n": 2000}' --out P.npz

(--params takes a JSON string or the path of a JSON file.) Plain-python callers use
studies/interop/yade_runner.py, which launches these in a subprocess. See docs/yade_reference.md.

Modes
-----
bench     periodic packing from the npz; constant-volume cyclic simple shear
          gamma_xy(t) = gamma0 * A(t) * sin(2 pi f t) (L[1,0] = d gamma/dt, whole-matrix
          assignment to O.cell.velGrad in a PyRunner just before NewtonIntegrator);
          times only O.run(n_steps, True) after `warmup` untimed steps; writes JSON.
dump1     exactly one step from the given positions/velocities (velGrad = 0) and an npz of
          every real interaction (forces, moment on id1, contact point, cellDist, ...).
makepack  a dense periodic test packing made in YADE itself (makeCloud + isotropic
          strain-rate servo to p_target), written in the packing npz format.

Law and mapping (verified by tests/test_yade_reference.py, see docs/yade_reference.md)
-----------------------------------------------------------------------------------
CohFrictMat(young=E, poisson=r_k, frictionAngle=atan(mu), alphaKr=0.25, etaRoll=mu_r/2,
isCohesive=False, normalCohesion=shearCohesion=0, momentRotationLaw=True) with
Ig2_Sphere_Sphere_ScGeom6D, Ip2_CohFrictMat_CohFrictMat_CohFrictPhys and
Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True, useIncrementalForm=True):
  kn = 2 E1R1 E2R2/(E1R1+E2R2)          = E R     = thesis (E d)/2  (equal spheres, exact)
  ks = r_k kn                           (equal r_k)
  kr = R1 R2 ks alphaKr = ks R^2/4      = R_r^2 k_t with R_r = R/2 (equal spheres)
  rolling cap = min(etaRoll R1, etaRoll R2)|Fn| = (mu_r/2) R |Fn| = mu_r R_r |Fn|
  twist: 'split' (default) alphaKtw = 0.25, etaTwist = mu_r/2: the twisting part of w_rel has
  the same stiffness as rolling, but it is capped separately (YADE caps |M_bend| and |M_twist|
  each, the thesis caps |M_bend + M_twist|); 'none' alphaKtw = 0 (the spec's option that drops
  the twisting part; exact match to that option).
No dashpot exists in this law; NewtonIntegrator(damping=0 by default, gravity 0).

Output stresses are COMPRESSION-POSITIVE: sigma = -utils.getStress() (YADE is tension-positive).
"""
import argparse
import json
import math
import os
import resource
import sys
import time

import numpy as np

from studies.core.yade_host import in_yade

STRESS_CONVENTION = "compression-positive (sigma = -utils.getStress(); YADE is tension-positive)"

DEFAULTS = {
    # material / law
    "young": 1.0e9,        # Pa; kn = E*R for equal spheres
    "poisson": 1.0,        # = r_k = ks/kn (NOT Poisson's ratio)
    "density": 2650.0,     # kg/m^3
    "mu": 0.5,             # Coulomb friction coefficient, frictionAngle = atan(mu)
    "mu_r": 0.3,           # rolling friction coefficient, etaRoll = mu_r/2
    "twist": "split",      # 'split' | 'none'
    "avoid_ratcheting": False,  # Ig2_Sphere_Sphere_ScGeom6D.avoidGranularRatcheting (YADE default
                                # True); False = thesis Delta s_t with contact-point lever arms
    # time integration
    "dt": None,            # s; None (or <= 0) -> thesis Eq. 3.23 with dt_N
    "dt_N": 15,            # N of Eq. 3.23, dt = pi/(2N) sqrt(m*/kn)_min
    "damping": 0.0,        # NewtonIntegrator local damping
    "n_steps": 2000,       # timed steps
    "warmup": 20,          # untimed steps before the timed loop
    # loading: gamma_xy(t) = gamma0 * min(1, f t / ramp_cycles) * sin(2 pi f t)
    "gamma0": 0.01,
    "freq": 2.0,           # Hz
    "ramp_cycles": 0,      # 0: no ramp
    "flip": False,         # O.cell.flipFlippable
    "affine_spin": True,        # trace switches (yade_switches.py; defaults YADE's own). False: no affine spin
    "rolling_radius": "radii",  # 'levers': engine_ext's R_r from the lever arms in kr, ktw, caps
}

MAKEPACK_DEFAULTS = {
    "n": 2000,
    "diameter": 1.8e-3,
    "young": 1.0e9,
    "poisson": 1.0,
    "density": 2650.0,       # written density; the compaction itself is mass-scaled
    "mass_scale": 100.0,     # density multiplier during compaction (quasi-static, faster)
    "mu_compaction": 0.1,    # friction during compaction (lower -> denser)
    "p_target": 1.0e5,       # Pa, compression-positive mean stress
    "rel_tol": 0.01,         # |p/p_target - 1| to stop
    "unbalanced": 0.01,      # utils.unbalancedForce() to stop
    "phi0": 0.2,             # solid fraction of the initial cloud
    "seed": 1,
    "max_iter": 60000,
    "strain_per_step": 1e-4, # max |L_ii| dt of the compaction servo
}



# ----------------------------------------------------------------------------------------
# pure-python helpers (no yade needed)
# ----------------------------------------------------------------------------------------
def merged(params, defaults=DEFAULTS):
    p = dict(defaults)
    for k, v in (params or {}).items():
        if k not in defaults and not k.startswith("_") and k not in EXTRA_KEYS:
            raise KeyError("unknown parameter %r (known: %s)" % (k, sorted(defaults)))
        p[k] = v
    return p


EXTRA_KEYS = {"output_every", "output_interval_s", "n_cycles", "n_steps_cycle"}


def cohfrict_material_kwargs(p):
    """The YADE CohFrictMat arguments that give the thesis law for equal spheres."""
    twist = p.get("twist", "split")
    if twist not in ("split", "none"):
        raise ValueError("twist must be 'split' or 'none'")
    return dict(
        young=float(p["young"]), poisson=float(p["poisson"]), density=float(p["density"]),
        frictionAngle=math.atan(float(p["mu"])),
        isCohesive=False, normalCohesion=0.0, shearCohesion=0.0, momentRotationLaw=True,
        alphaKr=0.25, etaRoll=float(p["mu_r"]) / 2.0,
        alphaKtw=0.25 if twist == "split" else 0.0,
        etaTwist=float(p["mu_r"]) / 2.0 if twist == "split" else -1.0,
    )


def thesis_dt(radii, density, young, N):
    """Eq. 3.23: dt = pi/(2N) sqrt(min m*/kn); the minimum is the smallest-smallest pair:
    m* = m_min/2, kn = E R_min (any other pair has a larger m*/kn)."""
    rmin = float(np.min(radii))
    m = density * 4.0 / 3.0 * math.pi * rmin ** 3
    return math.pi / (2.0 * N) * math.sqrt((m / 2.0) / (young * rmin))


def gamma_of_t(t, gamma0, freq, ramp_cycles=0):
    a = gamma0
    if ramp_cycles and ramp_cycles > 0:
        a = gamma0 * min(1.0, freq * t / ramp_cycles)
    return a * math.sin(2.0 * math.pi * freq * t)


def load_packing(path):
    with np.load(path, allow_pickle=False) as z:
        pk = {"positions_m": np.array(z["positions_m"], dtype=float).reshape(-1, 3),
              "radii_m": np.array(z["radii_m"], dtype=float).reshape(-1),
              "cell_H_m": np.array(z["cell_H_m"], dtype=float).reshape(3, 3)}
        for k in ("velocities_m_per_s", "spins_rad_per_s"):
            if k in z.files:
                pk[k] = np.array(z[k], dtype=float).reshape(-1, 3)
    n = len(pk["radii_m"])
    if pk["positions_m"].shape != (n, 3):
        raise ValueError("positions_m and radii_m disagree")
    return pk


def parse_params(s):
    if s is None or s == "":
        return {}
    if os.path.isfile(s):
        with open(s) as fh:
            return json.load(fh)
    return json.loads(s)


def write_json(path, obj):
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
    os.replace(tmp, path)


# ----------------------------------------------------------------------------------------
# inside yade
# ----------------------------------------------------------------------------------------
def _y():
    """(yade module, namespace with the classes and Matrix3/Vector3, yade.utils)."""
    import yade
    from yade import utils
    return yade, yade, utils


def yade_threads():
    yade, _, _ = _y()
    try:
        return int(yade.runtime.opts.threads)
    except Exception:
        return int(os.environ.get("OMP_NUM_THREADS", "1"))


def remove_own_tmpdir():
    """YADE makes /tmp/yade-XXXXXX at start-up (regardless of TMPDIR) and leaves it behind;
    remove this process's own one if it is empty."""
    try:
        import yade
        d = os.path.dirname(yade.Omega().tmpFilename())
        if os.path.basename(d).startswith("yade-") and not os.listdir(d):
            os.rmdir(d)
    except Exception:
        pass


def yade_version():
    try:
        import yade.config
        return str(yade.config.version)
    except Exception:
        return "unknown"


def build_scene(pk, p):
    """Periodic CohFrictMat scene from a packing dict. Engines:
    ForceResetter, InsertionSortCollider, InteractionLoop, PyRunner 'shear' (label, may be
    inactive), NewtonIntegrator 'newton'. Returns (O, material id, dt)."""
    yade, w, utils = _y()
    O = yade.Omega()
    O.reset()
    O.periodic = True
    H = pk["cell_H_m"]
    O.cell.hSize = w.Matrix3(*[float(H[i, j]) for i in range(3) for j in range(3)])
    O.cell.trsf = w.Matrix3.Identity
    O.cell.velGrad = w.Matrix3.Zero
    O.cell.flipFlippable = bool(p.get("flip", False))
    mat = O.materials.append(w.CohFrictMat(**cohfrict_material_kwargs(p)))
    pos, rad = pk["positions_m"], pk["radii_m"]
    vel = pk.get("velocities_m_per_s")
    spin = pk.get("spins_rad_per_s")
    bodies = []
    for i in range(len(rad)):
        b = utils.sphere(tuple(float(x) for x in pos[i]), float(rad[i]), material=mat)
        bodies.append(b)
    O.bodies.append(bodies)
    for i, b in enumerate(O.bodies):
        if vel is not None:
            b.state.vel = w.Vector3(*[float(x) for x in vel[i]])
        if spin is not None:
            b.state.angVel = w.Vector3(*[float(x) for x in spin[i]])
    levers = p.get("rolling_radius", "radii")
    if levers not in ("radii", "levers"):
        raise ValueError(f"rolling_radius = {levers!r}: allowed 'radii' or 'levers'")
    O.engines = [
        w.ForceResetter(),
        w.InsertionSortCollider([w.Bo1_Sphere_Aabb()]),
    ] + ([w.PyRunner(command="import builtins; builtins._yade_ref_levers()", iterPeriod=1, initRun=True,
                     label="levers")] if levers == "levers" else []) + [
        w.InteractionLoop(
            [w.Ig2_Sphere_Sphere_ScGeom6D(avoidGranularRatcheting=bool(p.get("avoid_ratcheting", False)))],
            [w.Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
            [w.Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True,
                                                          useIncrementalForm=True)]),
        w.PyRunner(command="pass", iterPeriod=1, initRun=True, label="shear", dead=True),
        w.NewtonIntegrator(damping=float(p.get("damping", 0.0)), gravity=(0, 0, 0),
                           label="newton"),
    ]
    if levers == "levers":  # the PyRunner above calls it by this name
        from studies.interop.yade_switches import install_lever_radius
        install_lever_radius(float(p["mu_r"]), p.get("twist", "split") == "split")
    dt = p.get("dt")
    if dt is None or float(dt) <= 0:  # None or a non-positive value: thesis Eq. 3.23
        dt = thesis_dt(rad, float(p["density"]), float(p["young"]), float(p["dt_N"]))
    O.dt = float(dt)
    return O, mat, float(dt)


class CyclicShear:
    """gamma_xy(t) program. Called every step (PyRunner before NewtonIntegrator) at iteration
    n with O.time = t_n; sets the WHOLE velGrad to L[1,0] = (gamma(t_{n+1}) - gamma(t_n))/dt.
    YADE moves the particles with L_n in step n and the cell (forward Euler
    H += dt L H) at the start of step n+1, so during the force computation of step n the cell
    tilt is exactly gamma(t_n) (the difference quotient telescopes for this strictly lower-
    triangular L, which also makes det(I + dt L) = 1 exactly: constant volume up to round-off).
    Optional `recorder(n)` is called before the velGrad update (positions x_n, forces of step n).
    """

    def __init__(self, p, recorder=None, record_every=0):
        self.g0 = float(p["gamma0"])
        self.f = float(p["freq"])
        self.ramp = float(p.get("ramp_cycles", 0) or 0)
        self.recorder = recorder
        self.record_every = int(record_every)
        # build_scene starts from velGrad = 0 (NewtonIntegrator's prevVelGrad too)
        self.affine_spin, self.L10_prev = bool(p.get("affine_spin", True)), 0.0

    def __call__(self):
        yade, w, utils = _y()
        O = yade.Omega()
        n = O.iter
        dt = O.dt
        if self.recorder is not None and self.record_every > 0 and n % self.record_every == 0:
            self.recorder(n)
        t0 = n * dt
        dg = gamma_of_t(t0 + dt, self.g0, self.f, self.ramp) - gamma_of_t(t0, self.g0, self.f, self.ramp)
        O.cell.velGrad = w.Matrix3(0, 0, 0, dg / dt, 0, 0, 0, 0, 0)
        if not self.affine_spin:
            from studies.interop.yade_switches import remove_affine_spin
            remove_affine_spin(dg / dt - self.L10_prev)
        self.L10_prev = dg / dt


def install_shear(prog):
    """Attach a CyclicShear (or any callable) to the 'shear' PyRunner."""
    import builtins
    builtins._yade_ref_shear = prog
    yade, w, utils = _y()
    O = yade.Omega()
    for e in O.engines:
        if getattr(e, "label", "") == "shear":
            e.command = "import builtins; builtins._yade_ref_shear()"
            e.dead = False
            return e
    raise RuntimeError("no 'shear' PyRunner in O.engines")


def stress_cp():
    """Love-Weber stress over the cell volume, compression-positive, as a 3x3 numpy array.
    utils.getStress() = sum (force on id2) (x1 - x2 - H k)^T / V, force index first."""
    yade, w, utils = _y()
    s = utils.getStress()
    return -np.array([[s[i, j] for j in range(3)] for i in range(3)], dtype=float)


def count_contacts():
    """(number of real interactions, number with overlap > 0 and |Fn| > 0)."""
    yade, w, utils = _y()
    O = yade.Omega()
    n_real = 0
    n_contact = 0
    for i in O.interactions:
        if not i.isReal:
            continue
        n_real += 1
        if i.geom.penetrationDepth > 0 and i.phys.normalForce.norm() > 0:
            n_contact += 1
    return n_real, n_contact


def cell_H():
    yade, w, utils = _y()
    O = yade.Omega()
    h = O.cell.hSize
    return np.array([[h[i, j] for j in range(3)] for i in range(3)], dtype=float)


def run_bench(pk, p):
    yade, w, utils = _y()
    O, mat, dt = build_scene(pk, p)
    prog = CyclicShear(p)
    install_shear(prog)
    H0 = cell_H()
    V0 = float(np.linalg.det(H0))
    n = len(pk["radii_m"])
    warm = int(p["warmup"])
    nst = int(p["n_steps"])
    t_w0 = time.perf_counter()
    if warm > 0:
        O.run(warm, True)
    t_w1 = time.perf_counter()
    t0 = time.perf_counter()
    O.run(nst, True)
    wall = time.perf_counter() - t0
    H1 = cell_H()
    V1 = float(np.linalg.det(H1))
    n_real, n_contact = count_contacts()
    sig = stress_cp()
    tr = O.cell.trsf
    t_end = O.time
    res = {
        "mode": "bench",
        "n_particles": n,
        "n_steps": nst,
        "warmup_steps": warm,
        "warmup_wall_s": t_w1 - t_w0,
        "threads": yade_threads(),
        "omp_num_threads_env": os.environ.get("OMP_NUM_THREADS"),
        "wall_s": wall,
        "particle_steps_per_s": n * nst / wall if wall > 0 else float("nan"),
        "steps_per_s": nst / wall if wall > 0 else float("nan"),
        "dt_s": dt,
        "time_end_s": t_end,
        "stress_convention": STRESS_CONVENTION,
        "stress_final_Pa": sig.tolist(),
        "p_final_Pa": float(np.trace(sig) / 3.0),
        "n_interactions_real": n_real,
        "n_contacts": n_contact,
        "Z": 2.0 * n_contact / n,
        "volume_initial_m3": V0,
        "volume_final_m3": V1,
        "volume_rel_change": V1 / V0 - 1.0,
        "gamma_xy_cell_final": float(tr[1, 0]),
        # cell tilt lags the particles by one step after O.run returns (see CyclicShear)
        "gamma_xy_target_cell": gamma_of_t(t_end - dt, prog.g0, prog.f, prog.ramp),
        "gamma_xy_target_particles": gamma_of_t(t_end, prog.g0, prog.f, prog.ramp),
        "cell_H_final_m": H1.tolist(),
        "peak_rss_kB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
        "yade_version": yade_version(),
        "params": {k: p[k] for k in p},
        "material": cohfrict_material_kwargs(p),
    }
    return res


def dump_interactions():
    """Arrays of every real interaction, state as left by the last step (see docs):
    id1, id2, cellDist (k: image shift H k added to id2), normal (from id1 to id2),
    penetrationDepth, contact point, Fn_N and Fs_N = phys.normalForce / phys.shearForce (force
    ON id2; id1 gets -(Fn+Fs)), moment_on_id1_Nm = -(moment_bending + moment_twist) (the
    rolling/twisting couple only; id2 gets +), kn, ks, kr, ktw."""
    yade, w, utils = _y()
    O = yade.Omega()
    rows = [i for i in O.interactions if i.isReal]
    rows.sort(key=lambda i: (i.id1, i.id2))
    m = len(rows)

    def v3(v):
        return [float(v[0]), float(v[1]), float(v[2])]

    out = {
        "id1": np.array([i.id1 for i in rows], dtype=np.int64),
        "id2": np.array([i.id2 for i in rows], dtype=np.int64),
        "cellDist": np.array([[int(i.cellDist[k]) for k in range(3)] for i in rows], dtype=np.int64).reshape(m, 3),
        "normal": np.array([v3(i.geom.normal) for i in rows]).reshape(m, 3),
        "penetrationDepth_m": np.array([float(i.geom.penetrationDepth) for i in rows]),
        "contact_point_m": np.array([v3(i.geom.contactPoint) for i in rows]).reshape(m, 3),
        "Fn_N": np.array([v3(i.phys.normalForce) for i in rows]).reshape(m, 3),
        "Fs_N": np.array([v3(i.phys.shearForce) for i in rows]).reshape(m, 3),
        "moment_on_id1_Nm": np.array([v3(-(i.phys.moment_bending + i.phys.moment_twist)) for i in rows]).reshape(m, 3),
        "moment_bending_Nm": np.array([v3(i.phys.moment_bending) for i in rows]).reshape(m, 3),
        "moment_twist_Nm": np.array([v3(i.phys.moment_twist) for i in rows]).reshape(m, 3),
        "kn_N_per_m": np.array([float(i.phys.kn) for i in rows]),
        "ks_N_per_m": np.array([float(i.phys.ks) for i in rows]),
        "kr_Nm_per_rad": np.array([float(i.phys.kr) for i in rows]),
        "ktw_Nm_per_rad": np.array([float(i.phys.ktw) for i in rows]),
    }
    return out


def body_arrays():
    yade, w, utils = _y()
    O = yade.Omega()
    bs = list(O.bodies)

    def a(f):
        return np.array([[float(x) for x in f(b)] for b in bs]).reshape(len(bs), 3)
    return {
        "pos_after_m": a(lambda b: b.state.pos),
        "vel_after_m_per_s": a(lambda b: b.state.vel),
        "angvel_after_rad_per_s": a(lambda b: b.state.angVel),
        "force_N": a(lambda b: O.forces.f(b.id)),
        "torque_Nm": a(lambda b: O.forces.t(b.id)),
    }


def run_dump1(pk, p, out_npz):
    """One step from the packing's positions/velocities/spins with velGrad = 0."""
    yade, w, utils = _y()
    O, mat, dt = build_scene(pk, p)
    O.run(1, True)
    d = dump_interactions()
    d.update(body_arrays())
    d["dt_s"] = np.array(dt)
    d["iter"] = np.array(O.iter)
    d["n_particles"] = np.array(len(pk["radii_m"]))
    d["header"] = np.array(
        "YADE %s one-step dump (studies/interop/yade_reference.py --mode dump1). Forces Fn_N/Fs_N act on id2 "
        "(id1 gets -(Fn+Fs)); normal points id1->id2; branch = x2 + H cellDist - x1; "
        "contact point = x1 + (R1 - un/2) n; moment_on_id1 = -(M_bend + M_twist). "
        "Forces are those of step 0 (positions and velocities as given); pos/vel_after are "
        "after the step. force_N/torque_Nm are the per-body totals of step 0. Stress "
        "convention where any appears: compression-positive." % yade_version())
    np.savez(out_npz, **d)
    return {"mode": "dump1", "n_interactions": int(len(d["id1"])), "out": out_npz, "dt_s": dt}


def run_makepack(p, out_npz):
    """Dense periodic packing: makeCloud at solid fraction phi0, then an isotropic strain-rate
    servo on O.cell.velGrad (|L_ii| dt <= strain_per_step, proportional to 1 - p/p_target)
    with NewtonIntegrator damping 0.4 and low friction, mass-scaled, until |p/p_t - 1| < rel_tol
    and unbalanced force < tol."""
    yade, w, utils = _y()
    from yade import pack
    O = yade.Omega()
    O.reset()
    n = int(p["n"])
    R = float(p["diameter"]) / 2.0
    Vs = n * 4.0 / 3.0 * math.pi * R ** 3
    Lc = (Vs / float(p["phi0"])) ** (1.0 / 3.0)
    O.periodic = True
    sp = pack.SpherePack()
    sp.makeCloud((0, 0, 0), (Lc, Lc, Lc), rMean=R, rRelFuzz=0, num=n, periodic=True, seed=int(p["seed"]))
    if len(sp) != n:
        raise RuntimeError("makeCloud placed %d of %d spheres; lower phi0" % (len(sp), n))
    mat = O.materials.append(w.CohFrictMat(
        young=float(p["young"]), poisson=float(p["poisson"]),
        density=float(p["density"]) * float(p["mass_scale"]),
        frictionAngle=math.atan(float(p["mu_compaction"])), isCohesive=False,
        normalCohesion=0.0, shearCohesion=0.0, momentRotationLaw=False))
    sp.toSimulation(material=mat)
    pt = float(p["p_target"])
    st = {"done": False, "p": 0.0, "unb": 1.0}
    eps = float(p["strain_per_step"])

    def ctrl():
        s = utils.getStress()
        pp = -(s[0, 0] + s[1, 1] + s[2, 2]) / 3.0
        e = 1.0 - pp / pt
        r = eps if pp < 0.05 * pt else eps * max(-1.0, min(1.0, 2.0 * e))
        if abs(e) < float(p["rel_tol"]) and O.iter > 100:
            u = utils.unbalancedForce()
            st["unb"] = u
            if u < float(p["unbalanced"]):
                st["done"] = True
                O.pause()
        st["p"] = pp
        rate = r / O.dt
        O.cell.velGrad = w.Matrix3(-rate, 0, 0, 0, -rate, 0, 0, 0, -rate)

    import builtins
    builtins._yade_ref_ctrl = ctrl
    O.engines = [
        w.ForceResetter(),
        w.InsertionSortCollider([w.Bo1_Sphere_Aabb()]),
        w.InteractionLoop([w.Ig2_Sphere_Sphere_ScGeom6D()], [w.Ip2_CohFrictMat_CohFrictMat_CohFrictPhys()],
                          [w.Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True,
                                                                        useIncrementalForm=True)]),
        w.PyRunner(command="import builtins; builtins._yade_ref_ctrl()", iterPeriod=1, initRun=True),
        w.NewtonIntegrator(damping=0.4, gravity=(0, 0, 0)),
    ]
    O.dt = 0.5 * utils.PWaveTimeStep()
    t0 = time.perf_counter()
    while not st["done"] and O.iter < int(p["max_iter"]):
        O.run(500, True)
    wall = time.perf_counter() - t0
    if not st["done"]:
        raise RuntimeError("makepack did not converge in %d steps (p=%g Pa, unbalanced=%g)"
                           % (O.iter, st["p"], st["unb"]))
    L = O.cell.velGrad
    H = cell_H()
    pos = []
    vel = []
    spin = []
    for b in O.bodies:
        x = b.state.pos
        pos.append([float(c) for c in O.cell.wrap(x)])
        va = L * x  # affine part of YADE's total velocity
        vel.append([float(b.state.vel[k] - va[k]) for k in range(3)])
        spin.append([float(c) for c in b.state.angVel])
    O.cell.velGrad = w.Matrix3.Zero
    sig = stress_cp()
    nr, nc = count_contacts()
    radii = np.full(n, R)
    out = {
        "positions_m": np.array(pos), "radii_m": radii, "cell_H_m": H,
        "velocities_m_per_s": np.array(vel), "spins_rad_per_s": np.array(spin),
        "stress_Pa": sig, "p_Pa": np.array(np.trace(sig) / 3.0),
        "solid_fraction": np.array(Vs / abs(np.linalg.det(H))),
        "n_contacts": np.array(nc),
        "header": np.array(
            "Test packing made by YADE %s (studies/interop/yade_reference.py --mode makepack): makeCloud + "
            "isotropic strain-rate servo, mu=%g, E=%g Pa, r_k=%g, mass-scaled x%g during compaction; "
            "velocities are fluctuations (affine part removed). stress_Pa and p_Pa are "
            "compression-positive." % (yade_version(), p["mu_compaction"], p["young"], p["poisson"],
                                       p["mass_scale"])),
    }
    np.savez(out_npz, **out)
    return {"mode": "makepack", "n_particles": n, "iterations": int(O.iter), "wall_s": wall,
            "p_Pa": float(np.trace(sig) / 3.0), "solid_fraction": float(out["solid_fraction"]),
            "n_contacts": nc, "unbalanced": float(st["unb"]), "out": out_npz,
            "stress_convention": STRESS_CONVENTION, "yade_version": yade_version()}


def main(argv):
    ap = argparse.ArgumentParser(prog="yade -n -jT -x studies/interop/yade_reference.py")
    ap.add_argument("--mode", choices=("bench", "dump1", "makepack"), default="bench")
    ap.add_argument("--packing", default=None)
    ap.add_argument("--params", default="")
    ap.add_argument("--out", required=True, help="JSON (bench) or npz (dump1, makepack)")
    ap.add_argument("--json", default=None, help="summary JSON for dump1/makepack")
    a = ap.parse_args(argv)
    raw = parse_params(a.params)
    if a.mode == "makepack":
        res = run_makepack(merged(raw, MAKEPACK_DEFAULTS), a.out)
    else:
        if not a.packing:
            raise SystemExit("--packing is required for mode %s" % a.mode)
        pk = load_packing(a.packing)
        p = merged(raw)
        if a.mode == "bench":
            res = run_bench(pk, p)
            write_json(a.out, res)
            return res
        res = run_dump1(pk, p, a.out)
    if a.json:
        write_json(a.json, res)
    return res


if __name__ == "__main__" and in_yade():
    try:
        main(sys.argv[1:])
    finally:
        remove_own_tmpdir()
