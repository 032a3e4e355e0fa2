"""A specimen file to YADE (scene, O.save, read back, compared) and to ParaView (legacy VTK)."""
from __future__ import annotations

from typing import Tuple

import numpy as np

from studies.specimen.format import load_specimen


def yade_round_trip(specimen_path, yade_path) -> dict:
    """Specimen -> YADE scene (studies.interop.yade_io.specimen_to_yade) -> O.save(yade_path) ->
    O.reset -> O.load -> specimen_from_yade; returns the largest differences. Needs YADE in
    this process (plain python3 works: studies.interop.yade_io.import_yade adds the Debian path)."""
    from studies.interop.yade_io import import_yade, specimen_from_yade, specimen_to_yade
    y = import_yade()
    O = y.O
    spec = load_specimen(str(specimen_path))
    ids = specimen_to_yade(spec, O)
    O.save(str(yade_path))
    O.reset()
    O.load(str(yade_path))
    back = specimen_from_yade(O, include_contacts=False, procedure="studies.specimen.yade_round_trip")
    order = np.argsort(ids["sphere_ids"])
    rel = lambda a, b: float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))  # noqa: E731
    out = {"yade_file": str(yade_path), "n_particles": back.n_particles, "n_yade_bodies": len(O.bodies),
           "positions_rel_diff": rel(back.positions_m, spec.positions_m[order]),
           "radii_rel_diff": rel(back.radii_m, spec.radii_m[order]),
           "velocities_max_abs_diff": float(np.max(np.abs(back.velocities_m_per_s - spec.velocities_m_per_s[order]))),
           "cell_H_equal": bool(np.array_equal(back.cell_H_m, spec.cell_H_m)),
           "void_ratio_specimen": spec.summary()["void_ratio"], "void_ratio_yade": back.summary()["void_ratio"],
           "yade_material": ids["material_used"]}
    return out


def export_vtk(specimen_path, base, binary: bool = False) -> Tuple[str, str]:
    """ParaView files BASE_spheres.vtk (with per-particle contact count) and BASE_cell.vtk."""
    from studies.interop.vtk_export import export_specimen_vtk
    spec = load_specimen(str(specimen_path))
    cnt = np.zeros(spec.n_particles)
    c = spec.contacts
    if len(c):
        np.add.at(cnt, c.i, 1)
        np.add.at(cnt, c.j[c.j >= 0], 1)
    return export_specimen_vtk(spec, str(base), binary=binary, scalars={"n_contacts": cnt})


