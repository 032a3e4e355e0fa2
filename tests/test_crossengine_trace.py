"""The cross-engine trace (verify/crossengine_trace.py): the two YADE-side switches it adds
(studies/interop/yade_switches.py, parameters of yade_reference.py) do exactly what they claim, and on the 200-sphere test
specimen the traced terms make the whole difference between engine_ext and YADE. Real YADE in
subprocesses, never mocked; skipped only when `yade` is not installed. About 25 s on 2 cores
(warm specimen cache)."""
import json
import shutil
import textwrap

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("yade") is None, reason="yade is not installed")

from studies.interop.yade_runner import run_yade_script  # noqa: E402

SPIN_SCRIPT = textwrap.dedent(r"""
    import json
    import numpy as np
    from studies.interop import yade_reference as yr
    import yade
    O = yade.Omega()
    p = yr.merged({"dt": 1e-6, "gamma0": 0.01, "freq": 2.0e3, "affine_spin": SPIN})
    pk = {"positions_m": np.array([[0.004, 0.006, 0.005]]), "radii_m": np.array([9e-4]),
          "cell_H_m": np.diag([0.01, 0.01, 0.01])}
    O, mat, dt = yr.build_scene(pk, p)
    yr.install_shear(yr.CyclicShear(p))
    rows = []
    for k in range(60):
        O.run(1, True)
        rows.append([float(O.cell.velGrad[1, 0]), float(O.bodies[0].state.angVel[0]),
                     float(O.bodies[0].state.angVel[1]), float(O.bodies[0].state.angVel[2])])
    json.dump(rows, open(OUT, "w"))
    """)


@pytest.mark.parametrize("spin", [True, False])
def test_affine_spin_switch(tmp_path, spin):
    """A free sphere in the sheared periodic cell: with YADE's own kinematics its spin is half the
    curl of the imposed field, L10/2 about z, after every step (to 1e-12 of it); with
    affine_spin = False it stays at zero (round-off of the subtraction, 1e-12 of L10/2)."""
    out = str(tmp_path / "spin.json")
    script = tmp_path / "spin.py"
    script.write_text(SPIN_SCRIPT.replace("SPIN", repr(spin)).replace("OUT", repr(out)))
    run_yade_script(str(script), [], threads=1, timeout_s=60)
    rows = np.array(json.load(open(out)))
    L10, w = rows[:, 0], rows[:, 1:]
    scale = 0.5 * np.abs(L10).max()
    assert scale > 10.0  # the program sheared the cell (gamma0 2 pi f = 126 /s)
    assert np.abs(w[:, :2]).max() == 0.0
    if spin:
        assert np.abs(w[:, 2] - 0.5 * L10).max() <= 1e-12 * scale
    else:
        assert np.abs(w[:, 2]).max() <= 1e-12 * scale


LEVER_SCRIPT = textwrap.dedent(r"""
    import json
    import numpy as np
    from studies.interop import yade_reference as yr
    import yade
    O = yade.Omega()
    p = yr.merged({"dt": 1e-7, "mu_r": 0.3, "rolling_radius": "levers"})
    R1, R2, s = 9e-4, 6e-4, 2e-5
    pk = {"positions_m": np.array([[0.005, 0.005, 0.005], [0.005 + R1 + R2 - s, 0.005, 0.005]]),
          "radii_m": np.array([R1, R2]), "cell_H_m": np.diag([0.01, 0.01, 0.01])}
    O, mat, dt = yr.build_scene(pk, p)
    for b in O.bodies:
        b.state.blockedDOFs = "xyzXYZ"
    rows = []
    for k in range(3):
        O.run(1, True)
        i = O.interactions[0, 1]
        rows.append([float(i.geom.penetrationDepth), float(i.phys.ks), float(i.phys.kr), float(i.phys.ktw),
                     float(i.phys.maxRollPl), float(i.phys.maxTwistPl)])
    json.dump(rows, open(OUT, "w"))
    """)


def test_lever_rolling_radius(tmp_path):
    """rolling_radius = 'levers' on two unequal spheres: from the contact's second step on, k_r =
    k_tw = R_r^2 k_s and both caps mu_r R_r with engine_ext's R_r = l1 l2/(l1 + l2), l_i = R_i -
    s/2 (Eq. 3.18), to 1e-12; in its first step YADE's own alphaKr R1 R2 k_s and mu_r/2 min R."""
    out = str(tmp_path / "lev.json")
    script = tmp_path / "lev.py"
    script.write_text(LEVER_SCRIPT.replace("OUT", repr(out)))
    run_yade_script(str(script), [], threads=1, timeout_s=60)
    rows = np.array(json.load(open(out)))
    R1, R2, mu_r = 9e-4, 6e-4, 0.3
    s, ks = rows[0, 0], rows[0, 1]
    assert abs(s / 2e-5 - 1) < 1e-9
    assert abs(rows[0, 2] / (0.25 * R1 * R2 * ks) - 1) < 1e-12
    assert abs(rows[0, 4] / (0.5 * mu_r * min(R1, R2)) - 1) < 1e-12
    l1, l2 = R1 - 0.5 * s, R2 - 0.5 * s
    Rr = l1 * l2 / (l1 + l2)
    for row in rows[1:]:
        for got, want in ((row[2], Rr * Rr * ks), (row[3], Rr * Rr * ks), (row[4], mu_r * Rr), (row[5], mu_r * Rr)):
            assert abs(got / want - 1) < 1e-12, (got, want)
    # the two definitions differ by about s/R here: the switch changes something
    assert abs(rows[1, 2] / rows[0, 2] - 1) > 1e-3


def test_trace_on_the_test_specimen():
    """400 steps of crossengine's cycle on the 200-sphere test specimen: with twisting, YADE's
    affine spin and the radii-based R_r off, engine_ext and YADE agree within 3 x the engine's
    own divergence from 1e-12 (measured 0.09 x); the twisting cap alone (the other two off) is
    more than 1e3 x the floor (measured 3e7 x); without rolling resistance, YADE's affine spin is
    more than 1e3 x the floor (9e5 x) and without it the difference is within 3 x (0.16 x)."""
    from verify import crossengine_trace as T

    def run(**kw):
        return T.run_variant(kw, 400 / T.STEPS_PER_CYCLE, kind="test")
    all_off = run(twisting=False, yade_extra=T.ALL_YADE_OFF)
    cap = run(yade_extra=T.ALL_YADE_OFF)
    nr = run(mu_r=0.0)
    nr_off = run(mu_r=0.0, yade_extra=T.SPIN_OFF)
    assert all_off["floor"] < 1e-6  # the window is short enough for the floor to be small
    assert all_off["diff_over_floor"] <= 3.0, all_off
    assert cap["diff_over_floor"] >= 1e3, cap
    assert nr["diff_over_floor"] >= 1e3, nr
    assert nr_off["diff_over_floor"] <= 3.0, nr_off
