"""Engine-dependent checks of the verification suite (engine_ext, and YADE where present).

Registered in verify.registry (which imports this module as an optional one; importing it
imports the checks, so an engine that is not built makes them "not available"):

| check / part            | registered in          | helpers                | what                                              |
|-------------------------|------------------------|------------------------|---------------------------------------------------|
| restitution / simulated | verify.checks_dynamics | verify.collisions      | simulated collisions, order, calibrated damping   |
| timestep / empirical    | verify.checks_dynamics | verify.stability       | bisection on dt vs the analytic leapfrog limits   |
| inertial / sweep        | verify.checks_granular | verify.granular        | rate sweep of undrained monotonic simple shear    |
| isostatic / measured    | verify.checks_granular | verify.granular        | Z, Z_m of jammed packings vs Z_min                |
| crossengine             | verify.checks_granular | verify.crossengine     | engine_ext vs YADE: one step and one shear cycle  |
| hardcases               | verify.checks_limits   | verify.hardcases       | extreme parameters, liquefied state, large shear  |
| speed                   | verify.checks_limits   | verify.speed           | error against N, wall time, particle count        |

`quick=True` keeps every check to seconds or tens of seconds (specimens are made once and
cached under /tmp/dem_verify_cache, or $DEM_VERIFY_CACHE); `quick=False` is the size of the
report (see docs/verify_engine.md for the run times).  Also exports `flag_below_zmin(sim)`.
"""
from __future__ import annotations

from . import engine_common as ec

ec.ee()  # fail at import (-> "not available: ...") when the engine is not built

from . import checks_dynamics, checks_granular, checks_limits  # noqa: E402,F401  (they register the checks)
from .granular import flag_below_zmin  # noqa: E402,F401  (public helper of the suite)

__all__ = ["flag_below_zmin"]
