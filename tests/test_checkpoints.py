"""Checkpoints for everything (issue 8, part 3): one exact state format produced in C++
(get_state / set_state) with walls, their controllers, wall-contact history, gravity and the
step count, stored by engine_ext.state_io. A walled run killed with SIGKILL resumes bit for bit;
damaged files and inconsistent states are refused whole."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import engine_ext as ee
from engine_ext import state_io

# A walled scene: periodic in x and y, a floor and a lid; 120 spheres poured under gravity, then
# the lid's stress servo presses them to 5 kPa. Checkpoints every CHUNK steps; a rerun resumes.
POUR_SCRIPT = textwrap.dedent("""
    import sys
    from pathlib import Path
    import numpy as np
    import engine_ext as ee
    from engine_ext import state_io

    out, total, chunk, pour = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    rng = np.random.default_rng(7)
    idx = np.stack(np.meshgrid(np.arange(4), np.arange(4), np.arange(8), indexing="ij"), -1).reshape(-1, 3)
    x = (idx + 0.5) * 1.0e-3 + 0.1e-3 * rng.uniform(-1, 1, idx.shape) + np.array([0, 0, 0.5e-3])
    r = 4e-4 * (1 + 0.1 * rng.uniform(-1, 1, len(x)))
    walls = [ee.wall(0.0, +1, young_Pa=1e7, mu=0.3, mu_rolling=0.1),
             ee.wall(9.5e-3, -1, young_Pa=1e7, mu=0.3, mu_rolling=0.1)]
    sim = ee.simulation(x, r, np.diag([4e-3, 4e-3, 1e-2]), periodic=(True, True, False), walls=walls,
                        material=ee.material(young_Pa=1e7, density_kg_m3=2650, restitution=0.3, mu=0.5,
                                             mu_rolling=0.3),
                        options=ee.options(gravity_m_per_s2=(0, 0, -9.81), local_damping=0.1))
    ck = out / "checkpoint.npz"
    if ck.exists():
        state, meta, _ = state_io.load(ck)
        sim.set_state(state)
    while sim.step_count < total:
        if sim.step_count == pour:
            sim.set_wall_servo(1, 5e3, max_speed_m_per_s=0.2, stress_tolerance=1e-3, hold_steps=10**9)
        n = min(chunk, total - sim.step_count, (pour - sim.step_count) if sim.step_count < pour else chunk)
        sim.run(n)
        state_io.save(ck, sim.get_state(), meta={"step": sim.step_count})
    state_io.save(out / "final.npz", sim.get_state())
""")

TOTAL, CHUNK, POUR = 150000, 10000, 90000


def _env():
    return {**os.environ, "OMP_NUM_THREADS": "1"}  # engine_ext comes from the .pth that setup installs


def _run(out, wait=True):
    out.mkdir(parents=True, exist_ok=True)
    script = out.parent / "pour.py"
    script.write_text(POUR_SCRIPT)
    cmd = [sys.executable, str(script), str(out), str(TOTAL), str(CHUNK), str(POUR)]
    if wait:
        subprocess.run(cmd, check=True, env=_env(), timeout=600)
        return None
    return subprocess.Popen(cmd, env=_env())


def _states_equal(a, b):
    assert set(a) == set(b)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("pour") / "whole"
    _run(out)
    return state_io.load(out / "final.npz")[0], out


def test_walled_pour_killed_and_resumed_is_bitwise_equal(uninterrupted, tmp_path):
    """Pour under gravity, settle, then the lid's servo: killed with SIGKILL after the servo
    started (a checkpoint past the pour), rerun, it ends with the same state bit for bit as the
    uninterrupted run (positions, velocities, walls, wall-contact history, servo state, counters)."""
    whole, _ = uninterrupted
    out = tmp_path / "killed"
    proc = _run(out, wait=False)
    ck = out / "checkpoint.npz"
    deadline = time.time() + 300
    while time.time() < deadline:
        if ck.exists():
            try:
                if state_io.load(ck)[1]["step"] >= POUR + CHUNK:
                    break
            except state_io.StateFileError:
                pass  # being replaced right now
        if proc.poll() is not None:
            pytest.fail("the run ended before it could be killed")
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "final.npz").exists()
    killed_at = state_io.load(ck)[1]["step"]
    assert POUR < killed_at < TOTAL
    _run(out)
    resumed = state_io.load(out / "final.npz")[0]
    _states_equal(whole, resumed)
    assert resumed["step_count"] == TOTAL and resumed["wall_control"][1, 0] == 3  # the servo came back
    assert np.abs(resumed["gravity_m_per_s2"]).max() == pytest.approx(9.81)
    # it did pour, settle and get pressed: the lid carries load, the floor that plus the weight
    lid, floor = resumed["wall_sums"][1, 0], resumed["wall_sums"][0, 0]
    assert lid > 0 and floor > lid


def test_damaged_walled_checkpoints_are_refused_whole(uninterrupted, tmp_path):
    """A truncated file, a flipped byte, and a state whose wall contact names a wall that does not
    exist are each refused with an error naming the cause; the Simulation they were to be loaded
    into is left exactly as it was."""
    _, out = uninterrupted
    good = (out / "final.npz").read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good[: len(good) // 3])
    with pytest.raises(state_io.StateFileError, match="not a readable"):
        state_io.load(cut)
    flipped = bytearray(good)
    flipped[len(good) // 2] ^= 0x40
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(state_io.StateFileError):
        state_io.load(bad)
    state = state_io.load(out / "final.npz")[0]
    x = np.asarray(state["positions_m"])
    sim = ee.simulation(x, [4e-4] * len(x), np.diag([4e-3, 4e-3, 1e-2]), periodic=(True, True, False),
                        walls=[ee.wall(0.0, +1, young_Pa=1e7), ee.wall(9.9e-3, -1, young_Pa=1e7)],
                        material=ee.material(young_Pa=1e7))
    before = sim.get_state()
    tampered = dict(state)
    ids = np.array(state["wall_contact_ids"])
    ids[-1, 0] = 7
    tampered["wall_contact_ids"] = ids
    with pytest.raises(ValueError, match="wall contact .* out of range"):
        sim.set_state(tampered)
    _states_equal(before, sim.get_state())
    missing = {k: v for k, v in state.items() if k != "wall_spec"}
    with pytest.raises(ValueError, match="'wall_spec' is missing"):
        sim.set_state(missing)
    _states_equal(before, sim.get_state())


def test_version_1_states_load_on_periodic_scenes_only():
    """A version-1 state (the format before walls: no wall, controller or gravity entries) restores
    a periodic scene exactly, and is refused by a walled scene."""
    rng = np.random.default_rng(3)
    idx = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (idx + 0.5) * 2.5e-3 + 0.2e-3 * rng.uniform(-1, 1, idx.shape)
    sim = ee.simulation(x, [1e-3] * len(x), np.eye(3) * 1e-2, material=ee.material(young_Pa=1e8))
    sim.set_velocity_gradient(np.diag([-5.0, -5.0, -5.0]))
    sim.run(2000)
    v2 = sim.get_state()
    v1 = {k: v for k, v in v2.items() if k in V1_KEYS}
    v1["state_version"] = 1
    other = ee.simulation(x, [1e-3] * len(x), np.eye(3) * 1e-2, material=ee.material(young_Pa=1e8))
    other.set_velocity_gradient(np.diag([-5.0, -5.0, -5.0]))
    other.set_state(v1)
    sim.run(500)
    other.run(500)
    assert np.array_equal(sim.positions_m, other.positions_m)
    walled = ee.simulation(x, [1e-3] * len(x), np.diag([1e-2, 1e-2, 1.2e-2]), periodic=(True, True, False),
                           walls=[ee.wall(0.0, +1), ee.wall(1.15e-2, -1)], material=ee.material(young_Pa=1e8))
    with pytest.raises(ValueError, match="state_version 1 map has no walls"):
        walled.set_state(v1)


V1_KEYS = {"state_version", "positions_m", "velocities_m_per_s", "spins_rad_per_s", "cell_H_m", "step_map",
           "cell_H_inv", "volume_target_m3", "time_s", "step_count", "dt_s", "dt_prev_s", "pair_ij", "pair_image",
           "pair_flags", "pair_scalars", "pair_tangential_force_N", "pair_rolling_moment_Nm", "pair_force_on_i_N",
           "pair_torque_on_i_Nm", "pair_torque_on_j_Nm", "x_at_build_m", "H_at_build_inv", "neighbor_rebuilds",
           "energy_totals", "acc_scalars", "acc_strain", "acc_last_increment", "acc_last_stress_Pa", "stress_Pa",
           "forces_N", "torques_Nm"}
