"""The periodic twin matched to the box's measurement cube in K0 as well as in e (issue 27, item 5).

The periodic twin (box_study.periodic_twin) is K0-consolidated at the cube's e, and comes out at
the K0 its preparation gives (0.66 at quick size, against the box cube's 0.53). This module
takes that specimen and moves its stress to the cube's K0 at the same p' by two servos in
turn, with the study's friction (the thesis's mu = 0.5, mu_r = 0.35):
  1. sigma_z to the target 3 p' / (1 + 2 K0), the lateral strains held;
  2. the mean stress to p', by the lateral strains, the vertical strain held;
until both hold within the tolerance after step 2. The path changes e a little (plastic volume
change under the rise of q); the file records the e it ends at, beside the cube's.

    /usr/bin/python3 -m studies.campaign1.k0_twin --size quick --label e0.79
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from engine_ext.atomic_io import atomic_write_text

from studies import specimen as S
from studies.campaign1 import box_study
from studies.campaign1.config import CAMPAIGN as C
from studies.core.runner import log
from studies.specimen.procedure import DEFAULT_PROCEDURE, stress_summary, void_ratio

PROCEDURE = "studies.campaign1.k0_twin (periodic twin, then sigma_z and p' servos in turn to the box cube's K0)"
TOLERANCE = 0.01          # relative, on sigma_z and on p' after a round
MAX_ROUNDS = 12


def stress_state(sim) -> dict:
    st = stress_summary(sim)
    return dict(p_kPa=st["p_Pa"] / 1e3, sigma_z_kPa=st["sigma_z_Pa"] / 1e3, K0=st["K0"], e=float(void_ratio(sim)))


def match_k0(sim, K0_target: float, p_target_Pa: float = 1e5, tolerance: float = TOLERANCE,
             max_rounds: int = MAX_ROUNDS, quiet: bool = False) -> dict:
    """Servos sigma_z, then p' by the lateral strains, in turn, until both hold (see module doc)."""
    from studies.specimen.prepare import consolidate
    if not 0.2 <= K0_target <= 2.0:
        raise ValueError(f"K0_target = {K0_target}: allowed [0.2, 2]")
    sz_target = 3.0 * p_target_Pa / (1.0 + 2.0 * K0_target)
    rate = DEFAULT_PROCEDURE.rate_for(DEFAULT_PROCEDURE.hold_inertial_number, C)
    o = sim.options
    o.local_damping = DEFAULT_PROCEDURE.local_damping    # as in the K0 hold of the twin's own preparation
    sim.options = o
    rounds, converged = [], False
    for k in range(max_rounds):
        for target, axes, mean in ((sz_target, (False, False, True), False), (p_target_Pa, (True, True, False), True)):
            consolidate(sim, target, axes=axes, on_mean_stress=mean, max_strain_rate_per_s=rate,
                        max_steps=400_000, label=f"K0 twin round {k}", quiet=True, hold_steps=200)
        st = stress_state(sim)
        rounds.append(dict(st, steps=int(sim.step_count)))
        log(f"[K0 twin] round {k}: p' = {st['p_kPa']:.2f} kPa, sigma_z = {st['sigma_z_kPa']:.2f} kPa "
            f"(target {sz_target / 1e3:.2f}), K0 = {st['K0']:.3f}, e = {st['e']:.4f}", quiet)
        converged = (abs(st["sigma_z_kPa"] * 1e3 / sz_target - 1) < tolerance and
                     abs(st["p_kPa"] * 1e3 / p_target_Pa - 1) < tolerance)
        if converged:
            break
    o = sim.options
    o.local_damping = 0.0
    sim.options = o
    return dict(rounds=rounds, converged=converged)


def make(size: str = "quick", label: str = "e0.79", cache=None, quiet: bool = False) -> Path:
    rep = box_study.box_report(size, label, cache)
    K0_cube, e_cube = float(rep["regions"]["cube"]["K0"]), float(rep["regions"]["cube"]["e"])
    src, _, _ = box_study.periodic_twin(size, label, cache)     # checked (or made) once
    out = Path(src).with_name(Path(src).stem + "_K0match.npz")
    t0 = time.perf_counter()
    sim = S.load_simulation(src, threads=1)
    sim.material = C.material()
    before = stress_state(sim)
    res = match_k0(sim, K0_cube, quiet=quiet)
    after = stress_state(sim)
    rec = dict(source_specimen=str(Path(src).name), box_specimen=label, size=size, K0_cube=K0_cube, e_cube=e_cube,
               before=before, after=after, converged=res["converged"], rounds=res["rounds"],
               tolerance=TOLERANCE, wall_time_s=time.perf_counter() - t0)
    S.save_simulation(sim, out, C, procedure=PROCEDURE, parameters=rec, seed=0)
    atomic_write_text(out.with_suffix(".report.json"), json.dumps(rec, indent=1, default=float))
    log(f"[K0 twin] {out}: e {before['e']:.4f} -> {after['e']:.4f} (cube {e_cube:.4f}), "
        f"K0 {before['K0']:.3f} -> {after['K0']:.3f} (cube {K0_cube:.3f}), p' {after['p_kPa']:.2f} kPa", quiet)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="studies.campaign1.k0_twin", description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", choices=("quick", "reference"), default="quick")
    ap.add_argument("--label", default="e0.79", help="the box specimen (thesis_search index label)")
    ap.add_argument("--cache", default=None)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        print(make(a.size, a.label, a.cache, a.quiet))
    except (KeyError, FileNotFoundError) as exc:
        print(f"k0_twin: no box specimen {a.label!r} at size {a.size} ({exc}); make it with "
              f"`/usr/bin/python3 -m studies.campaign1.thesis_search --size {a.size}`", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
