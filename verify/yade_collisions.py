"""Binary collisions in YADE with ViscElMat: measured restitution against the target en.

One file, two roles:
  * inside yade (one process for the whole table):
        yade -n -j1 -x verify/yade_collisions.py --out table.json [--params '{...}']
  * from plain python:
        from verify.yade_collisions import run_collision_table, format_table
        res = run_collision_table(en_list=(0.3,), configs=("pp_equal",), dt_defs=(("tc/N", 100),))
        print(format_table(res))
        /usr/bin/python3 verify/yade_collisions.py            (full table, prints it)

Law: ViscElMat(young=E, poisson=r_k, en=en, frictionAngle=atan(mu)) with
Ip2_ViscElMat_ViscElMat_ViscElPhys and Law2_ScGeom_ViscElPhys_Basic (Ig2_Sphere_Sphere_ScGeom,
Ig2_Wall_Sphere_ScGeom for utils.wall). YADE sets kn = 1/(1/(2 E1 R1) + 1/(2 E2 R2)) (for a
wall R_wall := R_sphere, so k_wall = 2 E_w R = E_w d: thesis Eq. 3.9) and finds cn from en by a
Newton iteration on the force-based (non-attractive) restitution relation, with m* from the
two bodies' masses; a wall has mass 0 and YADE then uses the sphere's mass for it, i.e.
m* = m/2 instead of m ('wall' config; 'wall_massfix' gives the wall a huge mass so m* = m).

Restitution measured per pair: e = -(v_rel . n_last) / (v_rel . n_first), v_rel = v2 - v1 (or
the sphere's velocity for a wall) before the contact starts and after it ends (no other forces),
n_first / n_last the contact normal at the first / last step with a non-zero force.
Each (config, en, dt) is run at several sub-step phases of the first contact (initial gap =
(2 + phase) v dt) and the mean, min and max are reported.
dt definitions: 'tc/N' dt = t_c/N with t_c = pi sqrt(m*/kn); 'eq3.23' dt = pi/(2N) sqrt(m*/kn)
(thesis), i.e. t_c/(2N).
"""
import json
import math
import os
import sys

from studies.core.yade_host import in_yade

EN_LIST = (0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99)
DT_DEFS = (("tc/N", 15), ("tc/N", 30), ("tc/N", 100), ("tc/N", 1000), ("eq3.23", 15), ("eq3.23", 100))
PHASES = (0.125, 0.375, 0.625, 0.875)  # fractions of a step; avoid 0 (round-off tie at touch)

# name: (kind, R1, rho1, R2, rho2, angle_deg); kind 'pp' sphere-sphere, 'wall', 'wall_massfix'
CONFIGS = {
    "pp_equal": ("pp", 0.9e-3, 2650.0, 0.9e-3, 2650.0, 0.0),
    "pp_ratio8_radius": ("pp", 0.9e-3, 2650.0, 1.8e-3, 2650.0, 0.0),
    "pp_ratio1000_density": ("pp", 0.9e-3, 2650.0, 0.9e-3, 2650.0e3, 0.0),
    "wall": ("wall", 0.9e-3, 2650.0, None, None, 0.0),
    "wall_massfix": ("wall_massfix", 0.9e-3, 2650.0, None, None, 0.0),
    "pp_equal_oblique30": ("pp", 0.9e-3, 2650.0, 0.9e-3, 2650.0, 30.0),
    "pp_equal_oblique60": ("pp", 0.9e-3, 2650.0, 0.9e-3, 2650.0, 60.0),
    "wall_massfix_oblique30": ("wall_massfix", 0.9e-3, 2650.0, None, None, 30.0),
    "wall_massfix_oblique60": ("wall_massfix", 0.9e-3, 2650.0, None, None, 60.0),
}

DEFAULTS = {
    "young": 1.0e9, "young_wall": 1.0e11, "poisson": 1.0, "mu": 0.5, "v0": 0.1,
    "en_list": list(EN_LIST), "dt_defs": [list(d) for d in DT_DEFS], "phases": list(PHASES),
    "configs": list(CONFIGS),
}


def en_force_based(eta):
    """Thesis Eq. 3.12 (force-based end of contact), for eta = cn / (2 sqrt(m* kn))."""
    if eta <= 0:
        return 1.0
    if eta < 1.0 / math.sqrt(2.0):
        s = math.sqrt(1 - eta * eta)
        return math.exp(-eta / s * (math.pi - math.atan(2 * eta * s / (1 - 2 * eta * eta))))
    if eta < 1.0:
        s = math.sqrt(1 - eta * eta)
        if abs(2 * eta * eta - 1) < 1e-300:
            return math.exp(-eta / s * math.pi / 2)
        return math.exp(-eta / s * math.atan(2 * eta * s / (2 * eta * eta - 1)))
    if eta == 1.0:
        return math.exp(-2.0)
    s = math.sqrt(eta * eta - 1)
    return math.exp(-eta / s * math.log((eta + s) / (eta - s)))


# ----------------------------------------------------------------------------------------
# inside yade
# ----------------------------------------------------------------------------------------
def _run_scene(cfg_name, dt_kind, N, p):
    import yade
    from yade import utils
    Y = yade
    O = yade.Omega()
    kind, R1, rho1, R2, rho2, ang = CONFIGS[cfg_name]
    E, Ew, rk, mu, v0 = p["young"], p["young_wall"], p["poisson"], p["mu"], p["v0"]
    m1 = rho1 * 4.0 / 3.0 * math.pi * R1 ** 3
    if kind == "pp":
        m2 = rho2 * 4.0 / 3.0 * math.pi * R2 ** 3
        mstar = m1 * m2 / (m1 + m2)
        kn = 1.0 / (1.0 / (2 * E * R1) + 1.0 / (2 * E * R2))
        Rmax = max(R1, R2)
    else:
        m2 = None
        mstar = m1
        kn = 1.0 / (1.0 / (2 * E * R1) + 1.0 / (2 * Ew * R1))
        Rmax = R1
    tc = math.pi * math.sqrt(mstar / kn)
    dt = tc / N if dt_kind == "tc/N" else math.pi / (2.0 * N) * math.sqrt(mstar / kn)
    O.reset()
    O.dt = dt
    th = math.radians(ang)
    pairs = []
    mats = {}
    for en in p["en_list"]:
        mats[en] = O.materials.append(Y.ViscElMat(young=E, poisson=rk, density=rho1, en=en,
                                                  frictionAngle=math.atan(mu)))
    if kind != "pp":
        for en in p["en_list"]:
            mats[("w", en)] = O.materials.append(Y.ViscElMat(young=Ew, poisson=rk, density=rho1, en=en,
                                                             frictionAngle=math.atan(mu)))
    slot = 0
    for en in p["en_list"]:
        for ph in p["phases"]:
            y0 = slot * 6.0 * Rmax
            z0 = 0.0
            slot += 1
            if kind == "pp":
                # body a at rest frame origin, b comes along -x with impact parameter b_imp
                Rs = R1 + R2
                b_imp = Rs * math.sin(th)
                xc = Rs * math.cos(th)
                gap = (2.0 + ph) * v0 * dt
                matb = O.materials.append(Y.ViscElMat(young=E, poisson=rk, density=rho2, en=en,
                                                      frictionAngle=math.atan(mu)))
                a = O.bodies.append(utils.sphere((0.0, y0, z0), R1, material=mats[en]))
                b = O.bodies.append(utils.sphere((xc + gap, y0 + b_imp, z0), R2, material=matb))
                # zero total momentum, relative velocity v0 along -x
                va = v0 * m2 / (m1 + m2)
                vb = -v0 * m1 / (m1 + m2)
                O.bodies[a].state.vel = Y.Vector3(va, 0, 0)
                O.bodies[b].state.vel = Y.Vector3(vb, 0, 0)
                pairs.append({"en": en, "phase": ph, "a": a, "b": b, "wall": False})
            else:
                gap = (2.0 + ph) * v0 * math.cos(th) * dt
                s = O.bodies.append(utils.sphere((R1 + gap, y0, z0), R1, material=mats[en]))
                O.bodies[s].state.vel = Y.Vector3(-v0 * math.cos(th), v0 * math.sin(th), 0)
                pairs.append({"en": en, "phase": ph, "a": None, "b": s, "wall": True})
    if kind != "pp":
        # one wall per en value would be needed only if materials differed per sphere: YADE
        # mixes the two materials of each interaction, so give every sphere its own wall slab
        # material by putting one wall per en value at x = 0 with a mask-free layout: all
        # spheres of the same en share a wall.
        walls = {}
        for en in p["en_list"]:
            wid = O.bodies.append(utils.wall((0, 0, 0), axis=0, sense=1, material=mats[("w", en)]))
            walls[en] = wid
            if kind == "wall_massfix":
                O.bodies[wid].state.mass = 1e20 * m1
        # restrict each sphere to its own wall with groups (mask bits)
        for k, en in enumerate(p["en_list"]):
            bit = 1 << (k + 1)
            O.bodies[walls[en]].groupMask = bit
        for pr in pairs:
            k = list(p["en_list"]).index(pr["en"])
            O.bodies[pr["b"]].groupMask = 1 << (k + 1)
            pr["a"] = walls[pr["en"]]
    for pr in pairs:
        pr.update({"state": 0, "n_first": None, "n_last": None, "v_before": None, "steps": 0})

    def relvel(pr):
        vb = Y.Vector3(O.bodies[pr["b"]].state.vel)  # copy: state.vel is a live reference
        if pr["wall"]:
            return vb
        return vb - Y.Vector3(O.bodies[pr["a"]].state.vel)

    def normal_from_a(i, pr):
        """Contact normal pointing from body a to body b (for a wall: from the wall to the sphere)."""
        if pr["wall"]:
            return Y.Vector3(1, 0, 0)
        n = Y.Vector3(i.geom.normal)
        return -n if i.id1 != pr["a"] else n

    def rec():
        alldone = True
        for pr in pairs:
            if pr["state"] == 2:
                continue
            try:
                i = O.interactions[pr["a"], pr["b"]]
            except IndexError:
                i = None
            real = i is not None and i.isReal
            fn = i.phys.normalForce.norm() if real else 0.0
            if pr["state"] == 0:
                if real and fn > 0:
                    # forces of this step not yet integrated: velocities are pre-contact
                    n = normal_from_a(i, pr)
                    pr["n_first"] = n
                    pr["n_last"] = n
                    pr["v_before"] = relvel(pr)
                    pr["state"] = 1
                    pr["steps"] = 1
                alldone = False
            elif pr["state"] == 1:
                if real and fn > 0:
                    pr["n_last"] = normal_from_a(i, pr)
                    pr["steps"] += 1
                    alldone = False
                else:
                    pr["state"] = 2
        if alldone:
            O.pause()

    import builtins
    builtins._yc_rec = rec
    O.engines = [
        Y.ForceResetter(),
        Y.InsertionSortCollider([Y.Bo1_Sphere_Aabb(), Y.Bo1_Wall_Aabb()], verletDist=0.0),
        Y.InteractionLoop([Y.Ig2_Sphere_Sphere_ScGeom(), Y.Ig2_Wall_Sphere_ScGeom()],
                          [Y.Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                          [Y.Law2_ScGeom_ViscElPhys_Basic()]),
        Y.PyRunner(command="import builtins; builtins._yc_rec()", iterPeriod=1, initRun=True),
        Y.NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
    ]
    max_steps = int(4 * tc / dt) + 20
    O.run(max_steps, True)
    O.run(2, True)
    rows = {}
    kn_y = cn_y = None
    for pr in pairs:
        if pr["state"] != 2:
            raise RuntimeError("%s en=%g N=%d: contact did not end within %d steps" % (cfg_name, pr["en"], N, max_steps))
        vb4 = pr["v_before"]
        vaf = relvel(pr)
        e = -vaf.dot(pr["n_last"]) / vb4.dot(pr["n_first"])
        rows.setdefault(pr["en"], []).append((pr["phase"], e, pr["steps"]))
    # stiffness and damping YADE used (one probe interaction per en, made fresh)
    out = []
    for en in p["en_list"]:
        es = [r[1] for r in rows[en]]
        mean = sum(es) / len(es)
        out.append({
            "config": cfg_name, "kind": kind, "angle_deg": ang, "en_target": en,
            "dt_def": dt_kind, "N": N, "dt_s": dt, "tc_s": tc, "mstar_kg": mstar,
            "kn_expected_N_per_m": kn,
            "en_measured": mean, "en_min": min(es), "en_max": max(es),
            "rel_error": mean / en - 1.0,
            "phases": [r[0] for r in rows[en]], "en_by_phase": es,
            "contact_steps": [r[2] for r in rows[en]],
        })
    return out


def _probe_phys(cfg_name, en, p):
    """kn, cn YADE assigns for one config (fresh scene), and the continuous-time en that this
    cn gives with the true m* (force-based relation)."""
    import yade
    from yade import utils
    Y = yade
    O = yade.Omega()
    kind, R1, rho1, R2, rho2, ang = CONFIGS[cfg_name]
    E, Ew, rk, mu = p["young"], p["young_wall"], p["poisson"], p["mu"]
    O.reset()
    m1 = rho1 * 4.0 / 3.0 * math.pi * R1 ** 3
    ma = O.materials.append(Y.ViscElMat(young=E, poisson=rk, density=rho1, en=en, frictionAngle=math.atan(mu)))
    if kind == "pp":
        mb = O.materials.append(Y.ViscElMat(young=E, poisson=rk, density=rho2, en=en, frictionAngle=math.atan(mu)))
        a = O.bodies.append(utils.sphere((0, 0, 0), R1, material=ma))
        b = O.bodies.append(utils.sphere((R1 + R2 - 1e-9, 0, 0), R2, material=mb))
        m2 = rho2 * 4.0 / 3.0 * math.pi * R2 ** 3
        mstar = m1 * m2 / (m1 + m2)
    else:
        mw = O.materials.append(Y.ViscElMat(young=Ew, poisson=rk, density=rho1, en=en, frictionAngle=math.atan(mu)))
        b = O.bodies.append(utils.sphere((R1 - 1e-9, 0, 0), R1, material=ma))
        a = O.bodies.append(utils.wall((0, 0, 0), axis=0, sense=1, material=mw))
        if kind == "wall_massfix":
            O.bodies[a].state.mass = 1e20 * m1
        mstar = m1
    O.engines = [
        Y.ForceResetter(), Y.InsertionSortCollider([Y.Bo1_Sphere_Aabb(), Y.Bo1_Wall_Aabb()]),
        Y.InteractionLoop([Y.Ig2_Sphere_Sphere_ScGeom(), Y.Ig2_Wall_Sphere_ScGeom()],
                          [Y.Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Y.Law2_ScGeom_ViscElPhys_Basic()]),
        Y.NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
    O.dt = 1e-12
    O.run(1, True)
    i = O.interactions[a, b]
    kn, cn, ks, cs = float(i.phys.kn), float(i.phys.cn), float(i.phys.ks), float(i.phys.cs)
    eta = cn / (2 * math.sqrt(mstar * kn))
    return {"kn_yade": kn, "cn_yade": cn, "ks_yade": ks, "cs_yade": cs, "eta_true_mstar": eta,
            "en_continuous_yade_cn": en_force_based(eta)}


def run_table_inside(params):
    p = dict(DEFAULTS)
    p.update(params or {})
    rows = []
    for cfg in p["configs"]:
        probes = {en: _probe_phys(cfg, en, p) for en in p["en_list"]}
        for dk, N in p["dt_defs"]:
            for r in _run_scene(cfg, dk, int(N), p):
                r.update(probes[r["en_target"]])
                r["kn_rel_diff"] = r["kn_yade"] / r["kn_expected_N_per_m"] - 1.0
                rows.append(r)
    import yade.config
    return {"yade_version": str(yade.config.version), "params": p, "rows": rows,
            "definition": "e = -(v_rel.n_last)/(v_rel.n_first) after/before contact; "
                          "tc = pi sqrt(m*/kn); dt_def 'tc/N': dt = tc/N, 'eq3.23': dt = pi/(2N) sqrt(m*/kn)"}


def _inside_main(argv):
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default="")
    a = ap.parse_args(argv)
    params = {}
    if a.params:
        params = json.load(open(a.params)) if os.path.isfile(a.params) else json.loads(a.params)
    res = run_table_inside(params)
    tmp = a.out + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(res, fh, indent=1)
    os.replace(tmp, a.out)


# ----------------------------------------------------------------------------------------
# plain python
# ----------------------------------------------------------------------------------------
def run_collision_table(en_list=EN_LIST, configs=tuple(CONFIGS), dt_defs=DT_DEFS, phases=PHASES,
                        out_json=None, timeout_s=900, **params):
    """Run the collision table in one yade process; returns the result dict (rows: config,
    en_target, dt_def, N, dt_s, en_measured (mean over phases), en_min, en_max, rel_error,
    kn_yade, cn_yade, en_continuous_yade_cn, ...). Writes out_json if given."""
    import tempfile
    from studies.interop.yade_runner import run_yade_script, YadeRunError
    p = dict(params)
    p.update({"en_list": list(en_list), "configs": list(configs), "phases": list(phases),
              "dt_defs": [[str(k), int(n)] for k, n in dt_defs]})
    with tempfile.TemporaryDirectory(prefix="yade_coll_") as td:
        out = os.path.join(td, "table.json")
        pj = os.path.join(td, "params.json")
        with open(pj, "w") as fh:
            json.dump(p, fh)
        cp = run_yade_script(os.path.abspath(__file__), ["--out", out, "--params", pj], threads=1,
                             timeout_s=timeout_s)
        if not os.path.exists(out):
            raise YadeRunError("yade wrote no table\n" + (cp.stderr or "")[-3000:])
        with open(out) as fh:
            res = json.load(fh)
    if out_json:
        with open(out_json, "w") as fh:
            json.dump(res, fh, indent=1)
    return res


def format_table(res):
    lines = ["%-24s %5s %-7s %5s %10s %9s %9s %9s %9s %9s" % (
        "config", "en", "dt_def", "N", "dt_s", "en_meas", "min", "max", "rel_err", "en(cn)")]
    for r in res["rows"]:
        lines.append("%-24s %5.2f %-7s %5d %10.3e %9.4f %9.4f %9.4f %+9.4f %9.4f" % (
            r["config"], r["en_target"], r["dt_def"], r["N"], r["dt_s"], r["en_measured"], r["en_min"],
            r["en_max"], r["rel_error"], r["en_continuous_yade_cn"]))
    return "\n".join(lines)


if __name__ == "__main__":
    if in_yade():
        try:
            _inside_main(sys.argv[1:])
        finally:
            try:  # YADE leaves /tmp/yade-XXXXXX behind; remove this process's own (empty) one
                import yade
                _d = os.path.dirname(yade.Omega().tmpFilename())
                if os.path.basename(_d).startswith("yade-") and not os.listdir(_d):
                    os.rmdir(_d)
            except Exception:
                pass
    else:
        import argparse
        ap = argparse.ArgumentParser(description="ViscElMat restitution table in YADE")
        ap.add_argument("--out", default=None, help="write the JSON table here")
        ap.add_argument("--quick", action="store_true", help="en 0.3 only, head-on equal spheres")
        a = ap.parse_args()
        if a.quick:
            res = run_collision_table(en_list=(0.3,), configs=("pp_equal",), out_json=a.out)
        else:
            res = run_collision_table(out_json=a.out)
        print(format_table(res))
