"""studies.specimen: K0-consolidated specimens at a target void ratio, saved and restored.

One 300-particle campaign-1 specimen at e = 0.79 is searched for once per session (about
10 s: three trials from one cached cloud), in a temporary trial cache, so the test never
depends on results/ in the checkout. Tolerances: p' within the K0 hold's stress tolerance
(0.2 %); e within the production tolerance +-0.005 (met at n = 300 for this seed; the search
itself is tested on a synthetic e(k) below, including the refusals at the measured ends).
"""
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from studies import specimen as S
from studies.specimen import SpecimenCache
from studies.specimen.format import SpecimenFileError, load_specimen

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"
N = 300
E_TARGET = 0.79


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A cache of its own: specimens in DIR/results, trials in DIR/trials and DIR/states (the
    folders STUDIES_SPECIMEN_CACHE=DIR gives the command line)."""
    d = tmp_path_factory.mktemp("specimen_cache")
    return SpecimenCache(d / "results", d / "trials", d / "states")


@pytest.fixture(scope="module")
def built(cache, tmp_path_factory):
    out = tmp_path_factory.mktemp("specimen") / "c1_e0.79_n300.npz"
    rep = S.build(1, E_TARGET, N, out, report=str(out.with_suffix(".report.json")), seed=0, quiet=True, cache=cache)
    return out, rep


def test_consolidation_reaches_target_stress_and_void_ratio(built):
    out, rep = built
    assert rep["n_particles"] == N
    assert abs(rep["p_kPa"] - 100.0) / 100.0 <= S.DEFAULT_PROCEDURE.hold_stress_tolerance
    assert abs(rep["e"] - E_TARGET) <= 0.005
    assert rep["unbalanced_force_ratio"] < S.DEFAULT_PROCEDURE.hold_unbalanced_tolerance
    assert rep["compaction"]["converged"]
    # K0: lateral strain zero -> the cell stays a rectangular box with equal x and y sides
    H = np.array(rep["cell_H_m"])
    assert np.all(H[~np.eye(3, dtype=bool)] == 0) and H[0, 0] == H[1, 1] and H[2, 2] < H[0, 0]
    spec = load_specimen(str(out))
    assert abs(spec.summary()["void_ratio"] - rep["e"]) < 1e-12
    assert abs(np.trace(spec.stress_Pa) / 3e3 - rep["p_kPa"]) < 1e-9  # compression-positive


def test_report_keys(built):
    out, rep = built
    js = json.loads(out.with_suffix(".report.json").read_text())
    for k in ("e", "K0", "p_kPa", "sigma_z_kPa", "Z", "Zm", "n_particles", "unbalanced_force_ratio",
              "unstable_particle_proportion", "fabric", "overlap", "inertial_number", "thesis", "trials"):
        assert k in js, k
    assert js["thesis"]["K0"] == 0.54 and js["thesis"]["n_particles"] == 16672
    assert 0 < js["fabric"]["Phi_d"] < 1 and len(js["fabric"]["principal_directions_columns"]) == 3
    assert js["inertial_number"]["I_final_servo"] < 1e-3
    assert js["Zm"] >= js["Z"] > 0 and 0 <= js["unstable_particle_proportion"] < 1
    assert 0 < js["overlap"]["mean_ratio"] <= js["overlap"]["max_ratio"] < 0.05
    assert js["K0"] == pytest.approx((js["sigma_x_kPa"] + js["sigma_y_kPa"]) / (2 * js["sigma_z_kPa"]))


def _run_and_snapshot(sim):
    sim.set_velocity_gradient(np.array([[0, 0, 0], [2.0, 0, 0], [0, 0, 0]]))  # simple shear gamma_xy
    sim.run(400)
    st = sim.get_state()
    return {k: np.asarray(st[k]).tobytes() for k in ("positions_m", "velocities_m_per_s", "spins_rad_per_s",
                                                     "pair_tangential_force_N", "pair_rolling_moment_Nm",
                                                     "stress_Pa", "cell_H_m")}


def test_format_round_trip_exact_engine_state(built, cache, tmp_path):
    sim0, info = S.make_specimen(1, E_TARGET, n=N, seed=0, cache=cache)  # from the trial cache: no new run
    assert info["new_trials"] == []
    path = tmp_path / "resume.npz"
    S.save_simulation(sim0, path, info["campaign"], parameters={"campaign": 1, "e_target": E_TARGET}, seed=0)
    spec = load_specimen(str(path))
    st = sim0.get_state()
    act = (st["pair_flags"] & 1) == 1
    assert len(spec.contacts) == int(act.sum()) > 0
    assert np.array_equal(spec.contacts.ft_N, st["pair_tangential_force_N"][act])
    assert spec.provenance["engine_state"]["file"] == "resume.engine_state.npz"
    assert spec.provenance["engine_version"].startswith("engine_ext")
    resumed = S.load_simulation(path)
    ref = _run_and_snapshot(sim0)          # the uninterrupted run
    got = _run_and_snapshot(resumed)       # the run resumed from the file
    assert ref == got                      # bitwise
    # without the sidecar: rebuilt from the specimen file alone (history matched by i, j, shift)
    approx = S.load_simulation(path, exact=False)
    sim1 = S.load_simulation(path)
    assert np.array_equal(approx.stress_Pa(), spec.stress_Pa)
    approx.run(100)
    sim1.run(100)
    assert np.allclose(approx.stress_Pa(), sim1.stress_Pa(), rtol=0, atol=1e-6 * 1e5)


def test_corrupted_files_detected_by_loader(built, tmp_path):
    out, _ = built
    sidecar = S.state_path_for(out)
    # 1. a damaged specimen
    bad = tmp_path / "bad.npz"
    data = bytearray(out.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    shutil.copy(sidecar, S.state_path_for(bad))
    with pytest.raises(SpecimenFileError):
        S.load_simulation(bad)
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(out.read_bytes()[:-100])
    with pytest.raises(SpecimenFileError):
        S.load_simulation(trunc)
    # 2. a damaged sidecar
    good = tmp_path / "good.npz"
    shutil.copy(out, good)
    sd = bytearray(sidecar.read_bytes())
    sd[len(sd) // 3] ^= 0x55
    S.state_path_for(good).write_bytes(bytes(sd))
    with pytest.raises(S.EngineStateError):
        S.load_simulation(good)
    # 3. a sidecar of another specimen
    sim = S.load_simulation(out)
    sim.run(10)
    other = tmp_path / "other.npz"
    S.save_simulation(sim, other, S.campaign(1))
    shutil.copy(S.state_path_for(other), S.state_path_for(good))
    with pytest.raises(S.EngineStateError, match="another specimen"):
        S.load_simulation(good)
    # 4. missing: refused unless asked to rebuild from the specimen alone
    os.unlink(S.state_path_for(good))
    with pytest.raises(S.EngineStateError):
        S.load_simulation(good)
    assert S.load_simulation(good, exact=False).n_particles == N


def test_search_and_refusals_on_synthetic_curve():
    calls = []

    def evaluate(k):  # monotone, saturating like the measured e(k)
        calls.append(k)
        e = 0.566 + 0.16 * min(k, 1.0) + (0.09 * (1 - np.exp(-(k - 1.0) / 0.15)) if k > 1 else 0.0)
        return {"knob": k, "e": float(e), "converged": True}

    prior = S.PRIOR_KNOB_E[(1, False)]
    k, rec = S.search_knob(0.79, evaluate, {}, prior, tol=0.001)
    assert abs(rec["e"] - 0.79) <= 0.001 and len(calls) <= 5
    calls.clear()
    k, rec = S.search_knob(0.60, evaluate, {}, prior, tol=0.001)
    assert abs(rec["e"] - 0.60) <= 0.001 and k < 1
    with pytest.raises(S.TargetUnreachable, match=r"looser.*0\.8159"):
        S.search_knob(0.83, evaluate, {}, prior)
    with pytest.raises(S.TargetUnreachable, match=r"denser.*frictionless.*0\.5660"):
        S.search_knob(0.55, evaluate, {}, [(0.0, 0.58), (1.0, 0.7), (2.0, 0.8)])


def test_search_does_not_depend_on_other_trials_in_the_cache():
    """The knobs a search visits, and the one it picks, are the same whatever trials the cache
    already holds (here: all those of a search for another e); a held trial that the search
    visits is taken from the cache, not run again."""
    def curve(k):
        return 0.566 + 0.16 * min(k, 1.0) + (0.09 * (1 - np.exp(-(k - 1.0) / 0.15)) if k > 1 else 0.0)

    def search(e, known):
        calls = []

        def evaluate(k):
            calls.append(k)
            return {"knob": k, "e": float(curve(k)), "converged": True}
        k, rec = S.search_knob(e, evaluate, known, S.PRIOR_KNOB_E[(1, False)], tol=0.001)
        return k, calls
    k_alone, calls_alone = search(0.79, {})
    _, other = search(0.75, {})
    held = {round(k, 4): {"knob": k, "e": float(curve(k)), "converged": True} for k in other}
    held[round(calls_alone[0], 4)] = {"knob": calls_alone[0], "e": float(curve(calls_alone[0])), "converged": True}
    k_held, calls_held = search(0.79, held)
    assert k_held == k_alone
    assert calls_held == [k for k in calls_alone if round(k, 4) not in held]
    assert round(calls_alone[0], 4) not in [round(k, 4) for k in calls_held]


def test_quick_refusal_names_measured_range(cache):
    with pytest.raises(S.TargetUnreachable, match=r"denser than the frictionless jamming limit.*0\.566"):
        S.make_specimen(1, 0.50, n=N, cache=cache)
    with pytest.raises(S.TargetUnreachable, match=r"looser.*0\.81"):
        S.make_specimen(1, 0.95, n=N, cache=cache)


def test_cli_quick_and_vtk(built, cache, tmp_path):
    env = dict(os.environ, STUDIES_SPECIMEN_CACHE=str(cache.trial_logs.parent))
    out, rep = tmp_path / "cli.npz", tmp_path / "cli.json"
    r = subprocess.run([PY, "-m", "studies.specimen", "--campaign", "1", "--e", str(E_TARGET), "--n", str(N),
                        "--out", str(out), "--report", str(rep), "--seed", "0", "--quiet"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    js = json.loads(rep.read_text())
    assert js["e"] == pytest.approx(built[1]["e"], abs=0) and "K0 =" in r.stdout
    r = subprocess.run([PY, "-m", "studies.specimen", "--campaign", "1", "--e", "0.4", "--n", "300",
                        "--out", str(tmp_path / "x.npz")], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "refused" in r.stderr
    r = subprocess.run([PY, "-m", "studies.specimen", "vtk", str(out), str(tmp_path / "v")], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    from studies.interop.vtk_export import read_legacy_vtk
    v = read_legacy_vtk(str(tmp_path / "v_spheres.vtk"))
    assert len(v["points"]) == N
    # quick_specimen: made on first use under <cache>/quick, then returned without a rebuild
    p = S.quick_specimen(1, E_TARGET, n=N, seed=0, cache=cache)
    assert p.parent == cache.specimens / "quick" and p.is_file()
    mtime = p.stat().st_mtime_ns
    assert S.quick_specimen(1, E_TARGET, n=N, seed=0, cache=cache) == p and p.stat().st_mtime_ns == mtime


@pytest.mark.skipif(shutil.which("yade") is None, reason="YADE (yade executable) is not installed")
def test_yade_round_trip(built, tmp_path):
    out, _ = built
    r = subprocess.run([PY, "-m", "studies.specimen", "yade", str(out), str(tmp_path / "s.yade.gz")], cwd=REPO,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    js = json.loads(r.stdout[r.stdout.index("{"):])
    assert js["n_particles"] == N and js["n_yade_bodies"] == N
    assert js["positions_rel_diff"] <= 1e-12 and js["radii_rel_diff"] <= 1e-12 and js["cell_H_equal"]
    assert js["void_ratio_yade"] == pytest.approx(js["void_ratio_specimen"], rel=1e-12)
