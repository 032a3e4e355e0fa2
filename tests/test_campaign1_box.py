"""Campaign 1 in the thesis's box of six walls (issue 8: the strain paths run on it as on the
periodic cell). A 300-particle box specimen (studies.campaign1.box, ~20 s) is made once and
cached under results/tmp/test_campaign1_box/ (git-ignored); each path then runs one cycle."""
import json
from pathlib import Path

import numpy as np
import pytest

from engine_ext import state_io
from studies import campaign1 as c1
from studies.campaign1 import box
from studies.campaign1.paths import deformation_formula
from studies.specimen import SpecimenCache

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "results" / "tmp" / "test_campaign1_box" / "specimens"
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
