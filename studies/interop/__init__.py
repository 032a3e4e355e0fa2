"""Other engines and formats: YADE (yade_io: specimen <-> scene; yade_reference: the reference
scenes run inside `yade -x`; yade_runner: those in a subprocess), ParaView (vtk_export), LAMMPS
(lammps: the law's mapping; lammps_path, lammps_export, lammps_readback: a campaign-1 path as a
deck and back, `/usr/bin/python3 -m studies.interop.lammps_path`) and LIGGGHTS (liggghts)."""
