"""The thesis-way box specimen (studies.campaign1.thesis_specimen), the delivered strain
(studies.campaign1.delivered) and NDE from samples: refusals, exact fits and a real small
preparation."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import engine_ext as ee
from studies.campaign1 import box, delivered
from studies.campaign1 import thesis_specimen as T
from studies.campaign1.config import CAMPAIGN as C
from studies.campaign1.paths import path_amplitudes


def test_counts_scale_with_volume():
    assert T.thesis_count(0.79, "reference") == 16672
    assert T.thesis_count(0.75, "reference") == 17053
    # half the edge: an eighth of the count, so that the whole-box e is the thesis's
    n = T.thesis_count(0.79, "quick")
    assert n == round(16672 / 8)
    phi = n * math.pi / 6 * C.diameter_m ** 3 / T.QUICK_EDGE_M ** 3
    assert abs((1 / phi - 1) - 0.79) < 2e-3


@pytest.mark.parametrize("kw, word", [
    (dict(size="quick", e_label=0.79, mu_rolling_compaction=1.5), "mu_rolling_compaction"),
    (dict(size="quick", e_label=0.79, mu_rolling_compaction=0.2, n=5000), "n = 5000"),
    (dict(size="huge", e_label=0.79, mu_rolling_compaction=0.2), "size"),
    (dict(size="quick", e_label=0.6, mu_rolling_compaction=0.2), "e = 0.6"),
])
def test_refusals_name_the_parameter(kw, word):
    with pytest.raises(T.PreparationError) as exc:
        T.recipe(**kw)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def test_box_under_six_diameters_is_refused():
    rc = T.Recipe("quick", 0.79, 100, 5.5 * C.diameter_m, 0.2)
    with pytest.raises(T.PreparationError, match="must be >= 6 d"):
        T.check(rc)


def test_cli_refusal_is_one_line_exit_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "studies.campaign1.thesis_search", "--trial", "--size", "quick",
                        "--e", "0.79", "--mu-rolling-compaction", "2", "--cache", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "mu_rolling_compaction" in r.stderr
    assert "Traceback" not in r.stderr and not any(tmp_path.iterdir())


def test_affine_fit_recovers_a_map_exactly():
    rng = np.random.default_rng(3)
    X0 = rng.random((300, 3))
    G = np.array([[0.01, 0.0, 0.004], [0.007, -0.002, 0.003], [0.0, 0.0, -0.008]])
    X = X0 + (X0 - X0.mean(0)) @ G.T + np.array([1.0, -2.0, 0.5])
    assert np.allclose(delivered.affine_fit(X0, X), G, atol=1e-12)


def test_ratios_are_slopes_of_delivered_against_imposed():
    imp = [dict(exx=0.0, eyy=0.0, ezz=0.0, gxy=0.0, gyz=a, gzx=0.0) for a in np.sin(np.linspace(0, 6.28, 20)) * 0.01]
    dlv = [dict(d, gyz=0.6 * d["gyz"], gxy=0.0001) for d in imp]
    r = delivered.ratios(imp, dlv)
    assert abs(r["gyz"] - 0.6) < 1e-12 and abs(r["gamma_ratio"] - 0.6) < 1e-12
    assert r["eps_ratio"] is None and "gxy" in r["delivered_off_path"]


def test_nde_from_rows_is_stress_times_strain():
    """Constant shear stress tau against simple shear to gamma: W = tau gamma (sign:
    compression-positive stress with the compression-positive strain increment)."""
    n = 50
    g = np.linspace(0.0, 0.01, n)
    F = np.tile(np.eye(3), (n, 1, 1))
    F[:, 1, 0] = g
    sig = np.zeros((n, 3, 3))
    sig[:, 0, 1] = sig[:, 1, 0] = -20.0          # kPa: compression-positive, so a shear resisting +gamma
    nde = delivered.nde_from_rows(np.arange(n), sig, F, 100.0)
    assert abs(nde[-1] - 20.0 * 0.01 / 100.0) < 1e-6
    # isotropic pressure against an isochoric path does no work
    sig = np.tile(np.eye(3) * 100.0, (n, 1, 1))
    assert abs(delivered.nde_from_rows(np.arange(n), sig, F, 100.0)[-1]) < 1e-6


@pytest.mark.parametrize("key", ["SHV", "Rayleigh_RSN1", "Love_AR1"])
def test_periodic_cell_carries_a_gas_exactly(key):
    """Particles that touch nothing follow a periodic cell's F exactly: delivered/imposed is 1
    to round-off on every path component and nothing appears off the path (this checks the
    unwrapping through fractional coordinates and the fit, over a whole cycle)."""
    from studies.specimen import prepare
    x, r, H = prepare.random_cloud(400, np.full(400, C.diameter_m / 2), solid_fraction=0.05, seed=4)
    sim = ee.simulation(x, r, H, material=C.material(), options=ee.options(rolling=True))
    res, _ = delivered.measure(sim, path_amplitudes(key), 240.0, cycles=1, samples_per_cycle=16)
    d = res["cube9"]["1"]
    for k in d["imposed_amplitude"]:
        assert abs(d[k] - 1.0) < 1e-9, (k, d[k])
    assert max(d["delivered_off_path"].values()) < 1e-12
    assert d["n_particles"] > 250


def test_box_amplitude_that_crosses_centres_is_refused():
    H = np.eye(3) * 12.5 * C.diameter_m
    amp = dict(eps=0.0, gxy=0.0, gyz=0.01, gzx=0.0)
    assert box.check_amplitudes(H, amp, 240.0, C.diameter_m) > 12.0
    with pytest.raises(ValueError, match="eps = 0.8.*>= 6 d"):
        box.check_amplitudes(H, dict(amp, eps=0.8, gyz=0.0), 240.0, C.diameter_m)


@pytest.fixture(scope="module")
def small_trial(tmp_path_factory):
    """One real preparation of a 7 d box (about 20 s), logged as a search trial in a temporary
    cache: (recipe, simulation, record, cache)."""
    from studies.campaign1 import thesis_search as TS
    n = int(round(0.5 * (7 * C.diameter_m) ** 3 / (math.pi / 6 * C.diameter_m ** 3)))   # whole-box phi = 0.5
    rc = T.check(T.Recipe("quick", 0.79, n, 7 * C.diameter_m, 0.3, wall_speed_factor=200.0, seed=2))
    cache = tmp_path_factory.mktemp("thesis_way")
    sim, rec = TS.prepare_trial(rc, cache, quiet=True)
    return rc, sim, rec, cache


def test_a_small_thesis_way_preparation(small_trial):
    """A 7 d box poured, compacted and relaxed: the cube is exactly L, the gravity is off, mu_r
    is back at 0.35, and the count sets e."""
    rc, sim, rec, _ = small_trial
    n = rc.n
    H = np.asarray(sim.cell_H_m)
    assert np.allclose(np.diag(H), rc.edge_m, rtol=1e-12, atol=0)
    e_box = H[0, 0] ** 3 / (n * math.pi / 6 * C.diameter_m ** 3) - 1
    assert abs(e_box - 1.0) < 0.01          # the count was rounded from a whole-box e of 1
    assert rec["phase"] == "done" and rec["pour"]["bed_top_m"] > rc.edge_m
    assert np.allclose(sim.get_state()["gravity_m_per_s2"], 0.0)
    assert sim.material.mu_rolling == pytest.approx(C.mu_rolling)
    from studies.campaign1 import box_state
    rg = box_state.regions(sim)
    assert rg["box"]["n"] == n and rg["cube"]["n"] + rg["wall_layers"]["n"] == n
    assert abs(rg["box"]["e"] - e_box) < 1e-12
    # the wall layers are looser than the box as a whole, which is looser than the cube (by centres)
    assert rg["wall_layers"]["e"] > rg["box"]["e"] > rg["cube"]["e"]


def test_a_kept_trial_is_a_specimen_labelled_by_its_seed(small_trial):
    """Another realisation of a recipe (--trial --keep): the trial's state becomes a specimen
    file whose index label carries the seed, beside (never over) seed 0's bare label, and the
    file holds the trial's spheres and cube stress."""
    from studies import specimen as S
    from studies.campaign1 import thesis_search as TS
    assert TS.specimen_label(0.79) == "e0.79" and TS.specimen_label(0.79, None, 2) == "e0.79_s2"
    assert TS.specimen_label(0.75, 0.0, 1) == "e0.75_count_mur0_s1"
    rc, _, logged, tmp_path = small_trial
    n = rc.n
    rec = TS.run_trial(rc, tmp_path, quiet=True, need_state=True)        # read back from the log, not run again
    assert rec["p_cube_kPa"] == logged["p_cube_kPa"]
    path = TS.keep_trial(rec, [rec], "none (held)", TS.specimen_label(0.79, None, rc.seed), tmp_path, quiet=True)
    idx = TS.index(tmp_path, "quick")
    assert list(idx) == ["e0.79_s2"] and idx["e0.79_s2"]["file"] == path.name
    assert idx["e0.79_s2"]["p_cube_kPa"] == rec["p_cube_kPa"]
    assert len(S.load_simulation(path, threads=1).radii_m) == n
    kept = json.loads(path.with_suffix(".report.json").read_text())
    assert kept["search"]["knob"] == "none (held)" and len(kept["search"]["trials"]) == 1
    r = subprocess.run([sys.executable, "-m", "studies.campaign1.thesis_search", "--keep", "--cache", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "keep" in r.stderr


def test_count_guess_from_the_lid_trajectory():
    """The lid passed 100 kPa at H = 1.02 L (log-linear between records): the same whole-box
    solid fraction in the cube L needs n L / H_100 spheres."""
    from studies.campaign1 import thesis_search
    L, n = 5e-3, 2000
    tr = [[1.05 * L, 1.0], [1.03 * L, 50.0], [1.01 * L, 200.0], [1.00 * L, 400.0]]
    H100 = 1.03 * L + (math.log(100) - math.log(50)) * (0.02 * -L) / (math.log(200) - math.log(50))
    rec = dict(recipe=dict(edge_m=L, n=n), compaction=dict(trajectory_H_m_p_cube_kPa=tr))
    assert thesis_search._count_at_target(rec) == int(round(n * L / H100))
    assert thesis_search._count_at_target(dict(rec, compaction=dict(trajectory_H_m_p_cube_kPa=tr[:1]))) is None


def test_search_refuses_an_unreachable_target_with_the_bracket():
    from studies.campaign1 import thesis_search
    done = [dict(recipe=dict(mu_rolling_compaction=0.0), p_cube_kPa=315.0),
            dict(recipe=dict(mu_rolling_compaction=0.1), p_cube_kPa=832.0)]
    assert thesis_search._next_points(done, 1) == []          # the dense end is above: nothing reaches it
    done[0]["p_cube_kPa"] = 50.0
    m = thesis_search._next_points(done, 1)[0]
    assert 0.0 < m < 0.1


def test_search_names_its_resolution_when_p_is_not_monotonic(monkeypatch):
    """p'(mu_r,c) that jumps from 80 to 120 kPa at 0.0065 (as the reference trials scatter): the
    bracket narrows until its next point is within MIN_STEP of a trial, and the refusal says so in
    one line, naming --min-step and --max-trials, not 'not reachable'."""
    from studies.campaign1 import thesis_search as TS
    p = lambda m: 42.7 if m == 0 else (80.0 if m < 0.0065 else 120.0)          # noqa: E731
    monkeypatch.setattr(TS, "_trials", lambda rcs, *a: [dict(recipe=dict(mu_rolling_compaction=rc.mu_rolling_compaction),
                                                            p_cube_kPa=p(rc.mu_rolling_compaction)) for rc in rcs])
    with pytest.raises(TS.T.PreparationError) as exc:
        TS.search("quick", 0.79, workers=1)
    msg = str(exc.value)
    assert "min_step" in msg and "--max-trials" in msg and "not reachable" not in msg and "\n" not in msg


def test_reference_mode_defaults_to_the_thesis_way_box(tmp_path):
    """The reference setting runs the thesis's own box and specimen by default; quick mode and a
    --specimen FILE keep theirs; without the specimen made, the run is refused with one line that
    names the command that makes it."""
    from studies import campaign1 as c1
    from studies.campaign1.specimens import run_specimen
    cfg = c1.run_config("SHV", 0.75, "reference", cache_dir=str(tmp_path))
    assert cfg["boundary"] == "thesis_way" and cfg["label"] == "SHV_e0.75_thesis_way"
    assert c1.run_config("SHV", 0.75, "quick")["boundary"] == "periodic"
    assert c1.run_config("SHV", 0.75, "reference", specimen="x.npz")["boundary"] == "periodic"
    with pytest.raises(ValueError, match="thesis_way.*takes its own"):
        c1.run_config("SHV", 0.75, "reference", specimen="x.npz", boundary="thesis_way")
    with pytest.raises(ValueError) as exc:
        run_specimen(cfg, quiet=True)
    msg = str(exc.value)
    assert "thesis_search --size reference --e 0.75" in msg and "\n" not in msg


def test_k0_twin_servos_reach_the_target_k0_at_p100():
    """The K0-matched twin's two servos in turn end with sigma_z and p' both within 1 % of their
    targets, so K0 = (3 p' / sigma_z - 1) / 2 is within 0.02 of the target; e moves little."""
    from studies.specimen import prepare
    from studies.campaign1 import k0_twin
    sim, _ = prepare.make_specimen(n=300, diameter_m=C.diameter_m, young_Pa=C.young_Pa, density_kg_m3=C.density_kg_m3,
                                   mu=C.mu, mu_rolling=C.mu_rolling, seed=3, quiet=True)
    before = k0_twin.stress_state(sim)
    target = round(before["K0"] - 0.1, 3)
    res = k0_twin.match_k0(sim, target, quiet=True)
    st = k0_twin.stress_state(sim)
    assert res["converged"]
    assert abs(st["p_kPa"] - 100.0) < 1.0 and abs(st["K0"] - target) < 0.02, (before, st)
    assert abs(st["e"] - before["e"]) < 0.02
    with pytest.raises(ValueError, match="K0_target"):
        k0_twin.match_k0(sim, 0.05)
