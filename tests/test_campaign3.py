"""Campaign 3 (reconsolidation after cyclic shear): the refusals, the split and fit of a
compression curve with a known answer, and a tiny real campaign (300 spheres, one cycle) whose
branch from the saved checkpoint is bitwise equal to the same branch run straight on, without
the save and load. About a minute (the tiny specimen is built once, then cached)."""
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from engine_ext import state_io
from studies.campaign3 import analysis, campaign, cyclic, reconsolidation
from studies.campaign3 import config as C3
from studies.campaign3 import specimen as SP3

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path(tempfile.gettempdir()) / "dem_study_tests" / "test_campaign3" / "specimens"   # never the checkout
TINY = dict(n=300, max_cycles=1, pour_young_Pa=1e8)     # the named E = 1e8 pour: sqrt(10) x fewer pour steps
RATE = 0.5


def test_bad_input_is_refused_with_one_line():
    cfg = C3.campaign_config("mono", **TINY)
    with pytest.raises(ValueError, match=r"^rate: must be in \(0, 10\]"):
        C3.branch_config(cfg, 1, rate_per_s=0.0)
    with pytest.raises(ValueError, match=r"^target: must be in \(0"):
        C3.branch_config(cfg, 1, target_kPa=-150.0)
    with pytest.raises(ValueError, match=r"^branch: cycle 6 is beyond liquefaction .* allowed 1 to 4"):
        C3.branch_config(cfg, 6, cycle_of_liquefaction=5)
    with pytest.raises(ValueError, match=r"^specimen: must be one of mono, poly"):
        C3.campaign_config("bidisperse")
    r = subprocess.run([sys.executable, str(ROOT / "studies" / "reconsolidation.py"), "--rate=-1e-3"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "rate: must be > 0" in r.stderr


def test_split_recovers_a_known_curve():
    """A liquefied plateau (sigma ~ 1e-3 kPa with collision noise, e falling by 0.004) and then a
    solid with E_s = A sigma^0.3 exactly: the rule finds m within 0.02, the entry within a bin
    (a tenth of a decade) of 0.5 kPa, and the split of Delta e within 3 %."""
    m_true, A, s_b, s0 = 0.3, 2e4, 0.5, 150.0
    eps_liq = 0.004 / 1.9                         # e = e0 - (1 + e0) eps with e0 = 0.9
    rng = np.random.default_rng(1)
    e1 = np.linspace(0, eps_liq, 400)
    s1 = 1e-3 + 1e-3 * rng.random(400) * (1 + 100 * (np.arange(400) % 37 == 0))   # spikes it does not hold
    s2 = np.logspace(math.log10(s_b), math.log10(s0), 600)
    e2 = eps_liq + (s2 ** (1 - m_true) - s_b ** (1 - m_true)) / (A * (1 - m_true))
    s2[0] = s_b
    eps = np.concatenate([e1, e2[1:]])
    sig = np.concatenate([s1, s2[1:]])
    e = 0.9 - 1.9 * eps
    r = analysis.split(eps, e, sig, sig[0])
    assert abs(r["m_exponent"] - m_true) < 0.02
    assert abs(math.log10(r["solidified_entry_kPa"] / s_b)) <= 0.1 + 1e-9
    total = e[0] - e[-1]
    assert abs(r["delta_e_liquefied"] - 0.004) < 0.03 * 0.004
    assert abs(r["delta_e_liquefied"] + r["delta_e_solidified"] - total) < 1e-12
    assert analysis.recompression_index(0.9, 0.899, 150.0, 15.0) == pytest.approx(1e-3, rel=1e-12)
    assert analysis.recompression_index(0.9, 0.899, 150.0, 0.0) is None


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("c3")
    cfg = C3.campaign_config("mono", **TINY)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(SP3, "DEFAULT_CACHE", CACHE)
        stage = cyclic.run_cyclic(cfg, out, figures=False, quiet=True)
        yield cfg, stage, out


def test_cyclic_stage_saves_each_cycle(tiny):
    cfg, stage, out = tiny
    pts = campaign.branch_points(stage)
    assert 1 in pts and Path(pts[1]["file"]).is_file()
    # the cycle-end checkpoint is the state at t = 1 / f (the programme's period), to the step
    assert abs(pts[1]["t_s"] * cfg["frequency_hz"] - 1.0) < 2 * stage["dt_s"] * cfg["frequency_hz"]
    assert stage["specimen_record"]["sigma_v_cube_Pa"] > 0


def test_branch_from_checkpoint_is_bitwise_the_straight_run(tiny, tmp_path):
    cfg, stage, out = tiny
    a = campaign.run_one(cfg, stage, 1, out, rate_per_s=RATE, figures=False, quiet=True)
    # the same: the cyclic stage run again in this process, and the branch run straight on from its sim
    sim, info, spec, path, study, res, _ = cyclic.cyclic_stage(cfg, tmp_path / "cyclic", figures=False, quiet=True)
    reconsolidation.at_branch_point(sim)
    bcfg = C3.branch_config(cfg, 1, rate_per_s=RATE)
    bp = campaign.branch_points(stage)[1]
    b = reconsolidation.run_branch(cfg, bcfg, sim, info, bp, stage["specimen_record"]["sigma_v_cube_Pa"] / 1e3,
                                   tmp_path / "straight", figures=False, quiet=True)
    sa, _, _ = state_io.load(cyclic.stage_dir(out, cfg) / bcfg["label"] / "final_state.npz")
    sb, _, _ = state_io.load(tmp_path / "straight" / "final_state.npz")
    for k in ("positions_m", "velocities_m_per_s", "forces_N", "pair_tangential_force_N", "wall_point_prev_m"):
        assert np.array_equal(np.asarray(sa[k]), np.asarray(sb[k])), k
    assert a["e_final"] == b["e_final"] and a["steps"] == b["steps"]
    # physics of the branch: it compressed (e fell), reached the target, and C_r > 0
    assert a["stop"] == "target_reached" and a["e_final"] < a["e0"]
    assert a["delta_e_liquefied"] + a["delta_e_solidified"] == pytest.approx(a["delta_e"], abs=1e-12)
    if a["sigma_v_start_kPa"] > 0 and a["sigma_v_start_kPa"] < a["sigma_v0_kPa"]:
        assert a["C_r"] > 0


def test_checkpoint_of_another_specimen_is_refused(tiny):
    cfg, stage, out = tiny
    bp = campaign.branch_points(stage)[1]
    with pytest.raises(ValueError, match=r"^checkpoint: .* comes from another specimen"):
        cyclic.load_branch_point(bp["file"], cfg, "0" * 16)
    with pytest.raises(ValueError, match=r"^branch: 'liq' needs a liquefied specimen"):
        C3.branch_config(cfg, "liq", cycle_of_liquefaction=None, cycles_run=1)


def test_pour_stiffness_is_a_named_option():
    """The quick campaign pours at the thesis's E = 1e9 (issue 28); --pour-young 1e8 is the named
    earlier variant, in its label and notes; out of range it is refused."""
    c = C3.campaign_config("mono", "quick", prep_mu=0.5)
    assert c["prep_young_Pa"] == 1e9 and c["label"] == "mono_prepmu0.5"
    assert not any("poured at" in n for n in c["notes"])
    d = C3.campaign_config("mono", "quick", pour_young_Pa=1e8)
    assert d["prep_young_Pa"] == 1e8 and d["label"] == "mono_pourE1e+08" and any("poured at E = 1e+08" in n for n in d["notes"])
    with pytest.raises(ValueError, match="pour_young"):
        C3.campaign_config("mono", "quick", pour_young_Pa=1.0)
