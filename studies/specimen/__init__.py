"""K0-consolidated periodic specimens at a target void ratio, as a tested step that writes a file.

Command line (compression-positive stresses, SI units in files, kPa in reports)::

    /usr/bin/python3 -m studies.specimen --campaign 1 --e 0.79 --n 2000 --out FILE.npz [--report R.json]
                                [--seed S] [--threads T] [--poly] [--quiet]
    /usr/bin/python3 -m studies.specimen family --campaign 1 --e 0.79 --out DIR [--sizes 1000,2000,...]
    /usr/bin/python3 -m studies.specimen report FILE.npz [--out R.json]      # report of a saved specimen
    /usr/bin/python3 -m studies.specimen inspect FILE.npz                    # its summary, material, provenance
    /usr/bin/python3 -m studies.specimen yade FILE.npz OUT.yade.gz          # YADE scene, O.save, read back, compare
    /usr/bin/python3 -m studies.specimen vtk FILE.npz BASE [--binary]        # ParaView files BASE_spheres.vtk, BASE_cell.vtk
    /usr/bin/python3 -m studies.specimen quick --campaign 1 --e 0.79         # cached ~2000-particle specimen

`--n 16672 --e 0.79` (campaign 1) gives the thesis-size specimen.

Procedure (procedure version PROCEDURE_VERSION; every number below is in Procedure)
------------------------------------------------------------------------------------
1. Cloud: random sequential addition (studies.specimen.prepare.random_cloud) of n spheres in a
   cubic periodic cell at solid fraction 0.30, seeded. Monodisperse d, or (--poly) the
   campaign-3 Toyoura grading (studies.physics.grading.toyoura_campaign3, D50 by mass = 1.8 mm,
   stratified sampling by number from the same seed).
2. Gas compression: a prescribed isotropic affine compression, frictionless, Cundall local
   damping 0.2, at a strain rate with inertial number I = 3e-3 at the target stress, up to
   solid fraction 0.50 (below any jamming; only a few contacts form). This state, "the
   cloud", is cached and shared by every trial of the search.
3. K0 compaction with the *compaction friction*: lateral strains held at zero
   (eps_x = eps_y = 0, L = diag(0, 0, Ldot)), a stress servo on the campaign's measure
   (p' for campaigns 1 and 2; sigma'_z for campaign 3) up to the target, max strain rate
   at I = 1e-3, until the stress is within 0.5 % and the unbalanced-force ratio < 0.05.
4. The study friction (mu, mu_r of the campaign) is restored and the K0 servo holds the
   target until the stress is within 0.2 % and the unbalanced-force ratio < 1e-3 for 100
   consecutive checks (5000 steps), max strain rate at I = 1e-4. Then the cell is
   stopped (L = 0) and local damping is switched off. The specimen is that state.

Target void ratio: the compaction-friction knob
------------------------------------------------
The thesis reached e = 0.79 and 0.75 by changing mu_r during compaction and then resetting
mu_r = 0.35. Here one monotone knob k in [0, 2] sets the friction during step 3:
  k <= 1: mu_c = k * mu (sliding), mu_r,c = 0         (frictionless ... mu, no rolling resistance)
  k >  1: mu_c = mu,  mu_r,c = (k - 1)^2 * MU_R_MAX    (the thesis's method: change mu_r only)
so for the thesis densities (which need k > 1) this IS the thesis's procedure; the first
branch extends it to denser targets. Larger k -> looser packing. The square makes e(k)
roughly linear (measured: e rises about as sqrt(mu_r,c) until it saturates near mu_r,c ~ 0.4). The knob is found by a
safeguarded secant / regula-falsi search on the end-of-consolidation e (all trials start
from the same cached cloud), to |e - e_target| <= 0.005. The first guess comes from the
measured table PRIOR_KNOB_E only, never from other searches' trials in the cache, so a
specimen depends on its key alone and not on what the cache holds. Unreachable targets are refused (TargetUnreachable) with the range measured
at k = 0 (frictionless jamming limit, e ~ 0.56 for monodisperse spheres) and k = 2.

Cache (studies.specimen.cache.SpecimenCache, passed to every function that makes or looks up a
specimen): every trial is logged in results/specimens/trials/<key>.json (small; commit it)
and its engine state kept in results/tmp/specimen_trials/<key>/ (git-ignored), so re-running
a command repeats no simulation. <key> hashes the campaign, procedure, n, seed, grading and
the engine build (engine_fingerprint(): the binary's hash, or the build string registered for a
build that moves bit for bit the same, studies.specimen.engine_build).

Files
-----
FILE.npz is a "dem-specimen" file (studies.specimen.format; docs/specimen_format.md): particles,
cell, stress (compression-positive), material (with the engine's exact material and options
under material["engine"]), contact history (the force-carrying pairs: i, j, image shift,
stored tangential force and rolling moment on i, sliding / rolling-limit flags) and
provenance (procedure, parameters, seed, engine version, git commit).
FILE.engine_state.npz (sidecar, engine_ext.state_io) holds engine_ext's exact checkpoint
(Simulation.get_state(): pair list with the whole contact history, Verlet build positions,
timestep history, accumulators). Its SHA-256 is recorded in the specimen's provenance["engine_state"], so the
pair is checked on load. load_simulation(FILE) rebuilds a Simulation and, when the sidecar is
present and verified, restores it exactly (a resumed run is bitwise equal to the
uninterrupted one); without the sidecar it rebuilds from the specimen file alone
(studies.specimen.history: positions, velocities, spins, stress and contact history matched
by (i, j, shift) in either orientation, previous normal force k_n * overlap), which is close
but not bitwise.
Velocities in the files are the fluctuating velocities; specimens are saved with L = 0, where
those equal the total velocities.

Modules (one role each): record (the specimen record), format (its dem-specimen file), history
(contact-history transfer), prepare (cloud, isotropic compaction, K0 consolidation), cache
(SpecimenCache), procedure (Procedure, cloud, one trial), search (the knob search,
make_specimen), files (save/load a simulation, the sidecar), report, build (build,
quick_specimen, family), first_use (a campaign's specimen made once), yade_vtk (YADE round trip,
VTK export), cli (this command line); the campaign records are studies.core.parameters.

Boundaries: campaign 1 is a periodic cell, as in this project. Campaigns 2 and 3 used rigid
walls top and bottom and gravity pouring in the thesis; this module makes the fully periodic
version (no walls, no gravity), K0-consolidated the same way.
"""
from studies.core.parameters import THESIS, Campaign, campaign, thesis_reference
from studies.specimen.build import FAMILY_SIZES, build, family, quick_specimen
from studies.specimen.cache import SpecimenCache
from studies.specimen.cli import main
from studies.specimen.files import (STATE_FORMAT, STATE_SUFFIX, EngineStateError, engine_walls, exact_state,
                                    load_simulation, material_record, save_simulation, specimen_walls,
                                    state_path_for)
from studies.specimen.procedure import (DEFAULT_PROCEDURE, KNOB_MAX, MU_R_MAX, PROCEDURE,
                                        PREPARATIONS, PROCEDURE_VERSION, Procedure, cache_key, check_size,
                                        compaction_friction, engine_fingerprint, make_cloud, preparation_procedure,
                                        run_trial, specimen_radii, void_ratio)
from studies.specimen.report import simulation_report, specimen_report_from_file
from studies.specimen.search import (PRIOR_KNOB_E, SearchFailed, TargetUnreachable, load_trial_log,
                                     make_specimen, search_knob)
from studies.specimen.yade_vtk import export_vtk, yade_round_trip

__all__ = [
    "PREPARATIONS", "preparation_procedure", "build", "cache_key", "Campaign", "campaign", "check_size", "compaction_friction", "DEFAULT_PROCEDURE",
    "engine_fingerprint", "engine_walls", "EngineStateError", "exact_state", "export_vtk", "family", "FAMILY_SIZES",
    "KNOB_MAX", "load_simulation", "load_trial_log", "main", "make_cloud", "make_specimen", "material_record",
    "MU_R_MAX", "PRIOR_KNOB_E", "PROCEDURE", "Procedure", "PROCEDURE_VERSION", "quick_specimen", "run_trial",
    "save_simulation", "specimen_walls", "search_knob", "SearchFailed", "simulation_report", "specimen_radii",
    "specimen_report_from_file", "SpecimenCache", "STATE_FORMAT", "state_path_for", "STATE_SUFFIX",
    "TargetUnreachable", "THESIS", "thesis_reference", "void_ratio", "yade_round_trip",
]
