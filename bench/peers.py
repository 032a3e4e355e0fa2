"""The bench's peer engines on its specimen: LAMMPS (1 and 2 MPI ranks) and LIGGGHTS (1 rank),
through the one mapping of the thesis law in studies.interop (the cross-check uses it too).

    run_lammps(pack, steps, ranks, dt_s, workdir) -> dict (pps, wall_s, law, stress_kPa)
    run_liggghts(pack, steps, dt_s, workdir) -> dict
"""
from __future__ import annotations

from pathlib import Path

from studies.interop import lammps, liggghts

WARMUP = 200


def _law(params, pack):
    return lammps.lammps_law(params, 2.0 * float(pack["radii_m"][0]))


def _stress_kPa(res):
    """The last thermo row as a compression-positive stress tensor, kPa."""
    if not res["thermo"]:
        return None
    return (lammps.stress_tensor_Pa(res["thermo"][-1]) / 1e3).tolist()


def run_lammps(pack, params, steps, ranks, dt_s, gamma0, freq_hz, workdir) -> dict:
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    law = _law(params, pack)
    lammps.write_data(workdir / "specimen.data", pack["positions_m"], pack["radii_m"], pack["cell_H_m"],
                      params["density_kg_m3"])
    text = lammps.deck(law, "specimen.data", dt_s, steps, warmup=WARMUP, gamma_xy=gamma0, frequency_hz=freq_hz,
                       ly_m=float(pack["cell_H_m"][1][1]))
    res = lammps.run_deck(workdir, text, ranks=ranks)
    return dict(pps=res["pps"], wall_s=res["wall_s"], steps=res["steps"], ranks=ranks, atoms=res["atoms"],
                stress_kPa=_stress_kPa(res), deck=str(workdir / "in.bench"), law=law,
                law_differences=[dict(term=t, thesis=a, lammps=b) for t, a, b in lammps.LAW_DIFFERENCES])


def run_liggghts(pack, params, steps, dt_s, gamma0, freq_hz, workdir) -> dict:
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    law = _law(params, pack)
    lammps.write_data(workdir / "specimen.data", pack["positions_m"], pack["radii_m"], pack["cell_H_m"],
                      params["density_kg_m3"], triclinic=False)
    text = liggghts.deck(law, "specimen.data", dt_s, steps, warmup=WARMUP, gamma_xy=gamma0, frequency_hz=freq_hz,
                         lx_m=float(pack["cell_H_m"][0][0]))
    res = lammps.run_deck(workdir, text, ranks=1, exe=liggghts.LIGGGHTS)
    return dict(pps=res["pps"], wall_s=res["wall_s"], steps=res["steps"], ranks=1, atoms=res["atoms"],
                stress_kPa=_stress_kPa(res), deck=str(workdir / "in.bench"), law=law,
                law_differences=[dict(term=t, thesis=a, liggghts=b) for t, a, b in liggghts.LAW_DIFFERENCES])
