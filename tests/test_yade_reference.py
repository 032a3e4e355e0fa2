"""Tests of the YADE reference side (studies/interop/yade_reference.py, studies/interop/yade_runner.py,
verify/yade_collisions.py, verify/yade_crossengine.py). They run the real YADE in subprocesses
(never mocked) and are skipped only when `yade` is not installed. Total well under 60 s on a
2-core machine (about 25 s measured).
"""
import json
import math
import shutil
import textwrap

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="yade is not installed")

from studies.interop import yade_reference as yr  # noqa: F401  (importable without YADE: pure python at import time)
from studies.interop.yade_runner import (run_yade_script, run_yade_cyclic_shear, run_yade_dump1, make_test_packing,
                                         YadeRunError)

E = 1.0e9
R = 0.9e-3
RHO = 2650.0


def _two_spheres(path, overlap=2e-6, R1=R, R2=R, L=0.02):
    x = np.array([[0.5 * L, 0.5 * L, 0.5 * L], [0.5 * L + R1 + R2 - overlap, 0.5 * L, 0.5 * L]])
    np.savez(path, positions_m=x, radii_m=np.array([R1, R2]), cell_H_m=np.diag([L, L, L]),
             velocities_m_per_s=np.zeros((2, 3)), spins_rad_per_s=np.zeros((2, 3)))
    return path


def _lattice(path, n=4, a=1e-3, tilt=0.1, seed=3, vscale=0.5, wscale=500.0):
    """Polydisperse, slightly jittered lattice in a tilted periodic cell, random velocities and
    spins: many contacts, some across the periodic boundary, unequal radii."""
    rng = np.random.default_rng(seed)
    H = np.array([[n * a, tilt * n * a, 0.0], [0.0, n * a, 0.0], [0.0, 0.0, n * a]])
    s = np.array([[(i + 0.5) / n, (j + 0.5) / n, (k + 0.5) / n]
                  for i in range(n) for j in range(n) for k in range(n)])
    x = s @ H.T + rng.normal(0.0, 0.005 * a, (len(s), 3))
    r = 0.5 * a * (1.0 + rng.uniform(0.005, 0.06, len(s)))
    v = rng.normal(0.0, vscale, (len(s), 3))
    w = rng.normal(0.0, wscale, (len(s), 3))
    np.savez(path, positions_m=x, radii_m=r, cell_H_m=H, velocities_m_per_s=v, spins_rad_per_s=w)
    return dict(positions_m=x, radii_m=r, cell_H_m=H, velocities_m_per_s=v, spins_rad_per_s=w)


@pytest.fixture(scope="module")
def small_packing(tmp_path_factory):
    p = str(tmp_path_factory.mktemp("pack") / "pack150.npz")
    info = make_test_packing(p, n=150, timeout_s=120)
    return p, info


# -------------------------------------------------------------------------------------------
def test_mapping_equal_spheres(tmp_path):
    """kn = E R (thesis (E d)/2) to 1e-12, ks = r_k kn, kr = R_r^2 ks (R_r = R/2, alphaKr 0.25)."""
    pk = _two_spheres(str(tmp_path / "two.npz"))
    out = str(tmp_path / "c.npz")
    r_k = 0.7
    run_yade_dump1(pk, out, params={"young": E, "poisson": r_k, "mu_r": 0.3, "density": RHO})
    d = np.load(out)
    assert len(d["id1"]) == 1
    kn, ks, kr, ktw = (float(d[k][0]) for k in ("kn_N_per_m", "ks_N_per_m", "kr_Nm_per_rad", "ktw_Nm_per_rad"))
    thesis_kn = 1.0 / (1.0 / (E * 2 * R) + 1.0 / (E * 2 * R))  # series of k = E d per particle
    assert abs(kn / (E * R) - 1) < 1e-12
    assert abs(kn / thesis_kn - 1) < 1e-12
    assert abs(ks / (r_k * kn) - 1) < 1e-12
    Rr = 1.0 / (1.0 / R + 1.0 / R)
    assert abs(kr / (Rr ** 2 * ks) - 1) < 1e-12
    assert abs(ktw / kr - 1) < 1e-12  # twist='split'
    # normal force of the given overlap, on id2 along +n
    assert np.allclose(d["Fn_N"][0], [kn * 2e-6, 0, 0], rtol=1e-9)


ROLL_SCRIPT = textwrap.dedent(r"""
    import sys, json, math
    from studies.interop import yade_reference as yr
    import yade
    from yade import utils
    O = yade.Omega()
    p = yr.merged({"young": 1e9, "poisson": 1.0, "mu": 0.5, "mu_r": MU_R, "density": 2650.0, "dt": 1e-7})
    R = 0.9e-3; un = 1e-6
    pk = {"positions_m": __import__("numpy").array([[0.01, 0.01, 0.01], [0.01 + 2*R - un, 0.01, 0.01]]),
          "radii_m": __import__("numpy").array([R, R]),
          "cell_H_m": __import__("numpy").diag([0.02, 0.02, 0.02])}
    O, mat, dt = yr.build_scene(pk, p)
    for b in O.bodies:
        b.state.blockedDOFs = "xyzXYZ"
    W = OMEGA
    O.bodies[1].state.angVel = yade.Vector3(0, 0, W)
    rows = []
    def rec():
        i = O.interactions[0, 1]
        rows.append([float(i.phys.moment_bending.norm()), float(i.phys.normalForce.norm()),
                     float(i.phys.kr), float(i.phys.maxRollPl), float(i.phys.moment_bending[2]),
                     float(i.phys.moment_twist.norm())])
    O.run(1, True); rec()
    for k in range(NUP - 1):
        O.run(1, True); rec()
    O.bodies[1].state.angVel = yade.Vector3(0, 0, -W)
    for k in range(NDOWN):
        O.run(1, True); rec()
    json.dump({"rows": rows, "dt": dt}, open(OUT, "w"))
    yr.remove_own_tmpdir()
""")


def test_rolling_cap(tmp_path):
    """Drive a relative rotation (w perpendicular to n) on a pair held at fixed overlap: the
    bending moment grows by kr*w*dt per step, saturates at mu_r*R_r*|Fn| (R_r = R/2), and on
    reversal unloads elastically from the capped value (the stored moment is the capped one)."""
    mu_r = 0.3
    kn = E * R
    kr = (R / 2) ** 2 * kn
    Fn = kn * 1e-6
    cap = mu_r * (R / 2) * Fn
    dt = 1e-7
    w = cap / (40 * kr * dt)  # reaches the cap after ~40 steps
    out = str(tmp_path / "roll.json")
    script = tmp_path / "roll.py"
    script.write_text(ROLL_SCRIPT.replace("MU_R", repr(mu_r))
                      .replace("OMEGA", repr(w)).replace("NUP", "80").replace("NDOWN", "10")
                      .replace("OUT", repr(out)))
    run_yade_script(str(script), [], threads=1, timeout_s=60)
    res = json.load(open(out))
    rows = np.array(res["rows"])
    m, fn, krY, maxRollPl = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
    assert abs(krY[0] / kr - 1) < 1e-12
    assert abs(maxRollPl[0] / (mu_r / 2 * R) - 1) < 1e-12
    assert abs(fn[0] / Fn - 1) < 1e-9
    # linear loading: M_k = k kr w dt
    k = np.arange(1, 31)
    assert np.allclose(m[:30], k * kr * w * dt, rtol=1e-9)
    # saturation at mu_r R_r |Fn|
    assert np.allclose(m[45:80], cap, rtol=1e-9)
    assert m.max() <= cap * (1 + 1e-12)
    # reversal: unloads from the CAPPED value by kr w dt per step
    assert np.allclose(m[80:90], cap - np.arange(1, 11) * kr * w * dt, rtol=1e-9)
    # no twist for w perpendicular to n
    assert rows[:, 5].max() == 0.0


def test_dump1_conventions(tmp_path):
    """One-step dump on a polydisperse, tilted periodic lattice with random v and w: normal,
    overlap, contact point, force signs, shear increment of a fresh contact (non-zero), moment
    on id1, per-body totals and the leapfrog update, all to round-off."""
    pkd = _lattice(str(tmp_path / "lat.npz"))
    out = str(tmp_path / "c.npz")
    p = {"young": E, "poisson": 0.8, "mu": 0.5, "mu_r": 0.3, "density": RHO}
    run_yade_dump1(str(tmp_path / "lat.npz"), out, params=p)
    d = np.load(out)
    x, r, H = pkd["positions_m"], pkd["radii_m"], pkd["cell_H_m"]
    v, w = pkd["velocities_m_per_s"], pkd["spins_rad_per_s"]
    i1, i2, k = d["id1"], d["id2"], d["cellDist"]
    assert len(i1) > 100 and np.any(k != 0)
    dt = float(d["dt_s"])
    x2s = x[i2] + k @ H.T                                  # image of id2: x2 + H k
    l = x2s - x[i1]
    dist = np.linalg.norm(l, axis=1)
    n = l / dist[:, None]
    un = r[i1] + r[i2] - dist
    assert np.abs(n - d["normal"]).max() < 1e-14           # normal id1 -> id2
    assert np.abs(un - d["penetrationDepth_m"]).max() < 1e-15
    cp = x[i1] + (r[i1] - un / 2)[:, None] * n             # middle of the overlap
    assert np.abs(cp - d["contact_point_m"]).max() < 1e-17
    kn = 2 * E * r[i1] * E * r[i2] / (E * r[i1] + E * r[i2])
    assert np.abs(d["kn_N_per_m"] / kn - 1).max() < 1e-14
    fscale = np.abs(d["Fn_N"]).max()
    assert np.abs(d["Fn_N"] - (kn * un)[:, None] * n).max() < 1e-13 * fscale   # force on id2
    # fresh contact: Fs = -ks * dus, dus = dt * tangential part of (v2 + w2 x c2) - (v1 + w1 x c1),
    # c_i = contact point - centre (avoid_ratcheting False), then Coulomb cap
    c1 = cp - x[i1]
    c2 = cp - x2s
    vrel = (v[i2] + np.cross(w[i2], c2)) - (v[i1] + np.cross(w[i1], c1))
    vt = vrel - np.sum(vrel * n, axis=1)[:, None] * n
    fs = -(0.8 * kn)[:, None] * vt * dt
    mag = np.linalg.norm(fs, axis=1)
    fs *= np.minimum(1.0, 0.5 * kn * un / mag)[:, None]
    assert np.abs(d["Fs_N"] - fs).max() < 1e-13 * np.abs(fs).max()
    assert np.abs(fs).max() > 0
    # moments: M_bend = -kr (w2 - w1)_bend dt, on id1 -(M_bend + M_twist) = -kr (w1 - w2) dt
    kr = r[i1] * r[i2] * 0.8 * kn * 0.25
    wrel = w[i2] - w[i1]
    mb = -kr[:, None] * (wrel - np.sum(wrel * n, axis=1)[:, None] * n) * dt
    mt = -kr[:, None] * (np.sum(wrel * n, axis=1)[:, None] * n) * dt
    assert np.abs(d["moment_bending_Nm"] - mb).max() < 1e-13 * np.abs(mb).max()
    assert np.abs(d["moment_twist_Nm"] - mt).max() < 1e-13 * np.abs(mt).max()
    assert np.abs(d["moment_on_id1_Nm"] + mb + mt).max() < 1e-13 * np.abs(mb).max()
    # per-body totals: id1 gets -(Fn+Fs) at the contact point, id2 gets +(Fn+Fs)
    N = len(r)
    F = np.zeros((N, 3))
    T = np.zeros((N, 3))
    f2 = d["Fn_N"] + d["Fs_N"]
    np.add.at(F, i2, f2)
    np.add.at(F, i1, -f2)
    np.add.at(T, i1, np.cross(c1, -f2) + d["moment_on_id1_Nm"])
    np.add.at(T, i2, np.cross(c2, f2) - d["moment_on_id1_Nm"])
    assert np.abs(F - d["force_N"]).max() < 1e-13 * np.abs(F).max()
    assert np.abs(T - d["torque_Nm"]).max() < 1e-13 * np.abs(T).max()
    # leapfrog: v' = v + dt F/m, x' = x + dt v', w' = w + dt T/I (spheres, damping 0)
    m = RHO * 4.0 / 3.0 * math.pi * r ** 3
    I = 0.4 * m * r ** 2
    v1 = v + dt * F / m[:, None]
    assert np.abs(d["vel_after_m_per_s"] - v1).max() < 1e-14 * np.abs(v1).max()
    assert np.abs(d["pos_after_m"] - (x + dt * v1)).max() < 1e-18
    w1 = w + dt * T / I[:, None]
    assert np.abs(d["angvel_after_rad_per_s"] - w1).max() < 1e-14 * np.abs(w1).max()


def test_viscelmat_en03_head_on():
    """ViscElMat en = 0.3, head-on equal spheres, dt = tc/100: within 3 % of 0.3 at every
    sub-step phase of the first contact (measured 0.294 .. 0.302)."""
    from verify.yade_collisions import run_collision_table
    res = run_collision_table(en_list=(0.3,), configs=("pp_equal",), dt_defs=(("tc/N", 100),), timeout_s=120)
    (row,) = res["rows"]
    assert row["N"] == 100 and row["dt_def"] == "tc/N"
    for e in row["en_by_phase"]:
        assert abs(e / 0.3 - 1) < 0.03, row
    assert abs(row["kn_rel_diff"]) < 1e-12
    assert abs(row["en_continuous_yade_cn"] / 0.3 - 1) < 0.01  # YADE's 1 % Newton tolerance on cn


def test_cyclic_shear_runner(small_packing):
    """Throughput finite and positive; cell volume constant; cell tilt = gamma(t) program.
    Measured |dV/V| = 0 exactly for a diagonal initial cell: YADE's forward Euler
    H += dt L H with L = L[1,0] only multiplies H by the unit lower-triangular I + dt L, which
    only adds a multiple of row 0 to row 1 and so leaves det H unchanged up to round-off. The
    bound asserted (1e-13) leaves margin for round-off with a non-diagonal H."""
    pk, info = small_packing
    assert abs(info["p_Pa"] / 1e5 - 1) < 0.02
    params = {"n_steps": 400, "warmup": 20, "gamma0": 0.02, "freq": 1.0 / (4 * 420 * 2e-7), "dt": 2e-7}
    r = run_yade_cyclic_shear(pk, 1, params, timeout_s=120)
    assert r["n_particles"] == 150 and r["n_steps"] == 400 and r["threads"] == 1
    assert math.isfinite(r["particle_steps_per_s"]) and r["particle_steps_per_s"] > 0
    assert abs(r["volume_rel_change"]) < 1e-13
    # after 420 steps the cell has received 419 increments: gamma(t_end - dt)
    assert abs(r["gamma_xy_cell_final"] - r["gamma_xy_target_cell"]) < 1e-14
    assert abs(r["gamma_xy_target_particles"] - 0.02) < 1e-12  # quarter period reached
    assert r["n_contacts"] > 0 and r["peak_rss_kB"] > 0
    s = np.array(r["stress_final_Pa"])
    assert np.all(np.isfinite(s)) and np.trace(s) > 0  # compression-positive
    assert r["yade_version"].startswith("2023")


def test_shear_cycle_records(small_packing):
    """One cycle with fixed output interval: records on the grid, cell tilt = gamma(t_n) at
    each record, constant volume, Z = 2 Nc/Np."""
    from verify.yade_crossengine import yade_shear_cycle
    pk, _ = small_packing
    d = yade_shear_cycle(pk, params={"gamma0": 0.005, "freq": 1.0e4, "n_steps_cycle": 400,
                                     "output_every": 20}, timeout_s=120)
    assert len(d["t_s"]) == 21
    assert np.allclose(d["iter"], np.arange(0, 401, 20))
    assert np.abs(d["gamma_xy_cell"] - d["gamma_xy_target"]).max() < 1e-15
    assert abs(d["gamma_xy_target"][5] - 0.005) < 1e-15  # quarter cycle
    assert np.abs(d["volume_m3"] / d["volume_m3"][0] - 1).max() < 1e-13
    assert np.allclose(d["Z"], 2 * d["n_contacts"] / 150)
    assert d["stress_Pa"].shape == (21, 3, 3) and np.all(d["p_Pa"] > 0)


def test_runner_error_has_stderr(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from studies.interop import yade_reference as yr\n"
                   "yr.remove_own_tmpdir()\nraise RuntimeError('deliberate failure 12345')\n")
    with pytest.raises(YadeRunError) as ei:
        run_yade_script(str(bad), [], threads=1, timeout_s=60)
    assert "deliberate failure 12345" in str(ei.value)
