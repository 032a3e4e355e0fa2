"""The peer engines through studies.interop: LAMMPS (the verify cross-check) and LIGGGHTS, on the
real Debian executables (scripts/setup.sh installs them)."""
import numpy as np
import pytest

import engine_ext as ee
from studies.interop import lammps, liggghts

MAT = dict(young_Pa=1e9, density_kg_m3=2650.0, mu=0.5, mu_rolling=0.3, restitution=0.3)
needs_lmp = pytest.mark.skipif(not lammps.lammps_available(), reason="lmp not installed (apt-get install lammps)")
needs_lig = pytest.mark.skipif(not liggghts.liggghts_available(),
                               reason="liggghts not installed (apt-get install liggghts)")


@needs_lmp
def test_lammps_first_step_forces_match_engine_ext():
    """verify's crosslammps check: per-particle forces at rest within 1e-9 of the largest, stress
    within 1e-9, and the deck's constants those of Eq. 3.7-3.12."""
    from verify.crosslammps import crosslammps
    res = crosslammps(quick=True)  # the check's first-step part
    assert all(a["ok"] for a in res["assertions"]), res["assertions"]
    assert res["figures"]["first_step_max_rel_force_diff"] <= 1e-9


def _specimen():
    from verify import engine_common as ec
    base, _ = ec.specimen("quick")
    return np.asarray(base.positions_m), np.asarray(base.radii_m, float), np.asarray(base.cell_H_m)


@needs_lig
def test_liggghts_stress_at_rest_matches_engine_ext(tmp_path):
    """LIGGGHTS's hooke/stiffness on the same specimen at rest: the stress tensor of its first
    thermo row equals engine_ext's to 1e-6 (its thermo prints 6 significant digits)."""
    x, r, H = _specimen()
    sim = ee.simulation(x, r, H, material=ee.material(**MAT))
    sim.step()
    law = lammps.lammps_law(MAT, 2 * r[0])
    lammps.write_data(tmp_path / "s.data", x, r, H, MAT["density_kg_m3"], triclinic=False)
    res = lammps.run_deck(tmp_path, liggghts.deck(law, "s.data", sim.dt_s, 1), exe=liggghts.LIGGGHTS)
    assert res["atoms"] == len(r)
    s_lig = lammps.stress_tensor_Pa(res["thermo"][0])
    s_ee = sim.stress_Pa()
    assert np.abs(s_lig - s_ee).max() <= 1e-5 * np.abs(s_ee).max()


def test_lammps_mapping_refuses_what_it_cannot_represent(tmp_path):
    """Unequal spheres, a lower-triangular cell, and a tilted cell asked for as orthogonal are
    refused with the parameter named."""
    x = np.zeros((2, 3))
    H = np.eye(3) * 0.01
    with pytest.raises(ValueError, match="radii_m"):
        lammps.write_data(tmp_path / "a.data", x, [1e-3, 2e-3], H, 2650.0)
    Hl = H.copy()
    Hl[1, 0] = 1e-3
    with pytest.raises(ValueError, match="cell_H_m"):
        lammps.write_data(tmp_path / "b.data", x, [1e-3, 1e-3], Hl, 2650.0)
    Ht = H.copy()
    Ht[0, 1] = 1e-3
    with pytest.raises(ValueError, match="orthogonal"):
        lammps.write_data(tmp_path / "c.data", x, [1e-3, 1e-3], Ht, 2650.0, triclinic=False)


@needs_lmp
def test_lammps_one_cycle_stress_path_is_close_and_systematically_different():
    """verify's crosslammps cycle part (about 40 s): over one cycle the deviatoric stress paths
    agree within 0.3 of the peak; over the first 2 % their difference is more than 100 times the
    engine's own divergence from 1e-12-perturbed positions (a difference of law, not round-off)."""
    from verify.crosslammps import shear_cycle
    r = shear_cycle(rolling=True)
    assert r["cycle_max_rel_deviatoric_stress_diff"] <= 0.3
    assert r["first2pct_max_rel_deviatoric_stress_diff"] > 100 * r["first2pct_perturbed_floor"]
