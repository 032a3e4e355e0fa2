"""A campaign-1 path exported as a LAMMPS deck (studies.interop.lammps_path), run by Debian's lmp
and read back into the campaign's time-series format (studies.interop.lammps_readback), against
the same path on engine_ext from the same 400-sphere specimen with its springs at zero (a LAMMPS
data file holds no contact history)."""
import json
import shutil

import numpy as np
import pytest

from studies.campaign1.config import run_config
from studies.campaign1.paths import deformation_formula
from studies.campaign1.report import _read_series, gather
from studies.campaign1.run import run_path
from studies.interop import lammps_path

pytestmark = pytest.mark.skipif(shutil.which("lmp") is None, reason="lmp not found (Debian package lammps)")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("c1cache")


def _both(cache, tmp, path, cycles, tags=("nohist", "hist"), **kw):
    cfg = run_config(path, 0.79, n=400, cycles=cycles, cache_dir=str(cache), **kw)
    lammps_path.export(cfg, tmp / "deck", cycles=cycles)
    s = lammps_path.run(tmp / "deck", figures=False)
    eng = {}
    for tag, hist in (("nohist", False), ("hist", True)):
        if tag not in tags:
            continue
        run_path(cfg, tmp / tag, resume="never", figures=False, quiet=True, initial_history=hist)
        eng[tag] = _read_series(tmp / tag / cfg["label"])
    return cfg, s, _read_series(tmp / "deck" / cfg["label"]), eng


def _max_diff(a, b, key, p0):
    """max over a's outputs with t > 0 of |a - b| / p0, b interpolated at a's times."""
    m = a["t_s"] > 0
    return float(np.max(np.abs(a[key][m] - np.interp(a["t_s"][m], b["t_s"], b[key])))) / p0


def test_love_path_cell_and_stress_follow_the_engine(cache, tmp_path):
    """Love AR = 1 (tilts xy and xz in LAMMPS axes) over 0.3 cycles: the box read back is the
    path's F(t) to 1e-9; with the springs at zero in both engines the stresses agree to 5e-3 of
    p'0 (measured 1e-3); with the engine's springs kept they differ by more than 10 times that
    (the initial history is the differing term);
    the summarizer reads the LAMMPS folder as any run."""
    cfg, s, lmp, eng = _both(cache, tmp_path, "Love_AR1", 0.3)
    for k, t in enumerate(lmp["t_s"]):
        F = deformation_formula(cfg["amplitudes"], cfg["frequency_hz"], cfg["ramp_cycles"], t)
        got = np.array([[np.exp(-lmp["exx"][k]), 0, lmp["gzx"][k]], [lmp["gxy"][k], np.exp(-lmp["eyy"][k]), lmp["gyz"][k]],
                        [0, 0, np.exp(-lmp["ezz"][k])]])
        assert np.abs(got - F).max() < 1e-9, (t, got, F)
    p0 = lmp["p_kPa"][0]
    off = max(_max_diff(lmp, eng["nohist"], k, p0) for k in ("p_kPa", "sxy_kPa", "syz_kPa", "szx_kPa"))
    on = max(_max_diff(lmp, eng["hist"], k, p0) for k in ("p_kPa", "sxy_kPa", "syz_kPa", "sv_minus_sh_kPa"))
    assert off < 5e-3, off
    assert on > 10 * off, (on, off)
    common = np.intersect1d(lmp["step"], eng["nohist"]["step"])[1:]
    assert len(common) >= 10                              # the deck outputs at the runner's steps
    e_l = lmp["eps_eqv"][np.searchsorted(lmp["step"], common)]
    e_e = eng["nohist"]["eps_eqv"][np.searchsorted(eng["nohist"]["step"], common)]
    assert np.abs(e_l / e_e - 1).max() < 1e-6, (e_l, e_e)
    assert np.all(np.isfinite(lmp["Z"])) and 3.0 < lmp["Z"][1] < 6.0
    # overlaps as the engine gives them, (r_i + r_j - dist) / (r_i + r_j): within 2 % at the first output
    assert abs(lmp["mean_overlap"][1] / eng["nohist"]["mean_overlap"][1] - 1) < 0.02, (lmp["mean_overlap"][1],
                                                                                     eng["nohist"]["mean_overlap"][1])
    runs = gather([tmp_path / "deck"])
    assert len(runs) == 1 and runs[0]["path"] == "Love_AR1" and runs[0]["engine"] == "lammps"
    assert s["lammps"]["particle_steps_per_s"] > 0


def test_rayleigh_path_ramp_end_and_liquefaction_stop(cache, tmp_path):
    """Rayleigh RSN = 1 (lengths and the yz tilt), the ramp ending at 0.1 cycle (the deck's
    velocity jump), and a threshold of 95 kPa that the unloaded springs cross at once: both
    engines stop at the first check after the quarter cycle, within one step of each other.
    At the full 1 % amplitude the stresses part by the law's differences (measured 3.4e-2 of
    p'0 at the stop; verify check crosslammps, part path, takes them apart term by term): here
    within 6e-2."""
    cfg, s, lmp, eng = _both(cache, tmp_path, "Rayleigh_RSN1", 1.0, tags=("nohist",), ramp_cycles=0.1,
                               liquefaction_p_Pa=95e3)
    e = eng["nohist"]
    assert s["liquefied"] and s["stop_reason"] == "liquefied"
    summ = json.loads((tmp_path / "nohist" / cfg["label"] / "summary.json").read_text())
    assert summ["liquefied"]
    assert abs(lmp["step"][-1] - e["step"][-1]) <= 1, (lmp["step"][-1], e["step"][-1])
    p0 = lmp["p_kPa"][0]
    off = max(_max_diff(lmp, e, k, p0) for k in ("p_kPa", "szx_kPa", "sv_minus_sh_kPa"))
    assert off < 6e-2, off


def test_no_ramp_cell_follows_the_engines_step_maps(cache, tmp_path):
    """Without a ramp the cosine component (Rayleigh gamma_zx) would start at its amplitude; the
    engine moves its cell by step maps F(t + dt) F(t)^-1, so its cell is F(t) F(0)^-1 H0. The
    deck's box, read back, equals the engine's cell at every output to 1e-12 (F entries)."""
    cfg = run_config("Rayleigh_RSN1", 0.79, n=400, cycles=1.0, ramp_cycles=0.0, cache_dir=str(cache))
    man = lammps_path.export(cfg, tmp_path / "deck", cycles=0.05)
    lammps_path.run(tmp_path / "deck", figures=False)
    lmp = _read_series(tmp_path / "deck" / cfg["label"])
    sim = lammps_path.engine_simulation(tmp_path / "deck")
    H0_inv = np.linalg.inv(np.asarray(man["cell_H0_m_engine"]))
    for k, st in enumerate(lmp["step"]):
        sim.run(int(st) - int(sim.step_count))
        F = np.asarray(sim.cell_H_m) @ H0_inv
        got = np.array([[np.exp(-lmp["exx"][k]), 0, lmp["gzx"][k]], [lmp["gxy"][k], np.exp(-lmp["eyy"][k]), lmp["gyz"][k]],
                        [0, 0, np.exp(-lmp["ezz"][k])]])
        assert np.abs(got - F).max() < 1e-12, (st, got, F)
    assert abs(lmp["gzx"][-1]) > 1e-5                     # the cell did move


def test_refusals(cache, tmp_path):
    """A walled scene, and a tiling out of range, are refused naming the parameter."""
    with pytest.raises(lammps_path.DeckExportError, match="boundary"):
        lammps_path.export(run_config("SHH", 0.79, n=400, cache_dir=str(cache), boundary="box"), tmp_path / "a")
    with pytest.raises(lammps_path.DeckExportError, match="tile"):
        lammps_path.export(run_config("SHH", 0.79, n=400, cache_dir=str(cache)), tmp_path / "b", tile=0)
    assert not (tmp_path / "a").exists()
