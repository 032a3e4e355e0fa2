"""Campaign 1 in the thesis's box of six walls (issue 8: the strain paths run on it as on the
periodic cell). A 300-particle box specimen (studies.campaign1.box, ~20 s) is made once and
cached under the system temporary folder (dem_study_tests/test_campaign1_box/); each path then runs one cycle."""
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from engine_ext import state_io
from studies import campaign1 as c1
from studies.campaign1 import box
from studies.campaign1.paths import deformation_formula
from studies.specimen import SpecimenCache

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path(tempfile.gettempdir()) / "dem_study_tests" / "test_campaign1_box" / "specimens"   # never the checkout
N, SEED = 300, 3


def _read(outdir):
    lines = [ln for ln in open(outdir / "timeseries.csv") if not ln.startswith("#")]
    names = lines[0].strip().split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return {n: rows[:, k] for k, n in enumerate(names)}, [ln for ln in open(outdir / "timeseries.csv")
                                                          if ln.startswith("#")]


@pytest.fixture(scope="module")
def box_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("box")
    runs = {}
    for key in ("SHV", "Love_AR1", "Rayleigh_RSN1"):
        cfg = c1.run_config(key, 0.79, "quick", n=N, seed=SEED, cycles=1.0, outputs_per_cycle=16,
                            cache_dir=str(CACHE), boundary="box")
        c1.run_path(cfg, out, figures=False, quiet=True)
        runs[key] = (cfg, out / cfg["label"])
    return runs


def test_box_runs_paths_with_both_stresses_and_an_exact_volume(box_runs):
    """On the box of six cell-face walls, one cycle of SHV, Love AR = 1 and Rayleigh RSN = 1: the
    output holds the wall-force stress and the inner cube's Love-Weber stress (named, with units);
    the box volume follows det F = 1 to 1e-12 at every output; the cell is F(t) H0 to 1e-12 at the
    end; at these quasi-static rates the wall-force mean stress equals the Love-Weber mean stress
    of all contacts within 1 % of p'0 (equilibrium). The inner cube's mean stress (a few dozen
    particles) is a sample, not a bound: over 300-particle specimens of seeds 3-6, made by two
    builds, it was 7-93 % off p'. What holds exactly is that its terms, each a compressive contact
    force times its arm, are a subset of the whole box's, all positive in the trace: so
    0 < p_cube V_cube <= p' V, with V_cube = V / 8."""
    for key, (cfg, outdir) in box_runs.items():
        cols, header = _read(outdir)
        for name in ("p_wall_kPa", "szz_wall_kPa", "p_cube_kPa", "sxy_cube_kPa", "n_cube", "box_volume_rel"):
            assert name in cols, (key, name)
            assert any(ln.startswith(f"#   {name} [") for ln in header), name
        assert np.abs(cols["box_volume_rel"]).max() < 1e-12
        p0 = cols["p_kPa"][0]
        assert np.abs(cols["p_wall_kPa"] - cols["p_kPa"]).max() < 0.01 * p0
        assert cols["p_cube_kPa"].min() > 0 and cols["n_cube"].min() > 10
        assert (cols["p_cube_kPa"] <= 8.0 * cols["p_kPa"] * (1 + 1e-9)).all()
        st = state_io.load(outdir / "final_state.npz")[0]
        assert len(st["wall_spec"]) == 6 and set(st["wall_spec"][:, 0]) == {1.0}  # six cell faces
        spec = json.load(open(outdir / "summary.json"))
        assert spec["boundary"] == "six_walls" and spec["box"]["max_abs_box_volume_rel"] < 1e-12
        # the inner cube's e by particle centres, as the summary gives it, from the final state's box
        assert spec["e_interior"] > 0 and 0 < spec["n_interior"] < N and spec["e_global"] == spec["e_specimen"]
        F = deformation_formula(cfg["amplitudes"], cfg["frequency_hz"], cfg["ramp_cycles"], float(st["time_s"]))
        H_start = np.asarray(box.box_specimen(N, SEED, SpecimenCache.at(CACHE))[2]["cell_H_m"])
        assert np.abs(np.asarray(st["cell_H_m"]) - F @ H_start).max() < 1e-12 * np.abs(H_start).max()


def test_box_specimen_is_a_walled_specimen_file(box_runs):
    """The box specimen is a dem-specimen file: not periodic, six axis-aligned walls at the box
    faces, p' = 100 kPa (0.2 %), with an exact engine state that restores its six cell faces."""
    path, spec, state = box.box_specimen(N, SEED, SpecimenCache.at(CACHE))
    assert tuple(spec.periodic) == (False, False, False) and len(spec.walls) == 6
    H = spec.cell_H_m
    for w in spec.walls:
        assert w["position_m"] in (0.0, H[w["axis"], w["axis"]]) and w["name"] == "cell_face"
    assert np.trace(spec.stress_Pa) / 3 == pytest.approx(1e5, rel=2e-3)
    sim = c1.make_simulation(spec, state)
    assert sim.n_walls == 6 and sim.periodic == (False, False, False)
    assert sim.volume_m3 == pytest.approx(np.linalg.det(H), rel=1e-15)


def test_box_rows_carry_the_cube9_stress_the_dissipation_and_the_delivered_F(box_runs):
    """Issue 27's box columns: the 9/10 cube's stress is compressive; the contact dissipation
    starts at 0 and never falls; the energy balances (walls' work = dissipation + change of
    elastic and kinetic energy, within 2 % of the work); the delivered F starts at I; and NDE
    recomputed from the sampled whole-box stress and the nominal F (studies.campaign1.delivered.
    nde_from_rows, the trapezoid on 16 outputs a cycle) is the engine's per-step accumulator
    within 5 % of its final value."""
    from studies.campaign1 import box_report, delivered
    for key, (cfg, outdir) in box_runs.items():
        cols, _ = _read(outdir)
        assert cols["p_cube9_kPa"].min() > 0
        D = cols["dissipated_J_m3"]
        assert D[0] == 0.0 and np.all(np.diff(D) >= 0) and D[-1] > 0
        en = json.load(open(outdir / "summary.json"))["energy_J"]
        d = {k: en["end"][k] - en["start"][k] for k in en["end"]}
        W = d["boundary_work_J"]
        lost = d["dissipated_normal_J"] + d["dissipated_sliding_J"] + d["dissipated_rolling_J"]
        assert abs(W - lost - d["elastic_J"] - d["kinetic_J"]) < 0.02 * abs(W), (key, d)
        Fd0 = np.array([[cols[f"Fdel_{i}{j}"][0] for j in range(3)] for i in range(3)])
        assert np.array_equal(Fd0, np.eye(3))
        c = box_report.read_series(outdir / "timeseries.csv")
        nde = delivered.nde_from_rows(c["t_s"], box_report._tensor(c, "s", "_kPa"), box_report.nominal_F(c),
                                      float(c["p_kPa"][0]))
        assert abs(nde[-1] - c["NDE"][-1]) < 0.05 * abs(c["NDE"][-1]), (key, nde[-1], c["NDE"][-1])


def test_seed_rows_give_each_seeds_path_ratio_and_its_bound():
    """Per seed: N_L(SHV) / N_L(RSN 0) from the longest SHV run, by the engine's stop and by the
    cube's 1 kPa; a seed whose SHV did not liquefy gives a lower bound, and a seed without both
    paths gives no row."""
    from studies.campaign1 import box_report

    def run(seed, path, liq, cycles, cube):
        return dict(boundary="six_walls", size="quick", seed=seed, path=path, liquefied=liq, cycles_run=cycles,
                    cycles_to_liquefaction=cycles if liq else None, cycle_cube_below_1kPa=cube)
    rep = dict(specimens={"quick_e0.79": dict(p_cube_kPa=98.7, K0_cube=0.53),
                          "quick_e0.79_s1": dict(p_cube_kPa=70.2, K0_cube=0.54)},
               runs=[run(0, "SHV", False, 100.0, None), run(0, "SHV", True, 156.0, 145.0),
                     run(0, "Rayleigh_RSN0", True, 42.0, 32.0),
                     run(1, "SHV", False, 100.0, None), run(1, "Rayleigh_RSN0", True, 40.0, 25.0),
                     run(2, "SHV", True, 50.0, 45.0)])
    rows = {r["seed"]: r for r in box_report.seed_rows(rep)}
    assert sorted(rows) == [0, 1]
    assert rows[0]["ratio_engine"] == pytest.approx(156.0 / 42.0, rel=1e-12)
    assert rows[0]["ratio_cube"] == pytest.approx(145.0 / 32.0, rel=1e-12) and rows[0]["bound"] == "exact"
    assert rows[1]["ratio_engine"] == pytest.approx(100.0 / 40.0, rel=1e-12) and rows[1]["bound"].startswith("lower")
    assert rows[1]["ratio_cube"] == pytest.approx(100.0 / 25.0, rel=1e-12) and rows[1]["p_cube0_kPa"] == 70.2
