"""YADE side of the cross-engine check (engine_ext against YADE's CohFrictMat law).

One file, two roles:
  * inside yade:
        yade -n -j1 -x verify/yade_crossengine.py --mode step1 --packing P.npz --out C.npz [--params J]
        yade -n -j1 -x verify/yade_crossengine.py --mode cycle --packing P.npz --out S.npz [--params J]
  * plain python (wrappers that launch the above and load the npz back):
        yade_one_step_contacts(packing_npz, out_npz=None, params=None, threads=1) -> dict of arrays
        yade_shear_cycle(packing_npz, out_npz=None, params=None, threads=1) -> dict of arrays
        canonical_contacts(d) -> dict of arrays, pairs ordered i < j, forces on j, moment on i

step1: one step from the packing's positions, velocities and spins, velGrad = 0, CohFrictMat with
the thesis mapping (studies/interop/yade_reference.py), NewtonIntegrator damping 0. Per real interaction:
id1, id2, cellDist, normal (id1 -> id2), penetrationDepth_m, contact_point_m, Fn_N, Fs_N (force
ON id2; id1 gets -(Fn+Fs)), moment_on_id1_Nm (rolling + twisting couple on id1; id2 gets the
opposite), kn, ks, kr, ktw; and per body force_N, torque_Nm (totals of the step), pos/vel/angvel
after the step. Those forces were computed from the positions as given and from the velocities as
given (YADE's state.vel is the leapfrog mid-step velocity v(t - dt/2)); a contact's first step has
shear force -ks*dus = ks*(relative tangential velocity at the contact point)*dt, not zero.

cycle: constant-volume cyclic simple shear gamma_xy(t) = gamma0 sin(2 pi f t) (plus optional
ramp), n_cycles cycles (default 1), recorded every `output_every` steps (or every
`output_interval_s` of simulated time; default 200 records per cycle) in a PyRunner placed just
before NewtonIntegrator, where positions x_n, forces F(x_n) and the cell H_n = H(gamma(t_n)) are
consistent. Arrays: t_s, iter, gamma_xy_target, gamma_xy_cell (O.cell.trsf[1,0]), stress_Pa (K,3,3)
COMPRESSION-POSITIVE, p_Pa, tau_xy_Pa (= stress_Pa[:,0,1]; YADE's getStress is not symmetrised,
[i,j] = sum f_i l_j / V), n_contacts, Z = 2 Nc/Np, volume_m3.
"""
import json
import os
import sys

import numpy as np

from studies.core.yade_host import in_yade
from studies.interop import yade_reference as _yr  # pure python at import time

STRESS_CONVENTION = _yr.STRESS_CONVENTION


# ----------------------------------------------------------------------------------------
# inside yade
# ----------------------------------------------------------------------------------------
def _run_cycle(pk, p, out_npz):
    import yade
    O, mat, dt = _yr.build_scene(pk, p)
    n_part = len(pk["radii_m"])
    f = float(p["freq"])
    n_cycles = float(p.get("n_cycles", 1.0))
    if p.get("n_steps_cycle"):
        # choose dt so that one cycle is exactly n_steps_cycle steps
        dt = 1.0 / (f * int(p["n_steps_cycle"]))
        O.dt = dt
    total = int(round(n_cycles / (f * dt)))
    if p.get("output_every"):
        every = int(p["output_every"])
    elif p.get("output_interval_s"):
        every = max(1, int(round(float(p["output_interval_s"]) / dt)))
    else:
        every = max(1, int(round(1.0 / (f * dt) / 200.0)))
    rec = {k: [] for k in ("t_s", "iter", "gamma_xy_target", "gamma_xy_cell", "stress_Pa", "n_contacts",
                           "volume_m3")}
    prog = None

    def recorder(n):
        s = _yr.stress_cp()
        rec["t_s"].append(n * O.dt)
        rec["iter"].append(n)
        rec["gamma_xy_target"].append(_yr.gamma_of_t(n * O.dt, prog.g0, prog.f, prog.ramp))
        rec["gamma_xy_cell"].append(float(O.cell.trsf[1, 0]))
        rec["stress_Pa"].append(s)
        rec["n_contacts"].append(int(O.interactions.countReal()))
        rec["volume_m3"].append(float(O.cell.volume))

    prog = _yr.CyclicShear(p, recorder=recorder, record_every=every)
    _yr.install_shear(prog)
    O.run(total + 1, True)  # the extra step records the state at n = total (if on the grid)
    d = {k: np.array(v) for k, v in rec.items()}
    d["p_Pa"] = np.trace(d["stress_Pa"], axis1=1, axis2=2) / 3.0
    d["tau_xy_Pa"] = d["stress_Pa"][:, 0, 1]
    d["Z"] = 2.0 * d["n_contacts"] / n_part
    d["dt_s"] = np.array(dt)
    d["output_every"] = np.array(every)
    d["n_particles"] = np.array(n_part)
    d["params_json"] = np.array(json.dumps(p, sort_keys=True))
    d["header"] = np.array(
        "YADE %s constant-volume cyclic simple shear (verify/yade_crossengine.py --mode cycle), CohFrictMat "
        "thesis mapping. stress_Pa, p_Pa, tau_xy_Pa are COMPRESSION-POSITIVE (= -utils.getStress()). "
        "Recorded before NewtonIntegrator at iteration n: x_n, F(x_n), H_n. gamma_xy_cell = O.cell.trsf[1,0]. "
        "n_contacts = O.interactions.countReal(); Z = 2 Nc/Np." % _yr.yade_version())
    np.savez(out_npz, **d)
    return {"mode": "cycle", "records": int(len(d["t_s"])), "steps": total, "dt_s": dt, "out": out_npz,
            "volume_rel_change_max": float(np.max(np.abs(d["volume_m3"] / d["volume_m3"][0] - 1.0)))}


def _inside_main(argv):
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=("step1", "cycle"), required=True)
    ap.add_argument("--packing", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--params", default="")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    p = _yr.merged(_yr.parse_params(a.params))
    pk = _yr.load_packing(a.packing)
    if a.mode == "step1":
        res = _yr.run_dump1(pk, p, a.out)
    else:
        res = _run_cycle(pk, p, a.out)
    if a.json:
        _yr.write_json(a.json, res)


# ----------------------------------------------------------------------------------------
# plain python
# ----------------------------------------------------------------------------------------
def _launch(mode, packing_npz, out_npz, params, threads, timeout_s):
    import tempfile
    from studies.interop.yade_runner import run_yade_script, YadeRunError
    with tempfile.TemporaryDirectory(prefix="yade_xe_") as td:
        pj = os.path.join(td, "params.json")
        js = os.path.join(td, "summary.json")
        with open(pj, "w") as fh:
            json.dump(params or {}, fh)
        keep = out_npz is not None
        out = os.path.abspath(out_npz) if keep else os.path.join(td, "out.npz")
        cp = run_yade_script(os.path.abspath(__file__), ["--mode", mode, "--packing", os.path.abspath(packing_npz),
                                                         "--out", out, "--params", pj, "--json", js],
                             threads=threads, timeout_s=timeout_s)
        if not os.path.exists(out):
            raise YadeRunError("yade wrote no %s\n%s" % (out, (cp.stderr or "")[-3000:]))
        with np.load(out, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        with open(js) as fh:
            d["_summary"] = json.load(fh)
    return d


def yade_one_step_contacts(packing_npz, out_npz=None, params=None, threads=1, timeout_s=600):
    """One YADE step (CohFrictMat, thesis mapping, velGrad 0); returns the per-contact and
    per-body arrays (see module doc). params: studies.interop.yade_reference.DEFAULTS keys (young,
    poisson=r_k, density, mu, mu_r, dt or dt_N, twist)."""
    return _launch("step1", packing_npz, out_npz, params, threads, timeout_s)


def yade_shear_cycle(packing_npz, out_npz=None, params=None, threads=1, timeout_s=600):
    """Constant-volume cyclic simple shear in YADE; time series of the compression-positive
    stress tensor and Z (see module doc). params: DEFAULTS keys plus n_cycles, output_every or
    output_interval_s, n_steps_cycle (sets dt so that one cycle has that many steps)."""
    return _launch("cycle", packing_npz, out_npz, params, threads, timeout_s)


def canonical_contacts(d):
    """Per-contact arrays re-ordered so that i < j for every pair (YADE's id1/id2 order is its
    own): fn_on_j, fs_on_j, m_on_i, shift k (image of j is x_j + H k), contact point, normal
    (i -> j), sorted by (i, j, k)."""
    id1 = d["id1"].astype(np.int64)
    id2 = d["id2"].astype(np.int64)
    flip = id1 > id2
    sgn = np.where(flip, -1.0, 1.0)[:, None]
    i = np.where(flip, id2, id1)
    j = np.where(flip, id1, id2)
    k = np.where(flip[:, None], -d["cellDist"], d["cellDist"]).astype(np.int64)
    fn = d["Fn_N"] * sgn
    fs = d["Fs_N"] * sgn
    # moment on id1 is m1; on id2 it is -m1: on i it is m1 if not flipped else -m1
    m_i = d["moment_on_id1_Nm"] * sgn
    n = d["normal"] * sgn
    order = np.lexsort((k[:, 2], k[:, 1], k[:, 0], j, i))
    return {"i": i[order], "j": j[order], "shift": k[order], "fn_on_j_N": fn[order], "fs_on_j_N": fs[order],
            "m_on_i_Nm": m_i[order], "normal_i_to_j": n[order], "contact_point_m": d["contact_point_m"][order],
            "penetration_m": d["penetrationDepth_m"][order]}


if __name__ == "__main__":
    if in_yade():
        try:
            _inside_main(sys.argv[1:])
        finally:
            _yr.remove_own_tmpdir()
    else:
        import argparse
        ap = argparse.ArgumentParser(description="YADE side of the cross-engine check")
        ap.add_argument("mode", choices=("step1", "cycle"))
        ap.add_argument("--packing", required=True)
        ap.add_argument("--out", required=True)
        ap.add_argument("--params", default="{}")
        ap.add_argument("--threads", type=int, default=1)
        a = ap.parse_args()
        fn = yade_one_step_contacts if a.mode == "step1" else yade_shear_cycle
        d = fn(a.packing, a.out, json.loads(a.params), threads=a.threads)
        print(json.dumps(d["_summary"], indent=1))
