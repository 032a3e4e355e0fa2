"""YADE round trip of specimen files (studies.interop.yade_io), against the real YADE 2023.02a.

Each YADE part runs in its own subprocess (YADE's Omega is a process-wide singleton):
  A. `yade -n -x`: a ~200-sphere periodic packing (makeCloud), a triclinic cell, random
     velocities and spins, squeezed and run 5 steps so there are contacts and a stress;
     exported with specimen_from_yade, plus raw reference arrays read straight from YADE.
  B. /usr/bin/python3 with the documented import path: load the specimen, put it into a
     fresh scene (specimen_to_yade), O.save to .yade.gz and .xml, O.reset, O.load each,
     read back (specimen_from_yade) and save again.
  C. /usr/bin/python3: a non-periodic specimen with walls, and the refusal of a mixed one.
Skipped only when the `yade` executable is absent; YADE is never mocked.
"""
import json
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from studies.specimen.format import load_specimen

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="YADE (yade executable) is not installed")

SCRIPT_A = textwrap.dedent(r"""
    import sys, json
    import numpy as np
    import yade
    from yade import O, pack, utils, Matrix3, Vector3
    from studies.interop.yade_io import specimen_from_yade
    out = sys.argv[1]
    sp = pack.SpherePack()
    n = sp.makeCloud(minCorner=(0, 0, 0), maxCorner=(0.01, 0.01, 0.01), rMean=0.0007, rRelFuzz=0.2,
                     num=200, periodic=True, seed=5)
    O.reset()
    sp.toSimulation()
    f = 0.78  # squeeze: overlaps -> contacts and a compressive stress
    O.cell.hSize = Matrix3(0.01, 0.001, 0, 0, 0.01, 0.0005, 0, 0, 0.01) * f
    rng = np.random.default_rng(7)
    for b in O.bodies:
        b.state.pos = b.state.pos * f
        b.state.vel = Vector3(*rng.normal(size=3) * 1e-3)
        b.state.angVel = Vector3(*rng.normal(size=3))
    O.cell.velGrad = Matrix3(0, 0, 0, 0.01, 0, 0, 0, 0, 0)
    O.engines = [yade.ForceResetter(), yade.InsertionSortCollider([yade.Bo1_Sphere_Aabb()]),
                 yade.InteractionLoop([yade.Ig2_Sphere_Sphere_ScGeom()], [yade.Ip2_FrictMat_FrictMat_FrictPhys()],
                                      [yade.Law2_ScGeom_FrictPhys_CundallStrack()]),
                 yade.NewtonIntegrator(damping=0.2)]
    O.dt = 0.2 * utils.PWaveTimeStep()
    O.run(5, True)
    spec = specimen_from_yade(O, procedure="test-makeCloud", parameters={{"num": 200}}, seed=5)
    spec.save(out + "/A.npz")
    sph = [b for b in O.bodies if isinstance(b.shape, yade.Sphere)]
    ints = [i for i in O.interactions if i.isReal]
    np.savez(out + "/A_raw.npz",
             pos=np.array([list(b.state.pos) for b in sph]), rad=np.array([b.shape.radius for b in sph]),
             vel=np.array([list(b.state.vel) for b in sph]), angvel=np.array([list(b.state.angVel) for b in sph]),
             hsize=np.array(O.cell.hSize), velgrad=np.array(O.cell.velGrad), velgrad_next=np.array(O.cell.nextVelGrad), stress=np.array(utils.getStress()),
             id1=np.array([i.id1 for i in ints]), id2=np.array([i.id2 for i in ints]),
             celldist=np.array([list(i.cellDist) for i in ints]),
             shear=np.array([list(i.phys.shearForce) for i in ints]))
    print("A done", n, len(ints))
""")

SCRIPT_B = textwrap.dedent(r"""
    import sys
    from studies.interop.yade_io import import_yade, specimen_to_yade, specimen_from_yade
    from studies.specimen.format import load_specimen
    yade = import_yade()          # plain /usr/bin/python3: adds the Debian yade path
    from yade import O
    import numpy as np
    out = sys.argv[1]
    spec = load_specimen(out + "/A.npz")
    info = specimen_to_yade(spec)
    assert info["sphere_ids"] == list(range(spec.n_particles)) and O.periodic
    direct = specimen_from_yade(O)
    direct.save(out + "/B_direct.npz")
    for ext in ("yade.gz", "xml"):
        O.save(out + "/scene." + ext)
        O.reset()
        assert len(O.bodies) == 0
        O.load(out + "/scene." + ext)
        s = specimen_from_yade(O, procedure="reloaded-" + ext)
        s.save(out + "/B_" + ext.replace(".", "_") + ".npz")
        np.save(out + "/B_" + ext.replace(".", "_") + "_hsize.npy", np.array(O.cell.hSize))
    print("B done")
""")

SCRIPT_C = textwrap.dedent(r"""
    import sys, json
    import numpy as np
    from studies.interop.yade_io import import_yade, specimen_to_yade, specimen_from_yade
    from studies.specimen.format import Specimen
    yade = import_yade()
    from yade import O
    rng = np.random.default_rng(1)
    n = 20
    walls = [dict(axis=2, sense=1, position_m=0.0, E_Pa=1e11, velocity_m_per_s=(1e-3, 0, 0)),
             dict(axis=2, sense=-1, position_m=0.01, E_Pa=1e11)]
    s = Specimen(positions_m=rng.random((n, 3)) * 0.008 + 0.001, radii_m=np.full(n, 4e-4),
                 cell_H_m=np.eye(3) * 0.01, periodic=(False, False, False), walls=walls,
                 density_kg_m3=np.linspace(2600, 2700, n),
                 material=dict(E_Pa=1e9, r_k=1.0, mu_s=0.5, density_kg_per_m3=2650.0))  # version-1 names, read too
    info = specimen_to_yade(s)
    res = {{"periodic": bool(O.periodic), "n_bodies": len(O.bodies), "wall_ids": info["wall_ids"],
           "young": O.bodies[0].material.young, "poisson": O.bodies[0].material.poisson,
           "wall_young": O.bodies[info["wall_ids"][0]].material.young}}
    back = specimen_from_yade(O)
    res["pos_equal"] = bool(np.array_equal(back.positions_m, s.positions_m))
    res["density_maxrel"] = float(np.max(np.abs(back.density_kg_m3 / s.density_kg_m3 - 1)))
    res["walls"] = [[w["axis"], w["sense"], w["position_m"], list(w["velocity_m_per_s"]), w["young_Pa"]] for w in back.walls]
    res["H_diag"] = np.diag(back.cell_H_m).tolist()
    res["stress_is_none"] = back.stress_Pa is None
    mixed = Specimen(positions_m=[[0.005] * 3], radii_m=[4e-4], cell_H_m=np.eye(3) * 0.01,
                     periodic=(True, True, False), walls=walls)
    try:
        specimen_to_yade(mixed)
        res["mixed"] = "accepted"
    except ValueError as exc:
        res["mixed"] = str(exc)
    info2 = specimen_to_yade(mixed, mixed="periodic_without_walls")
    res["mixed_dropped"] = len(info2["dropped_walls"])
    res["mixed_periodic"] = bool(O.periodic)
    print("RESULT " + json.dumps(res))
""")


def _run(cmd, cwd, timeout=180):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                       env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, f"{cmd} failed ({r.returncode}):\nSTDOUT\n{r.stdout[-3000:]}\nSTDERR\n{r.stderr[-3000:]}"
    return r.stdout


@pytest.fixture(scope="module")
def roundtrip(tmp_path_factory):
    d = tmp_path_factory.mktemp("yade_rt")
    (d / "a.py").write_text(SCRIPT_A.format(repo=REPO))
    (d / "b.py").write_text(SCRIPT_B.format(repo=REPO))
    _run([shutil.which("yade"), "-n", "-j1", "-x", str(d / "a.py"), str(d)], cwd=str(d))
    _run([PY, str(d / "b.py"), str(d)], cwd=str(d))
    return d


def test_yade_packing_read_back(roundtrip):
    a = load_specimen(str(roundtrip / "A.npz"))
    raw = np.load(str(roundtrip / "A_raw.npz"))
    assert 150 <= a.n_particles <= 200
    assert np.array_equal(a.positions_m, raw["pos"]) and np.array_equal(a.radii_m, raw["rad"])
    assert np.array_equal(a.velocities_m_per_s, raw["vel"]) and np.array_equal(a.spins_rad_per_s, raw["angvel"])
    assert np.array_equal(a.cell_H_m, raw["hsize"]) and np.array_equal(a.cell_L_per_s, raw["velgrad"])
    # after running, the request has been applied: nextVelGrad is zeroed, velGrad holds L
    assert np.all(raw["velgrad_next"] == 0) and a.cell_L_per_s[1, 0] == 0.01
    assert a.periodic == (True, True, True)
    assert a.cell_H_m[0, 1] != 0  # the triclinic cell survived
    # YADE is tension-positive; the specimen stores compression-positive
    assert np.array_equal(a.stress_Pa, -raw["stress"])
    assert np.trace(a.stress_Pa) > 0 and np.trace(raw["stress"]) < 0
    # contact history: count, image shifts and force on particle i (= id1) = -shearForce
    assert len(a.contacts) == raw["id1"].size > 50
    assert np.array_equal(a.contacts.i, raw["id1"]) and np.array_equal(a.contacts.j, raw["id2"])
    assert np.array_equal(a.contacts.shift, raw["celldist"])
    assert np.any(a.contacts.shift != 0)
    assert np.array_equal(a.contacts.ft_N, -raw["shear"])
    assert a.provenance["procedure"] == "test-makeCloud" and a.provenance["seed"] == 5
    assert a.provenance["engine_version"].startswith("YADE")
    assert a.material["yade_material_class"] == "FrictMat"
    assert a.density_kg_m3 is None  # uniform: material density only


@pytest.mark.parametrize("name", ["B_direct", "B_yade_gz", "B_xml"])
def test_yade_save_reload_round_trip(roundtrip, name):
    a = load_specimen(str(roundtrip / "A.npz"))
    b = load_specimen(str(roundtrip / f"{name}.npz"))
    assert b.n_particles == a.n_particles
    scale = np.max(np.abs(a.positions_m))
    assert np.max(np.abs(b.positions_m - a.positions_m)) <= 1e-12 * scale
    assert np.max(np.abs(b.radii_m - a.radii_m)) <= 1e-12 * np.max(a.radii_m)
    assert np.allclose(b.velocities_m_per_s, a.velocities_m_per_s, rtol=1e-12, atol=0)
    assert np.allclose(b.spins_rad_per_s, a.spins_rad_per_s, rtol=1e-12, atol=0)
    assert np.array_equal(b.cell_H_m, a.cell_H_m), "cell must round-trip exactly"
    assert np.array_equal(b.cell_L_per_s, a.cell_L_per_s)
    assert b.periodic == (True, True, True)
    if name != "B_direct":
        assert np.array_equal(np.load(str(roundtrip / f"{name}_hsize.npy")), a.cell_H_m)
    for k in ("young_Pa", "stiffness_ratio", "density_kg_m3"):
        assert b.material[k] == pytest.approx(a.material[k], rel=1e-12)
    assert b.material["mu"] == pytest.approx(a.material["mu"], rel=1e-12)


def test_yade_walls_and_mixed_cells(tmp_path):
    (tmp_path / "c.py").write_text(SCRIPT_C.format(repo=REPO))
    out = _run([PY, str(tmp_path / "c.py")], cwd=str(tmp_path))
    res = json.loads(out.split("RESULT ", 1)[1].splitlines()[0])
    assert res["periodic"] is False and res["n_bodies"] == 22 and res["wall_ids"] == [20, 21]
    assert res["young"] == 1e9 and res["poisson"] == 1.0 and res["wall_young"] == 1e11
    assert res["pos_equal"] and res["density_maxrel"] < 1e-12
    assert res["walls"] == [[2, 1, 0.0, [1e-3, 0.0, 0.0], 1e11], [2, -1, 0.01, [0.0, 0.0, 0.0], 1e11]]
    assert res["stress_is_none"]
    assert "periodic" in res["mixed"] and "aborts" in res["mixed"]
    assert res["mixed_dropped"] == 2 and res["mixed_periodic"] is True


def test_import_path_documented():
    """From plain /usr/bin/python3, import_yade() makes `from yade import O` work."""
    code = "from studies.interop.yade_io import import_yade; " \
           "y = import_yade(); from yade import O, utils; print('OK', y.config.version)"
    out = _run([PY, "-c", code], cwd=REPO)
    assert "OK 2023.02a" in out
