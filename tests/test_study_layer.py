"""The shared study layer: the generic runner (studies/core/runner.py), the one contact-history
transfer (studies/specimen/history.py) and the specimen cache object. Real engine runs,
small and fast (a gas of 8 spheres; a 200-particle specimen made once, about 5 s)."""
import math
import warnings

import numpy as np
import pytest

import engine_ext as ee
from engine_ext import state_io
from studies.core import runner
from studies.core.parameters import campaign
from studies.specimen import SpecimenCache
from studies.specimen.format import ContactHistory, Specimen
from studies.specimen.history import history_from_state, state_with_history

C1 = campaign(1)


# --------------------------------------------------------------------------------------
# runner


def _gas_sim():
    rng = np.random.default_rng(1)
    side = 4e-3
    x = (np.arange(8)[:, None] // np.array([1, 2, 4]) % 2) * side / 2 + side / 4 + rng.normal(0, 1e-5, (8, 3))
    return ee.simulation(x, np.full(8, 0.2e-3), np.diag([side] * 3), material=C1.material(),
                         options=ee.options(rolling=True, twisting=True), steps_per_cycle_N=15.0)


class ShearStudy(runner.Study):
    """Simple shear at a constant rate: gamma_xy = rate t; columns t, step, gamma."""
    columns = [runner.Column("t_s", "s", "time"), runner.Column("step", "-", "engine step"),
               runner.Column("gxy", "-", "gamma_xy = F[1,0]")]
    label, title = "shear", "test time series"

    def __init__(self, rate=50.0):
        self.rate, self.seen = rate, []

    def identity(self):
        return f"shear {self.rate!r}"

    def start(self, sim):
        self.H0 = np.asarray(sim.cell_H_m).tolist()

    def state(self):
        return {"H0": self.H0, "seen": self.seen}

    def restore(self, st):
        self.H0, self.seen = st["H0"], st["seen"]

    def set_controller(self, sim):
        sim.set_velocity_gradient(np.array([[0, 0, 0], [self.rate, 0, 0], [0, 0, 0]]))

    def header_lines(self, sim):
        return ["constant-rate simple shear"]

    def measure(self, sim):
        F = np.asarray(sim.cell_H_m) @ np.linalg.inv(np.asarray(self.H0))
        return [float(sim.time_s), float(sim.step_count), F[1, 0]]

    def after_output(self, sim, k, rows, stop):
        self.seen.append(k)

    def finish(self, outdir, res):
        return {"outputs": res.outputs, "stop": res.stop}


def _rows(path):
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return lines[0].split(","), np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def test_runner_schedule_csv_and_final_state(tmp_path):
    """Output k at step round(k T/dt); the header gives a unit and a meaning per column and the
    conventions; final_state.npz is the exact end state (state_io, checksummed)."""
    sim = _gas_sim()
    dt = float(sim.dt_s)
    T = 37.3 * dt
    res = runner.run(sim, ShearStudy(), tmp_path, runner.Schedule(T, 6, "max_outputs", checkpoint_every=2),
                     quiet=True)
    assert res.stop == "max_outputs" and res.outputs == 6 and res.summary == {"outputs": 6, "stop": "max_outputs"}
    names, rows = _rows(tmp_path / "timeseries.csv")
    assert names == ["t_s", "step", "gxy"]
    assert rows[:, 1].tolist() == [round(k * T / dt) for k in range(7)]
    assert rows[:, 2] == pytest.approx(50.0 * rows[:, 0], rel=1e-12, abs=1e-18)   # gamma = rate t
    head = (tmp_path / "timeseries.csv").read_text().splitlines()
    assert head[0] == "# test time series" and "COMPRESSION-POSITIVE" in head[1]
    assert "#   gxy [-]: gamma_xy = F[1,0]" in head and "# constant-rate simple shear" in head
    st, meta, _ = state_io.load(tmp_path / "final_state.npz")
    assert st["step_count"] == int(sim.step_count) and np.array_equal(st["cell_H_m"], sim.cell_H_m)
    assert not (tmp_path / "checkpoint.npz").exists()


def test_runner_wall_clock_stop_and_exact_resume(tmp_path):
    """max_wall_s = 0 stops after the first output with a checkpoint; the rerun resumes from it
    and ends with the rows and the engine state of an uninterrupted run, bit for bit."""
    T = 41.0 * float(_gas_sim().dt_s)
    runner.run(_gas_sim(), ShearStudy(), tmp_path / "a", runner.Schedule(T, 5, "max_outputs"), quiet=True)
    stopped = runner.run(_gas_sim(), ShearStudy(), tmp_path / "b", runner.Schedule(T, 5, "max_outputs", max_wall_s=0.0),
                         quiet=True)
    assert stopped.stop == "max_wall_time" and stopped.checkpoint_kept and stopped.outputs == 1
    assert (tmp_path / "b" / "checkpoint.npz").exists() and not (tmp_path / "b" / "final_state.npz").exists()
    study = ShearStudy()
    b = runner.run(_gas_sim(), study, tmp_path / "b", runner.Schedule(T, 5, "max_outputs"), quiet=True)
    assert b.resumed_from["k"] == 1 and study.seen == [0, 1, 2, 3, 4, 5]   # study state restored
    assert (tmp_path / "a" / "timeseries.csv").read_text() == (tmp_path / "b" / "timeseries.csv").read_text()
    sa, _, _ = state_io.load(tmp_path / "a" / "final_state.npz")
    sb, _, _ = state_io.load(tmp_path / "b" / "final_state.npz")
    assert state_io.state_digest(sa) == state_io.state_digest(sb)
    assert not (tmp_path / "b" / "checkpoint.npz").exists()


def test_runner_refuses_other_or_damaged_checkpoint(tmp_path):
    T = 41.0 * float(_gas_sim().dt_s)
    runner.run(_gas_sim(), ShearStudy(), tmp_path, runner.Schedule(T, 5, "max_outputs", max_wall_s=0.0), quiet=True)
    with pytest.raises(ValueError, match="checkpoint of another configuration"):
        runner.run(_gas_sim(), ShearStudy(rate=60.0), tmp_path, runner.Schedule(T, 5, "max_outputs"), quiet=True)
    ck = tmp_path / "checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[:-64])    # a write cut short
    with pytest.raises(ValueError, match=r"checkpoint\.npz.*use --fresh"):
        runner.run(_gas_sim(), ShearStudy(), tmp_path, runner.Schedule(T, 5, "max_outputs"), quiet=True)
    res = runner.run(_gas_sim(), ShearStudy(), tmp_path, runner.Schedule(T, 5, "max_outputs"), resume="never",
                     quiet=True)
    assert res.resumed_from is None and res.outputs == 5
    with pytest.raises(ValueError, match="--resume: no checkpoint"):
        runner.run(_gas_sim(), ShearStudy(), tmp_path, runner.Schedule(T, 5, "max_outputs"), resume="always",
                   quiet=True)


@pytest.mark.parametrize("kw, match", [
    (dict(interval_s=0.0, max_outputs=1, limit_reason="x"), r"output interval must be a finite number > 0 s"),
    (dict(interval_s=1e-6, max_outputs=0, limit_reason="x"), r"max_outputs must be >= 1"),
    (dict(interval_s=1e-6, max_outputs=1, limit_reason="x", checkpoint_every=0), r"checkpoint_every must be >= 1"),
])
def test_schedule_refuses_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        runner.Schedule(**kw)


# --------------------------------------------------------------------------------------
# contact-history transfer


@pytest.fixture(scope="module")
def consolidated(tmp_path_factory):
    """A 200-particle campaign-1 specimen (studies.specimen, its own cache) as a simulation."""
    from studies import specimen as S
    d = tmp_path_factory.mktemp("transfer")
    sim, _ = S.make_specimen(1, 0.79, n=200, seed=7, cache=SpecimenCache.at(d), quiet=True)
    return sim


def _rebuilt(sim):
    return ee.simulation(np.asarray(sim.positions_m), np.asarray(sim.radii_m), np.asarray(sim.cell_H_m),
                         material=C1.material(), options=ee.options(rolling=True, twisting=True),
                         steps_per_cycle_N=15.0)


def _spec(sim, contacts):
    return Specimen(positions_m=np.asarray(sim.positions_m), radii_m=np.asarray(sim.radii_m),
                    cell_H_m=np.asarray(sim.cell_H_m), velocities_m_per_s=np.asarray(sim.velocities_m_per_s),
                    spins_rad_per_s=np.asarray(sim.spins_rad_per_s), stress_Pa=np.asarray(sim.stress_Pa()),
                    contacts=contacts)


def test_transfer_restores_history_in_either_orientation(consolidated):
    """Every force-carrying pair gets back its tangential force, rolling moment and flags (bitwise),
    its previous normal force k_n * overlap (from the geometry, to 1e-12 relative), and the
    stress; a contact stored the other way round, (j, i, -shift) with -ft and -mr, lands on the
    same pair with the same values."""
    st0 = consolidated.get_state()
    hist = history_from_state(st0)
    assert len(hist) > 100
    rev = ContactHistory(i=hist.j, j=hist.i, shift=-hist.shift, ft_N=-hist.ft_N, mr_Nm=-hist.mr_Nm, flags=hist.flags)
    half = np.arange(len(hist)) % 2 == 1
    mixed = ContactHistory(i=np.where(half, rev.i, hist.i), j=np.where(half, rev.j, hist.j),
                           shift=np.where(half[:, None], rev.shift, hist.shift),
                           ft_N=np.where(half[:, None], rev.ft_N, hist.ft_N),
                           mr_Nm=np.where(half[:, None], rev.mr_Nm, hist.mr_Nm), flags=hist.flags)
    got = {}
    for name, c in (("same", hist), ("mixed", mixed)):
        sim = _rebuilt(consolidated)
        with warnings.catch_warnings():
            warnings.simplefilter("error")     # every contact finds its pair
            got[name] = state_with_history(sim, _spec(consolidated, c))
    for name in ("pair_tangential_force_N", "pair_rolling_moment_Nm", "pair_flags"):
        assert got["same"][name].tobytes() == got["mixed"][name].tobytes(), name
    st = got["same"]
    act0 = (np.asarray(st0["pair_flags"]) & 1) == 1
    key0 = {tuple(ij) + tuple(k): p for p, (ij, k) in enumerate(zip(st0["pair_ij"], st0["pair_image"])) if act0[p]}
    x, r, H = np.asarray(consolidated.positions_m), np.asarray(consolidated.radii_m), np.asarray(consolidated.cell_H_m)
    n_checked = 0
    for p, (ij, k) in enumerate(zip(st["pair_ij"], st["pair_image"])):
        q = key0.get(tuple(ij) + tuple(k))
        if q is None:
            continue
        n_checked += 1
        assert st["pair_flags"][p] == st0["pair_flags"][q]
        assert st["pair_tangential_force_N"][p].tobytes() == st0["pair_tangential_force_N"][q].tobytes()
        assert st["pair_rolling_moment_Nm"][p].tobytes() == st0["pair_rolling_moment_Nm"][q].tobytes()
        overlap = r[ij[0]] + r[ij[1]] - np.linalg.norm(x[ij[1]] + H @ k - x[ij[0]])
        assert st["pair_scalars"][p, 0] == pytest.approx(st["pair_scalars"][p, 2] * overlap, rel=1e-12)
        assert st["pair_scalars"][p, 1] == 0.0
    assert n_checked == len(hist)
    assert np.array_equal(st["stress_Pa"], consolidated.stress_Pa())


def test_transfer_restart_is_close_to_the_exact_one(consolidated):
    """Restarted from the contact table alone, 200 steps of simple shear give the stress of the
    exact restart within 1 % of p' (the exact one is bitwise; the table lacks the dashpot's
    overlap rate and the neighbour-list reference)."""
    exact, approx = _rebuilt(consolidated), _rebuilt(consolidated)
    exact.set_state(consolidated.get_state())
    approx.set_state(state_with_history(approx, _spec(consolidated, history_from_state(consolidated.get_state()))))
    p0 = float(np.trace(consolidated.stress_Pa()) / 3.0)
    for s in (exact, approx):
        s.set_velocity_gradient(np.array([[0, 0, 0], [2.0, 0, 0], [0, 0, 0]]))
        s.run(200)
    assert np.max(np.abs(approx.stress_Pa() - exact.stress_Pa())) < 0.01 * p0


def test_transfer_warns_on_a_contact_without_pair(consolidated):
    hist = history_from_state(consolidated.get_state())
    n = len(consolidated.radii_m)
    far = ContactHistory(i=np.r_[hist.i, 0], j=np.r_[hist.j, n - 1], shift=np.r_[hist.shift, [[3, 3, 3]]],
                         ft_N=np.r_[hist.ft_N, [[1.0, 0, 0]]], mr_Nm=np.r_[hist.mr_Nm, [[0, 0, 0]]],
                         flags=np.r_[hist.flags, 0])
    with pytest.warns(UserWarning, match=r"1 of \d+ specimen contacts have no pair"):
        state_with_history(_rebuilt(consolidated), _spec(consolidated, far))


# --------------------------------------------------------------------------------------
# specimen cache


def test_specimen_cache_folders(tmp_path, monkeypatch):
    d = SpecimenCache.at(tmp_path)
    assert (d.trial_logs, d.trial_states) == (tmp_path / "trials", tmp_path / "states")
    assert d.quick_path(1, 0.79, 2000, 0).name == "c1_e0.790_n2000_s0.npz"
    assert d.quick_path(3, 0.7, 4000, 2, poly=True) == tmp_path / "quick" / "c3p_e0.700_n4000_s2.npz"
    monkeypatch.setenv("STUDIES_SPECIMEN_CACHE", str(tmp_path / "env"))
    e = SpecimenCache.default()
    assert e.trial_logs == tmp_path / "env" / "trials" and e.trial_states == tmp_path / "env" / "states"
    assert SpecimenCache.at(e.specimens) == e      # the default folder keeps the default trial places
    assert math.isfinite(C1.target_Pa)
