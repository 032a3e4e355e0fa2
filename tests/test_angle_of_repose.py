"""The angle-of-repose scene (studies/repose, studies/angle_of_repose.py): the heap measure on
heaps of known angle, the calibration's interpolation, refused input, and miniature runs of the
real scene (engine cylinder and base plate under gravity) that end at rest with the weight on
the base, resume bit for bit, and run from YADE's interpreter."""
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studies.repose import config, report
from studies.repose.measures import angle_of_repose, heap_profile
from studies.repose.run import run_scene

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "studies" / "angle_of_repose.py"
MINI = dict(n=400, cylinder_ratio=7.0)      # 400 particles in a 7-d cylinder: about 10 s a run


def cone_heap(angle_deg, r=0.2e-3, reach=6e-3, seed=0):
    """Spheres whose tops lie on the cone z = h0 - rho tan(angle), on a jittered grid, with three
    layers beneath the surface ones."""
    rng = np.random.default_rng(seed)
    t = math.tan(math.radians(angle_deg))
    h0 = reach * t
    g = np.arange(-reach, reach + 1e-12, 2 * r)
    X, Y = np.meshgrid(g, g)
    xy = np.c_[X.ravel(), Y.ravel()] + rng.uniform(-0.3 * r, 0.3 * r, (X.size, 2))
    rho = np.hypot(*xy.T)
    xy, rho = xy[rho < reach], rho[rho < reach]
    surf = h0 - rho * t - r
    pts = [np.c_[xy, surf - k * 2 * r] for k in range(4)]
    x = np.vstack(pts)
    x = x[x[:, 2] >= r]
    return x, np.full(len(x), r)


@pytest.mark.parametrize("angle", [20.0, 31.0, 40.0])
def test_heap_measure_recovers_the_angle_of_a_cone(angle):
    """30 bins, 3 trimmed at each end, 8 sectors: the fitted angle is within 0.5 deg of the cone's,
    and its fit error and azimuthal spread are below 0.5 deg on a smooth cone."""
    x, r = cone_heap(angle)
    prof = heap_profile(x, r, (0.0, 0.0), n_bins=30, n_sectors=8, toe_quantile=0.99)
    fit = angle_of_repose(prof, trim_bins=3)
    assert abs(fit["angle_deg"] - angle) < 0.5, fit["angle_deg"]
    assert fit["angle_fit_error_deg"] < 0.5 and fit["angle_azimuthal_spread_deg"] < 0.5


def test_calibration_interpolates_inside_the_bracket():
    """On a sweep 20, 26, 32 deg at mu_r 0, 0.2, 0.4, the target 30.9 deg lies in [0.2, 0.4]:
    mu_r = 0.2 + (30.9 - 26) / ((32 - 26) / 0.2); the uncertainty is sigma / slope."""
    table = {0.0: dict(mean=20.0, seed_std=None, fit_error=0.3, spread=1.0),
             0.2: dict(mean=26.0, seed_std=0.6, fit_error=0.3, spread=1.0),
             0.4: dict(mean=32.0, seed_std=None, fit_error=0.3, spread=1.0)}
    cal = report.calibration(table, 30.9)
    assert cal["bracket"] == [0.2, 0.4]
    assert abs(cal["mu_rolling"] - (0.2 + 4.9 / 30.0)) < 1e-12
    assert abs(cal["uncertainty"] - 0.6 / 30.0) < 1e-12
    assert report.calibration(table, 40.0)["mu_rolling"] is None


@pytest.mark.parametrize("kw, name", [(dict(mu_rolling=-0.1), "mu_rolling"), (dict(mu_rolling=1.5), "mu_rolling"),
                                      (dict(campaign=4), "campaign"), (dict(cylinder_ratio=2.0), "cylinder_ratio"),
                                      (dict(stiffness_number=10.0), "stiffness_number"),
                                      (dict(lift_speed_m_per_s=0.0), "lift_speed_m_per_s"), (dict(n=10), "n")])
def test_bad_input_is_refused_naming_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        config.run_config(**kw)


def test_cli_refusal_is_one_line_with_status_2(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--mu-rolling", "1.5", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "mu_rolling" in lines[0] and "[0, 1]" in lines[0]
    r = subprocess.run([sys.executable, str(SCRIPT), "--calibrate", "--target-deg", "95", "--sweep", "0.3",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "target_deg" in r.stderr and not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def mini_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repose")
    cfg = config.run_config(mu_rolling=0.35, **MINI)
    return cfg, out, run_scene(cfg, out, quiet=True, figures=True)


def test_the_heap_ends_at_rest_with_its_weight_on_the_base(mini_run):
    """The run stops once the kinetic energy is below 1e-4 of its peak since the lift; the
    cylinder then carries nothing and the base carries the fill's weight within 0.5 %; at rest
    overlaps are below 1 % of d, and below 5 % in the drop's impacts (the quick stiffness is a
    rigid-limit one); the angle is a heap's."""
    cfg, out, s = mini_run
    assert s["stop"] == "at_rest" and s["kinetic_energy_ratio_at_measure"] < 1e-4
    assert abs(s["weight_on_base_rel"] - 1.0) < 5e-3
    assert s["max_overlap_ratio_final"] < 0.01 and s["max_overlap_ratio_run"] < 0.05
    assert 10.0 < s["angle_deg"] < 50.0
    for key in ("angle_deg", "angle_fit_error_deg", "angle_azimuthal_spread_deg", "mu", "mu_rolling",
                "n_particles", "kinetic_energy_ratio_at_measure", "wall_time_s"):
        assert s[key] is not None, key
    run_dir = out / cfg["label"]
    for f in ("timeseries.csv", "profile.csv", "heap.vtk", "heap_profile.png", "heap.png", "README.md"):
        assert (run_dir / f).stat().st_size > 0, f
    assert json.loads((run_dir / "summary.json").read_text())["parameters"]["seed"] == 0


def test_without_rolling_resistance_no_heap_stands(mini_run, tmp_path):
    """mu_r = 0 on the same fill: monosized spheres on a flat plate keep rolling, the heap spreads
    to about one layer (top below 2 d, angle below 5 deg) and never comes to rest within the cap,
    while mu_r = 0.35 stands at more than 15 deg (as Zhou et al. 1999, Physica A 269:536, found:
    no stable pile of spheres without rolling friction)."""
    cfg35, _, s35 = mini_run
    s0 = run_scene(config.run_config(mu_rolling=0.0, **MINI), tmp_path, quiet=True, figures=False)
    d = cfg35["diameter_m"]
    assert s0["heap_height_m"] < 2.0 * d and abs(s0["angle_deg"]) < 5.0, (s0["heap_height_m"] / d, s0["angle_deg"])
    assert s0["stop"] == "rest_time_limit" and not s0["at_rest"]
    assert s35["angle_deg"] > 15.0 and s35["heap_height_m"] > 3 * d


def test_a_stopped_run_resumes_bit_for_bit(mini_run, tmp_path):
    """A run stopped by its wall-clock limit (checkpoint kept) and run again ends with the same
    particle positions, bit for bit, as the uninterrupted run."""
    cfg, out, _ = mini_run
    stopped = config.run_config(mu_rolling=0.35, max_wall_s=2.0, **MINI)
    s = run_scene(stopped, tmp_path, quiet=True, figures=False)
    assert s["stop"] == "max_wall_time" and s["angle_deg"] is None
    assert (tmp_path / cfg["label"] / "checkpoint.npz").exists()
    s2 = run_scene(config.run_config(mu_rolling=0.35, **MINI), tmp_path, quiet=True, figures=False)
    assert s2["stop"] == "at_rest"
    from engine_ext import state_io
    a = state_io.load(out / cfg["label"] / "final_state.npz")[0]
    b = state_io.load(tmp_path / cfg["label"] / "final_state.npz")[0]
    assert np.array_equal(np.asarray(a["positions_m"]), np.asarray(b["positions_m"]))
    assert s2["angle_deg"] == mini_run[2]["angle_deg"]


@pytest.mark.skipif(shutil.which("yade") is None, reason="YADE is not installed")
def test_runs_from_yades_interpreter_and_reports(tmp_path):
    """`yade -n -x studies/angle_of_repose.py` runs the scene; `--report` then tabulates it."""
    r = subprocess.run(["yade", "-n", "-x", str(SCRIPT), "--n", "200", "--cylinder-ratio", "6", "--out",
                        str(tmp_path), "--quiet", "--no-figures"], capture_output=True, text=True, timeout=600,
                       cwd=str(ROOT))
    assert r.returncode == 0, r.stderr[-2000:]
    s = json.loads(next(tmp_path.glob("*/summary.json")).read_text())
    assert s["stop"] in ("at_rest", "rest_time_limit") and s["n_particles"] == 200
    r = subprocess.run([sys.executable, str(SCRIPT), "--report", "--out", str(tmp_path), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "| 1 | 0.35 | 30.9 |" in (tmp_path / "README.md").read_text()
