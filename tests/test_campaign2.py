"""Campaign 2 (studies/campaign2, `studies/large_strain.py`): the walled specimen, undrained
simple shear by the bottom wall, the periodic variant, the measures and the refusals. Tiny
specimens (300 particles) keep it to about a minute."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import engine_ext as ee
from engine_ext import state_io
from studies import specimen as S
from studies.campaign2 import config as CF
from studies.campaign2 import measures as M
from studies.campaign2 import report
from studies.campaign2 import specimen as SP
from studies.campaign2.run import run_shear
from studies.core import parameters

ROOT = Path(__file__).resolve().parents[1]
N = 300          # tiny specimens at the named E = 1e8 variant (young_Pa=1e8): sqrt(10) x fewer steps


@pytest.fixture(scope="module")
def walled(tmp_path_factory):
    cache = tmp_path_factory.mktemp("c2spec")
    w = CF.SIZES["quick"]["width_m"] * (N / CF.SIZES["quick"]["n_particles"]) ** (1 / 3)
    p, spec, state = SP.walled_specimen(N, w, 1e8, 0, cache=cache, quiet=True)
    return p, spec


@pytest.fixture(scope="module")
def periodic(tmp_path_factory):
    cache = tmp_path_factory.mktemp("c2per")
    p, spec, state = SP.periodic_specimen(N, 1e8, 0, cache=cache, quiet=True)
    return p


def _rows(folder):
    lines = [l for l in (Path(folder) / "timeseries.csv").read_text().splitlines() if l and not l.startswith("#")]
    return np.array([[float(v) for v in l.split(",")] for l in lines[1:]])


def test_rate_limit_is_8_5_per_s_at_100_kPa():
    # Eq. 3.32 by hand: I = rate d sqrt(rho/p) = 2.5e-3
    by_hand = 2.5e-3 / (1.8e-3 * math.sqrt(2650.0 / 1e5))
    assert CF.rate_limit_per_s() == pytest.approx(by_hand, rel=1e-12)
    assert 8.4 < by_hand < 8.6


@pytest.mark.parametrize("amp", [0.0, -0.01, 2.0001])
def test_amplitude_out_of_range_is_refused(amp):
    with pytest.raises(ValueError, match=r"amplitude: must be in \(0, 2\]"):
        CF.run_config("cyclic", amplitude=amp, frequency_hz=1.0)


def test_rate_over_the_inertial_limit_is_refused_with_its_numbers():
    with pytest.raises(ValueError, match=r"rate: peak shear rate 12\.57 1/s gives I = 0\.0036.*8\.53"):
        CF.run_config("cyclic", amplitude=1.0, frequency_hz=2.0)
    cfg = CF.run_config("cyclic", amplitude=1.0, frequency_hz=2.0, allow_over_limit=True)
    assert cfg["over_limit"] and any("over the inertial limit" in n for n in cfg["notes"])
    # quick mode raises a small amplitude's frequency to half the limit, and says so
    q = CF.run_config("cyclic", amplitude=0.001)
    assert q["peak_rate_per_s"] == pytest.approx(0.5 * CF.rate_limit_per_s(), rel=1e-12)
    assert any("quick mode" in n for n in q["notes"])


def test_specimens_of_another_campaign_or_without_walls_are_refused(tmp_path):
    x = np.array([[i, j, k] for i in range(3) for j in range(3) for k in range(3)], float) * 2.2e-3 + 1.1e-3
    sim = ee.simulation(x, [0.9e-3] * len(x), np.eye(3) * 6.6e-3)
    p1 = S.save_simulation(sim, tmp_path / "c1.npz", parameters.campaign(1), parameters={"campaign": 1})
    with pytest.raises(ValueError, match="specimen: .* is a campaign-1 specimen"):
        SP.load_specimen_file(p1)
    p2 = S.save_simulation(sim, tmp_path / "c2p.npz", parameters.campaign(2), parameters={"campaign": 2})
    with pytest.raises(ValueError, match="specimen: .* has 0 walls"):
        SP.load_specimen_file(p2)


def test_the_walled_specimen_is_at_p0_in_its_cube(walled):
    p, spec = walled
    rec = spec.provenance["parameters"]
    assert rec["p_cube_Pa"] == pytest.approx(1e5, rel=0.012)        # the K0 loop's 1 % plus the g = 0 step
    assert rec["sigma_v_top_wall_Pa"] == pytest.approx(rec["sigma_v_bottom_wall_Pa"], rel=0.01)   # no gravity left
    assert 0.1 < rec["K0_cube"] < 1.0 and 0.4 < rec["e_global"] < 1.2


def test_walled_monotonic_shear_constant_volume_energy_and_no_slip(walled, tmp_path):
    cfg = CF.run_config("monotonic", gamma_max=0.03, specimen=walled[0], n=N, young_Pa=1e8)
    s = run_shear(cfg, tmp_path, quiet=True, figures=False)
    R = _rows(tmp_path / cfg["label"])
    C = M.COL
    assert s["volume_rel_change"] <= 1e-12                       # two held heights: the volume cannot change
    assert s["energy_error_rel_max"] < 5e-3                      # the balance closes with the walls' work
    assert R[-1, C["boundary_work_J"]] > 0                      # the driven wall does work on the specimen
    # gamma = wall displacement / height, set exactly from the programme u = rate t (not summed)
    assert R[-1, C["gamma"]] == pytest.approx(cfg["rate_per_s"] * R[-1, C["t_s"]], rel=1e-9)
    assert R[-1, C["gamma"]] == pytest.approx(0.03, rel=1e-4)    # the last output falls on a step
    assert R[4, C["tau_kPa"]] > 0 and R[4, C["tau_wall_kPa"]] > 0   # tau resists gamma > 0, cube and wall alike
    # no slip and no roll: a particle touching the bottom wall moves with it
    st, _, _ = state_io.load(tmp_path / cfg["label"] / "final_state.npz")
    sim = S.load_simulation(walled[0], exact=True)
    sim.set_state(st)
    wc = sim.wall_contacts()
    on_bottom = np.asarray(wc["particle"])[np.asarray(wc["wall"]) == SP.BOTTOM]
    v = np.asarray(sim.velocities_m_per_s)[on_bottom, 0]
    v_wall = cfg["rate_per_s"] * s["specimen"]["height_m"]
    assert len(on_bottom) > 5
    assert np.median(np.abs(v / v_wall - 1)) < 0.05


def test_killed_cyclic_run_resumes_bitwise(walled, tmp_path):
    cfg = CF.run_config("cyclic", amplitude=0.01, cycles=1.0, specimen=walled[0], n=N, young_Pa=1e8)
    run_shear(cfg, tmp_path / "a", quiet=True, figures=False)
    cut = dict(cfg, max_wall_s=0.5)
    s = run_shear(cut, tmp_path / "b", quiet=True, figures=False)
    assert s["stop"] == "max_wall_time"
    run_shear(cfg, tmp_path / "b", quiet=True, figures=False)
    a, b = (tmp_path / d / cfg["label"] for d in ("a", "b"))
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    sa, sb = state_io.load(a / "final_state.npz")[0], state_io.load(b / "final_state.npz")[0]
    assert sa["positions_m"].tobytes() == sb["positions_m"].tobytes()


def test_periodic_variant_shears_the_same_way(periodic, tmp_path):
    cfg = CF.run_config("monotonic", gamma_max=0.02, boundary="periodic", specimen=periodic, n=N, young_Pa=1e8)
    s = run_shear(cfg, tmp_path, quiet=True, figures=False)
    R = _rows(tmp_path / cfg["label"])
    assert s["volume_rel_change"] < 1e-12
    assert R[-1, M.COL["gamma"]] == pytest.approx(0.02, rel=1e-4)
    H0 = state_io.load(periodic.with_name(periodic.name[:-4] + ".engine_state.npz"))[0]["cell_H_m"]
    H1 = state_io.load(tmp_path / cfg["label"] / "final_state.npz")[0]["cell_H_m"]
    # the cell follows F = 1 - gamma e_x (x) e_z: the bottom moves +x relative to the top
    assert (H1[0, 2] - H0[0, 2]) / H0[2, 2] == pytest.approx(-R[-1, M.COL["gamma"]], rel=1e-9)
    assert R[4, M.COL["tau_kPa"]] > 0
    assert s["energy_error_rel_max"] < 5e-3


def test_slab_volumes_add_up_to_the_sphere():
    z, r = np.array([0.3]), np.array([0.5])
    edges = np.linspace(-0.5, 1.5, 9)
    parts = [M.slab_volume(z, r, a, b)[0] for a, b in zip(edges[:-1], edges[1:])]
    assert sum(parts) == pytest.approx(4 / 3 * math.pi * 0.125, rel=1e-12)
    assert M.slab_volume(z, r, 0.3, 10)[0] == pytest.approx(2 / 3 * math.pi * 0.125, rel=1e-12)


def test_shear_band_detector():
    zc = (np.arange(20) + 0.5) / 20
    assert M.shear_band(zc * 1e-3, zc, 1.0, 0.05) == (None, None)             # Couette: no band
    du = np.where(zc > 0.8, 1.0, 0.0) * 1e-3                                  # a jump between layers 15 and 16
    zb, w = M.shear_band(du, zc, 1.0, 0.05)
    assert zb == pytest.approx(0.8, abs=1e-9) and w == pytest.approx(1.0, abs=1e-9)   # one layer (0.05) = 1 d


def test_report_marks_every_finding(walled, tmp_path):
    cfg = CF.run_config("monotonic", gamma_max=0.02, specimen=walled[0], n=N, young_Pa=1e8)
    run_shear(cfg, tmp_path, quiet=True, figures=True)
    out = report.write_report(tmp_path, quiet=True)
    assert out["runs"] == 1 and len(out["findings"]) > 10
    assert {f["mark"] for f in out["findings"]} <= {report.AGREE, report.DISAGREE, report.UNTESTED}
    assert "Thesis against this run" in (tmp_path / "README.md").read_text()
    for f in ("stress_paths.png", "layer_profiles.png", "indices.png", "shear_band.png", "layers.csv"):
        assert (tmp_path / cfg["label"] / f).stat().st_size > 0


def test_cli_refuses_bad_amplitude_in_one_line():
    p = subprocess.run([sys.executable, str(ROOT / "studies" / "large_strain.py"), "--cyclic", "--amplitude", "250"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "amplitude: must be in (0, 200] percent" in p.stderr


def test_a_specimen_made_at_another_E_is_refused_unless_named(walled, tmp_path):
    """The fixture is made at E = 1e8 Pa: a run at the thesis's 1e9 refuses it in one line naming
    both moduli; named as the 1e8 variant (young_Pa = 1e8) it is accepted."""
    cfg = CF.run_config("monotonic", gamma_max=0.02, specimen=walled[0], n=N, young_Pa=1e9)
    with pytest.raises(ValueError, match=r"made at E = 1e\+08 Pa, and this run is at E = 1e\+09 Pa"):
        run_shear(cfg, tmp_path, quiet=True, figures=False)
    assert not (tmp_path / cfg["label"]).exists()            # refused before anything is written
    SP.check_young(walled[0], walled[1], 1e8)                 # the named variant passes


def test_version_1_specimen_is_reused_only_without_an_unconverged_k0_pass():
    """Procedure 2 differs from 1 only after a K0 pass that did not converge (1 corrected the
    target from a lagging p' and overshot): a version-1 record whose passes all converged is the
    same specimen; one with an unconverged pass is refused, saying why."""
    import types
    rec = lambda *conv: types.SimpleNamespace(provenance=dict(parameters=dict(          # noqa: E731
        k0_passes=[dict(converged=c) for c in conv])))
    assert SP._every_k0_pass_converged(rec(True, True)) is None
    assert SP._every_k0_pass_converged(rec(False, True, True)) == SP.V1_OVERSHOT
    assert SP._every_k0_pass_converged(rec()) == SP.V1_OVERSHOT          # no record of the passes: not provable


def test_a_finding_is_decided_by_a_contradicting_part_even_with_a_run_missing():
    # parts: True agrees, False contradicts, None unmeasured
    assert report.conjunction([True, False], complete=False) is False
    assert report.conjunction([True], complete=False) is None          # agreeing so far, a run missing
    assert report.conjunction([True, None], complete=True) is None
    assert report.conjunction([True, True], complete=True) is True
    assert report.conjunction([], complete=True) is None
    # the frequency study's expectations are the thesis's: 10 and 50 Hz liquefy, 2 and 5 Hz do not
    assert report.FREQUENCY_EXPECTED == {2.0: False, 5.0: False, 10.0: True, 50.0: True}
