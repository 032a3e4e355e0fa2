"""Campaign 1 study layer (studies/campaign1/ on studies/core/runner.py): controller kinematics, stop rule, exact
resume after a kill, refusal of bad options, specimen selection by e. A tiny target-e
specimen (200 particles, e = 0.79 within 0.005, studies.specimen; about 3 s) is made once
by the session fixture and cached, with its search trials, under
the system temporary folder (dem_study_tests/test_campaign1/)."""
import json
import tempfile
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import engine_ext as ee
from engine_ext import state_io
from studies import campaign1 as c1
from studies.specimen import SpecimenCache

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path(tempfile.gettempdir()) / "dem_study_tests" / "test_campaign1" / "specimens"   # never the checkout
N_TINY = 200
SEED = 7


@pytest.fixture(scope="session")
def tiny_specimen():
    path, spec, st = c1.target_specimen(0.79, "quick", N_TINY, SEED, SpecimenCache.at(CACHE), quiet=True)
    assert st is not None
    assert path == c1.target_specimen_file(SpecimenCache.at(CACHE), "quick", 0.79, N_TINY, SEED)
    return spec, st, path


def _cfg(key, **kw):
    base = dict(n=N_TINY, seed=SEED, cache_dir=str(CACHE))
    base.update(kw)
    return c1.run_config(key, 0.79, "quick", **base)


def _gas_sim():
    """Eight spheres far apart: the cell kinematics without contacts (fast)."""
    rng = np.random.default_rng(0)
    side = 4e-3
    x = (np.arange(8)[:, None] // np.array([1, 2, 4]) % 2) * side / 2 + side / 4 + rng.normal(0, 1e-5, (8, 3))
    H = np.diag([side, side * 1.1, side * 0.9])
    H[0, 1] = 2e-4
    return ee.simulation(x, np.full(8, 0.2e-3), H, material=c1.CAMPAIGN.material(),
                         options=ee.options(rolling=True, twisting=True), steps_per_cycle_N=15.0)


# --------------------------------------------------------------------------------------
# kinematics


@pytest.mark.parametrize("key", ["SHH", "SHV", "Love_AR0.25", "Love_AR1", "Love_AR4", "Rayleigh_RSN0",
                                 "Rayleigh_RSN0.25", "Rayleigh_RSN1", "Rayleigh_RSN4"])
def test_cell_follows_formula_over_a_cycle(key):
    """H(t) = F(t) H0 within 1e-12 (max abs difference / max |H0|) at 60 points of one cycle
    at the quick frequency, with a half-cycle ramp (ramp and plateau in the cycle); volume
    constant to round-off; every component reaches its amplitude on the plateau."""
    amp = c1.path_amplitudes(key)
    f, ramp = 240.0, 0.5
    sim = _gas_sim()
    H0 = np.array(sim.cell_H_m)
    V0 = np.linalg.det(H0)
    sim.set_strain_path(c1.make_strain_path(amp, f, ramp, start_time_s=float(sim.time_s), liquefaction_p_Pa=-1.0))
    t0, dt = float(sim.time_s), float(sim.dt_s)
    steps = int(round(1.0 / f / dt))
    worst, worst_v, peak = 0.0, 0.0, {k: 0.0 for k in ("gxy", "gyz", "gzx", "eps")}
    for k in range(1, 61):
        assert sim.run(int(round(k * steps / 60)) - int(sim.step_count))[1] == "steps_done"
        t = float(sim.time_s) - t0
        F = c1.deformation_formula(amp, f, ramp, t)
        H = np.array(sim.cell_H_m)
        worst = max(worst, np.max(np.abs(H - F @ H0)) / np.max(np.abs(H0)))
        worst_v = max(worst_v, abs(np.linalg.det(H) / V0 - 1.0))
        G = H @ np.linalg.inv(H0)
        if k >= 30:   # plateau: cycle 0.5 .. 1 holds the extremes of sin (0.75) and cos (0.5, 1)
            peak["gxy"] = max(peak["gxy"], abs(G[1, 0]))
            peak["gyz"] = max(peak["gyz"], abs(G[1, 2]))
            peak["gzx"] = max(peak["gzx"], abs(G[0, 2]))
            peak["eps"] = max(peak["eps"], abs(math.log(G[2, 2])))
        if k == 15:   # on the ramp (cycle 0.25): amplitude factor (t f / ramp) = 0.5
            assert G[1, 0] == pytest.approx((t * f / ramp) * amp["gxy"] * math.sin(2 * math.pi * t * f +
                                            c1.path_phases(amp).get("gxy", 0.0)), abs=1e-12)
    assert worst < 1e-12, worst
    assert worst_v < 1e-13, worst_v
    for name in ("gxy", "gyz", "gzx", "eps"):
        assert peak[name] == pytest.approx(amp[name], rel=1e-6, abs=1e-12), (name, peak[name], amp[name])


def test_ramp_over_ten_cycles():
    """Per-cycle maximum of gamma_xy (SHH) grows linearly over 10 cycles, then stays at A."""
    amp = c1.path_amplitudes("SHH")
    f = 240.0
    sim = _gas_sim()
    H0inv = np.linalg.inv(np.array(sim.cell_H_m))
    sim.set_strain_path(c1.make_strain_path(amp, f, 10.0, start_time_s=float(sim.time_s), liquefaction_p_Pa=-1.0))
    dt = float(sim.dt_s)
    per = 1.0 / f / dt
    for cyc in range(12):
        # the maximum of sin in cycle cyc is at cycle cyc + 1/4
        target = int(round((cyc + 0.25) * per))
        assert sim.run(target - int(sim.step_count))[1] == "steps_done"
        g = (np.array(sim.cell_H_m) @ H0inv)[1, 0]
        c = float(sim.time_s) * f
        expect = amp["gxy"] * min(c / 10.0, 1.0) * math.sin(2 * math.pi * c)
        assert g == pytest.approx(expect, rel=1e-9, abs=1e-15)
        assert abs(g) == pytest.approx(amp["gxy"] * min((cyc + 0.25) / 10.0, 1.0), rel=1e-3)


def test_phases_match_wavepaths_series():
    """The engine phases reproduce verify.wavepaths.path_series (the verification suite's own
    path definition, from spec/model.md), so the run's eps*_eqv per steady cycle equals SH's."""
    from verify import wavepaths as vw
    for key in c1.PATH_KEYS:
        amp = c1.path_amplitudes(key)
        ser = vw.path_series(amp, 400)
        th = np.linspace(0.0, 2 * math.pi, 401)
        for i, t in enumerate(th[::50]):
            F = c1.deformation_formula(amp, 1.0, 0.0, t / (2 * math.pi))
            j = i * 50
            assert F[1, 0] == pytest.approx(ser["gxy"][j], abs=1e-15)
            assert F[1, 2] == pytest.approx(ser["gyz"][j], abs=1e-15)
            assert F[0, 2] == pytest.approx(ser["gzx"][j], abs=1e-15)
            assert -math.log(F[2, 2]) == pytest.approx(ser["ez"][j], abs=1e-15)


# --------------------------------------------------------------------------------------
# refusals


def test_refuses_unknown_path():
    with pytest.raises(ValueError, match="unknown path name 'SHX'"):
        _cfg("SHX")
    args = c1.build_parser("sh").parse_args(["--paths", "Love_ARbad"])
    with pytest.raises(ValueError, match="unknown path name"):
        c1.configs_from_args(args, "sh")


def test_refuses_negative_amplitude():
    args = c1.build_parser("rayleigh").parse_args(["--rsn", "-1"])
    with pytest.raises(ValueError, match=r"negative amplitude gzx = -1"):
        c1.configs_from_args(args, "rayleigh")
    with pytest.raises(ValueError, match="gamma_sh"):
        _cfg("SHH", gamma_sh=-0.01)


def test_refuses_frequency_over_inertial_limit():
    with pytest.raises(ValueError) as ei:
        _cfg("SHH", frequency_hz=300.0)
    msg = str(ei.value)
    assert "I = 1.231e-03" in msg and "limit 0.001" in msg and "243.6 Hz" in msg and "18.85 1/s" in msg
    # just below the limit is accepted; the quick default is below it for every path
    _cfg("SHH", frequency_hz=243.0)
    f, info = c1.quick_frequency()
    assert f == 240.0 and info["limiting_path"] in ("SHH", "SHV", "Rayleigh_RSN0")
    for k in c1.PATH_KEYS:
        assert c1.inertial_for(c1.path_amplitudes(k), f)[1] < 1e-3


def test_cli_refusal_exit_code():
    r = subprocess.run([sys.executable, str(ROOT / "studies" / "rayleigh.py"), "--rsn", "1", "--frequency", "1000",
                        "--out", "/nonexistent/never"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "not quasi-static" in r.stderr and "I = " in r.stderr and "max frequency" in r.stderr


# --------------------------------------------------------------------------------------
# stop rule and outputs


def test_stop_rule_forced_threshold(tiny_specimen, tmp_path):
    """With the liquefaction threshold forced to 99.5 kPa the run stops at the first step
    after a quarter cycle at which p' < threshold; outputs are complete."""
    cfg = _cfg("Rayleigh_RSN1", cycles=3, liquefaction_p_Pa=99.5e3)
    s = c1.run_path(cfg, tmp_path, figures=True, quiet=True)
    assert s["stop_reason"] == "liquefied" and s["liquefied"]
    rows = _read_rows(tmp_path / cfg["label"] / "timeseries.csv")
    p, cyc = rows[:, c1.COL["p_kPa"]], rows[:, c1.COL["cycle"]]
    assert p[-1] < 99.5 and s["cycles_to_liquefaction"] == pytest.approx(cyc[-1]) and cyc[-1] > 0.25
    assert cyc[-1] > 0.3                          # crossed after the quarter cycle (rule armed)
    assert np.all(p[(cyc > 0.26)][:-1] >= 99.5)   # no earlier output after the quarter cycle below it
    assert s["cycles_to_liquefaction"] < 3
    assert s["nde_at_liquefaction"] == pytest.approx(rows[-1, c1.COL["NDE"]])
    # W (engine, every step) against the trapezoid of the time series: sigma (compression-positive)
    # times the compression-positive strain increments (normal eps; shear -gamma).
    C = c1.COL

    def trap(y, x):
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))
    w = sum(trap(rows[:, C[a]] * 1e3, sg * rows[:, C[b]]) for a, b, sg in (
        ("sxx_kPa", "exx", 1), ("syy_kPa", "eyy", 1), ("szz_kPa", "ezz", 1),
        ("sxy_kPa", "gxy", -1), ("syz_kPa", "gyz", -1), ("szx_kPa", "gzx", -1)))
    wmax = np.max(np.abs(rows[:, C["W_Pa"]]))
    assert abs(w - rows[-1, C["W_Pa"]]) < 0.02 * wmax, (w, rows[-1, C["W_Pa"]], wmax)
    assert s["z_at_liquefaction"] == pytest.approx(rows[-1, c1.COL["Z"]])
    assert s["rnde"] is None
    for k in ("path", "e", "liquefied", "cycles_to_liquefaction", "nde_at_liquefaction", "rnde",
              "z_at_liquefaction", "max_inertial_number", "frequency_hz", "n_particles", "wall_time_s",
              "parameters", "seed"):
        assert k in s
    d = tmp_path / cfg["label"]
    for f in ("README.md", "summary.json", "rose.json", "rose.npz", "final_state.npz", "stress_path_3d.png",
              "esrr_vs_eqv.png", "vonmises_vs_p.png", "esrr_vs_nde.png", "z_vs_time_and_p.png", "phid_vs_time.png",
              "rose.png", "fs_vs_time.png"):
        assert (d / f).exists(), f
    assert not (d / "checkpoint.npz").exists()
    head = (d / "timeseries.csv").read_text().splitlines()[:3]
    assert any("COMPRESSION-POSITIVE" in h for h in head)
    rose = json.loads((d / "rose.json").read_text())
    assert {"0", "final"} <= set(rose) and len(rose["0"]["xy"]["share"]) == 18
    assert sum(rose["0"]["zx"]["share"]) == pytest.approx(1.0)
    # ESRR definition and a constant volume
    assert rows[:, c1.COL["ESRR"]] == pytest.approx(1 - p / p[0], abs=1e-12)
    # the keys every campaign-1 summary carries (issue 9), each against the time series it came from
    assert s["phase_transformation_detected"] is (s["phase_transformation"] is not None)
    assert s["boundary"] == "periodic" and s["preparation"]["name"] == "studies.specimen.k0_compaction_friction_search"
    assert s["preparation"]["parameters"]["procedure_parameters"]["compaction_inertial_number"] == 1e-3
    C0 = rows[0]
    assert s["rattler_fraction_initial"] == pytest.approx(C0[C["N0_frac"]] + C0[C["N1_frac"]], abs=1e-12)
    j = int(np.argmin(np.diff(np.log10(np.maximum(p, 1e-12)))))
    assert s["Z_no_rattlers_at_collapse"] == pytest.approx(rows[j, C["Zm"]]) and s["Z_at_collapse"] == rows[j, C["Z"]]
    assert s["e_global"] == s["e_specimen"] and 0 < s["n_interior"] < N_TINY
    # the fabric tensor columns give the principal values stored beside them (1e-12)
    P = np.array([[C0[C["Phi_xx"]], C0[C["Phi_xy"]], C0[C["Phi_zx"]]], [C0[C["Phi_xy"]], C0[C["Phi_yy"]],
                  C0[C["Phi_yz"]]], [C0[C["Phi_zx"]], C0[C["Phi_yz"]], C0[C["Phi_zz"]]]])
    assert np.sort(np.linalg.eigvalsh(P))[::-1] == pytest.approx([C0[C["Phi1"]], C0[C["Phi2"]], C0[C["Phi3"]]],
                                                                abs=1e-12)
    # the contact network of the final state: as many contacts as the last row counts, branches of
    # length d (1 - overlap) for these equal spheres (overlaps under 5 % of d)
    net = np.load(d / "network" / "final.npz")
    assert len(net["normal_force_N"]) == rows[-1, C["n_contacts"]]
    L = np.linalg.norm(net["branch_m"], axis=1) / c1.CAMPAIGN.diameter_m
    assert np.all((L <= 1.0) & (L > 0.95))
    for f in ("network.png", "directions.csv", "directions.json", "directions.png", "phid_halfcycle.png"):
        assert (d / f).exists(), f


def _read_rows(path):
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    assert lines[0].split(",") == c1.COLUMN_NAMES
    return np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])


# --------------------------------------------------------------------------------------
# specimen selection by e


def test_e_selects_target_specimen_and_reuses_it(tiny_specimen, tmp_path):
    """--e picks the cached specimen at that e (within 0.005): no e_warning, no rebuild on the
    second use; the same file given with --specimen and another label keeps the warning and
    starts from the same exact engine state (identical time series)."""
    spec, st, path = tiny_specimen
    assert abs(c1.specimen_void_ratio(spec) - 0.79) <= c1.E_TOLERANCE
    mtime = path.stat().st_mtime_ns
    a = c1.run_path(_cfg("SHH", cycles=0.05), tmp_path / "a", figures=False, quiet=True)
    assert path.stat().st_mtime_ns == mtime                          # reused, not rebuilt
    assert a["e_warning"] is None and a["specimen_file"] == str(path)
    assert abs(a["e_specimen"] - 0.79) <= c1.E_TOLERANCE and a["specimen_selected_by"].startswith("e")
    b = c1.run_path(c1.run_config("SHH", 0.70, "quick", cycles=0.05, specimen=str(path)), tmp_path / "b",
                    figures=False, quiet=True)
    assert b["e_warning"] is not None
    assert "differs from the requested e = 0.7 " in b["e_warning"] and b["specimen_selected_by"] == "--specimen"
    ra = _read_rows(tmp_path / "a" / "SHH_e0.79" / "timeseries.csv")
    rb = _read_rows(tmp_path / "b" / "SHH_e0.7" / "timeseries.csv")
    assert ra.tobytes() == rb.tobytes()                              # same exact state from the sidecar


def test_specimen_file_without_sidecar_runs_close_to_the_exact_start(tiny_specimen, tmp_path):
    """--specimen FILE without its engine-state sidecar starts from the file's contact table
    (studies.specimen.history): the same p'0 as the exact start (the file's stress, to 1e-12)
    and p' within 0.1 % of p'0 over the first 0.1 cycle. (Before the one transfer function,
    this start had p'0 = 0 and failed with a division by zero.)"""
    import shutil
    _, _, path = tiny_specimen
    bare = tmp_path / "bare.npz"
    shutil.copy(path, bare)
    exact = c1.run_path(_cfg("SHV", cycles=0.1), tmp_path / "exact", figures=False, quiet=True)
    with pytest.warns(UserWarning, match="contact history taken from the specimen file"):
        approx = c1.run_path(c1.run_config("SHV", 0.79, "quick", cycles=0.1, specimen=str(bare)), tmp_path / "bare",
                             figures=False, quiet=True)
    assert approx["p0_kPa"] == pytest.approx(exact["p0_kPa"], rel=1e-12)
    ra = _read_rows(tmp_path / "exact" / "SHV_e0.79" / "timeseries.csv")
    rb = _read_rows(tmp_path / "bare" / "SHV_e0.79" / "timeseries.csv")
    assert ra.shape == rb.shape
    P = c1.COL["p_kPa"]
    assert np.max(np.abs(rb[:, P] - ra[:, P])) < 1e-3 * exact["p0_kPa"]


def test_target_specimen_check_refuses_other_build_and_e(tiny_specimen, monkeypatch):
    """A cached specimen is only reused for its e (within 0.005), its n and the engine build
    that made it; otherwise target_specimen makes a new one."""
    _, _, path = tiny_specimen
    assert c1.check_target_specimen(path, 0.79, N_TINY)[2] is None
    assert "not within" in c1.check_target_specimen(path, 0.75, N_TINY)[2]
    assert "particles" in c1.check_target_specimen(path, 0.79, N_TINY + 1)[2]
    assert "seed" in c1.check_target_specimen(path, 0.79, N_TINY, SEED + 1)[2]
    # reference mode: the thesis-size files of results/specimens/README.md
    cache = SpecimenCache.at(CACHE)
    assert c1.target_specimen_file(cache, "reference", 0.79, 16672, 0) == CACHE / "thesis" / "c1_e0.79_n16672.npz"
    assert c1.target_specimen_file(cache, "reference", 0.75, 17053, 3).name == "c1_e0.75_n17053_s3.npz"
    from studies import specimen as S
    monkeypatch.setattr(S, "engine_fingerprint", lambda: "engine_ext 0 build other")
    assert "another engine build" in c1.check_target_specimen(path, 0.79, N_TINY)[2]


# --------------------------------------------------------------------------------------
# checkpoint / resume


def _final_state(d):
    state, _, _ = state_io.load(d / "final_state.npz")
    return {k: np.asarray(v) for k, v in state.items()}


def test_resume_after_kill_is_bitwise(tiny_specimen, tmp_path):
    """A run killed (SIGKILL) after a checkpoint and resumed ends in the same state, bit for
    bit, as an uninterrupted run; the time series are identical too."""
    kw = dict(cycles=1.0, checkpoint_every=0.125)
    cfg = _cfg("Love_AR1", **kw)
    straight = c1.run_path(cfg, tmp_path / "straight", figures=False, quiet=True)
    out_b = tmp_path / "killed"
    cmd = [sys.executable, str(ROOT / "studies" / "love.py"), "--ar", "1", "--n", str(N_TINY), "--seed", str(SEED),
           "--cache", str(CACHE), "--cycles", "1.0", "--checkpoint-every", "0.125", "--out", str(out_b),
           "--no-figures", "--quiet", "--e-basis", "specimen"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ck = out_b / cfg["label"] / "checkpoint.npz"
    t0 = time.time()
    while not ck.exists() and proc.poll() is None and time.time() - t0 < 60:
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before it could be killed: " + proc.stderr.read().decode()
    time.sleep(0.05)     # kill between two checkpoints
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert ck.exists() and not (out_b / cfg["label"] / "summary.json").exists()
    resumed = c1.run_path(cfg, out_b, figures=False, quiet=True)   # picks up the checkpoint
    assert resumed["resumed_from"] is not None and resumed["resumed_from"]["k"] > 0
    a, b = _final_state(tmp_path / "straight" / cfg["label"]), _final_state(out_b / cfg["label"])
    assert set(a) == set(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), k
    ta = (tmp_path / "straight" / cfg["label"] / "timeseries.csv").read_text()
    tb = (out_b / cfg["label"] / "timeseries.csv").read_text()
    assert ta == tb
    for k in ("nde_final", "eps_eqv_final", "esrr_final", "cycles_run", "max_inertial_number"):
        assert straight[k] == resumed[k], k
    assert not (out_b / cfg["label"] / "checkpoint.npz").exists()


def test_checkpoint_of_other_config_is_refused(tiny_specimen, tmp_path):
    cfg = _cfg("SHH", cycles=0.25, max_wall_s=0.0)       # stops at once with a checkpoint
    s = c1.run_path(cfg, tmp_path, figures=False, quiet=True)
    assert s["stop_reason"] == "max_wall_time" and (tmp_path / cfg["label"] / "checkpoint.npz").exists()
    other = _cfg("SHH", cycles=0.25, ramp_cycles=5.0)
    with pytest.raises(ValueError, match="checkpoint of another configuration"):
        c1.run_path(other, tmp_path, figures=False, quiet=True)
    # a finished resume of the right configuration removes the checkpoint
    s2 = c1.run_path(_cfg("SHH", cycles=0.25), tmp_path, figures=False, quiet=True)
    assert s2["stop_reason"] == "max_cycles" and s2["resumed_from"] is not None
    assert not (tmp_path / cfg["label"] / "checkpoint.npz").exists()


def test_thesis_box_e_round_trips_through_the_measured_wall_layer():
    """A 25 d box whose interior has the converted e and whose 2 d wall layer is short of solid by the
    measured deficit has, as a whole, the requested e (within the 3-decimal rounding)."""
    W = c1.WALL_LAYER
    w = 1.0 - (1.0 - 2.0 * W["cut_d"] / W["box_d"]) ** 3
    for e in (0.70, 0.75, 0.79, 0.85):
        ei = c1.periodic_e_for_thesis_box(e)
        assert ei < e
        f_in = 1.0 / (1.0 + ei)
        f_box = (1.0 - w) * f_in + w * (f_in - W["solid_fraction_deficit"])
        assert 1.0 / f_box - 1.0 == pytest.approx(e, abs=2e-3)
    cfg = c1.run_config("SHV", 0.79, e_basis="thesis_box")
    assert cfg["e_target"] == c1.periodic_e_for_thesis_box(0.79) and cfg["label"] == "SHV_e0.79_thesisbox"
    assert c1.run_config("SHV", 0.79, boundary="box", e_basis="thesis_box")["e_basis"] == "specimen"
    with pytest.raises(ValueError, match="e_basis"):
        c1.run_config("SHV", 0.79, e_basis="interior")


def test_rnde_filled_from_shv_sibling(tmp_path):
    for lab, path, nde in (("SHV_e0.79", "SHV", 2.0), ("Love_AR1_e0.79", "Love_AR1", 1.5),
                           ("Love_AR1_e0.75", "Love_AR1", 1.0)):
        (tmp_path / lab).mkdir()
        (tmp_path / lab / "summary.json").write_text(json.dumps(
            dict(path=path, e=float(lab[-4:]), label=lab, liquefied=True, nde_at_liquefaction=nde, rnde=None)))
    assert c1.update_rnde(tmp_path) == 2
    s = json.loads((tmp_path / "Love_AR1_e0.79" / "summary.json").read_text())
    assert s["rnde"] == pytest.approx(0.75) and s["rnde_reference"] == "SHV_e0.79"
    assert json.loads((tmp_path / "Love_AR1_e0.75" / "summary.json").read_text())["rnde"] is None


# --------------------------------------------------------------------------------------
# YADE entry (yade-batch with a table row: readParamsFromTable, bridge, waitIfBatch)


@pytest.mark.skipif(shutil.which("yade-batch") is None, reason="YADE not installed")
def test_yade_batch_row(tiny_specimen, tmp_path):
    table = tmp_path / "t.table"
    table.write_text("description path e mode n cycles seed cache out !THREADS\n"
                     f"job_SHV 'SHV' 0.79 'quick' {N_TINY} 0.1 {SEED} '{CACHE}' '{tmp_path / 'out'}' 1\n")
    r = subprocess.run(["yade-batch", "--log", str(tmp_path / "@.log"), "--disable-pynotify", str(table),
                        "studies/rayleigh.py"], cwd=str(ROOT), capture_output=True, text=True, timeout=120)
    log = (tmp_path / "job_SHV.log").read_text() if (tmp_path / "job_SHV.log").exists() else ""
    assert r.returncode == 0 and "exit status 0" in r.stdout, r.stdout + r.stderr + log
    # the table row gives no e_basis: the CLI's default reads e = 0.79 as the thesis's whole-box e
    s = json.loads((tmp_path / "out" / "SHV_e0.79_thesisbox" / "summary.json").read_text())
    assert s["path"] == "SHV" and s["n_particles"] == N_TINY and s["cycles_run"] >= 0.1
    assert s["e_basis"] == "thesis_box" and s["e"] == 0.79
    assert s["e_target"] == c1.periodic_e_for_thesis_box(0.79) and abs(s["e_specimen"] - s["e_target"]) <= 0.005
    assert "bridge failed" not in log and "yade_bridge.to_yade not available" not in log


def test_paths_in_two_processes_are_the_runs_of_one(tiny_specimen, tmp_path):
    """`--jobs 2` runs each path in a child process of the script; the time series are the same,
    byte for byte, as `--jobs 1` in one process, and the parent still writes the RNDE of each
    (a liquefaction threshold of 99.9 kPa makes both paths 'liquefy' within the half cycle)."""
    base = [sys.executable, str(ROOT / "studies" / "rayleigh.py"), "--rsn", "0", "--paths", "SHV", "--n", str(N_TINY),
            "--seed", str(SEED), "--cache", str(CACHE), "--cycles", "0.5", "--no-figures", "--quiet",
            "--e-basis", "specimen", "--liquefaction-kPa", "99.9"]
    for jobs in ("1", "2"):
        subprocess.run(base + ["--jobs", jobs, "--out", str(tmp_path / jobs)], check=True, timeout=600,
                       capture_output=True)
    for label in ("Rayleigh_RSN0_e0.79", "SHV_e0.79"):
        a, b = ((tmp_path / j / label / "timeseries.csv").read_bytes() for j in ("1", "2"))
        assert a == b and len(a) > 1000, label
        s = json.loads((tmp_path / "2" / label / "summary.json").read_text())
        assert s["liquefied"] and s["rnde_reference"] == "SHV_e0.79", label
        # RNDE = NDE / NDE(SHV) by the parent after both children (early NDE may have either sign)
        assert math.isfinite(s["rnde"]) and (s["rnde"] == 1.0) == (label == "SHV_e0.79"), label
