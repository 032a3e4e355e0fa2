"""Cross-engine trace: which term makes engine_ext and YADE (CohFrictMat) differ over the shear
cycle of `crossengine`, found by switching terms off in both engines until the difference falls
to the chaotic floor (as verify/crosslammps_path.py did for LAMMPS).

Same start and loading as crossengine's cycle (the quick specimen at rest, no contact history,
constant-volume gamma_xy = 0.5 % sin(2 pi f t), 6000 steps a cycle, no damping, mu = 0.5,
mu_r = 0.3). Measured per variant: max over the records of |s_ee - s_yade|_F / max |s_yade|_F
(deviatoric), beside the engine against itself from positions perturbed by 1e-12 (the floor),
over a short window (WINDOW_CYCLES, where the floor is still at 1e-9..1e-6 and a systematic
difference stands out by orders of magnitude) and, for two variants, over the whole cycle.

The three terms in which the two laws differ, and how each is switched off:

* the twisting cap: YADE's 'split' caps |M_bend| and |M_twist| apart at mu_r R/2 F_n each, the
  thesis (engine_ext) caps |M_bend + M_twist| at mu_r R_r F_n (Eq. 3.21), so a YADE contact can
  carry up to sqrt(2) times the moment. Off: twisting off in both (engine twisting=False, YADE
  alphaKtw = 0), or both caps out of reach (mu_r = 1e12; even a contact about to open has
  F_n > 0, and at mu_r = 1e3 the caps still act on those and the difference stays);
* the affine spin: YADE's NewtonIntegrator adds the spin of every change of velGrad (half its
  curl, gamma_dot/2 about z here) to every particle's angVel; engine_ext and the thesis have no
  such term, spins come from torques only. Off: YADE with affine_spin = False
  (studies/interop/yade_switches.py takes the spin off again before NewtonIntegrator);
* the rolling radius: YADE's k_r = alphaKr R1 R2 k_s and caps use the radii, engine_ext R_r from
  the lever arms R - s/2 (Eq. 3.18), a relative s/R. Off: YADE with rolling_radius = 'levers'
  (R_r of engine_ext set per contact before each InteractionLoop; a Python loop, slow).

Everything else (normal force, tangential spring and its rotation, Coulomb cap, the affine
velocity with YADE's convective term, the leapfrog) is the same: with the three terms off the
two engines stay within the floor.
"""
from __future__ import annotations

import time

from . import crossengine as X
from . import engine_common as ec
from .registry import assertion, register

ec.ee()  # fail at import (-> "not available: ...") when the engine is not built

STEPS_PER_CYCLE = 6000      # crossengine's quick cycle
WINDOW_CYCLES = 0.1         # 600 steps: the floor is still small, a systematic term is not
RECORDS_PER_CYCLE = 60      # one record every 100 steps
K_FLOOR = 3.0               # "at the floor": within 3 times the engine's own divergence
SYSTEMATIC = 1e3            # "systematic": more than 1000 times the floor
SPIN_OFF = {"affine_spin": False}
ALL_YADE_OFF = {"affine_spin": False, "rolling_radius": "levers"}

# (label, shear_cycle keywords); labels are the keys of the figures. The two marked
# "full only" are steps on the way (not asserted); the quick check leaves them out.
FULL_ONLY = ("twisting off in both", "twisting off, affine spin off")
WINDOW_VARIANTS = (
    ("full law", dict()),
    ("twisting off in both", dict(twisting=False)),
    ("twisting off, affine spin off", dict(twisting=False, yade_extra=SPIN_OFF)),
    ("twisting off, affine spin off, R_r from lever arms", dict(twisting=False, yade_extra=ALL_YADE_OFF)),
    ("twisting cap only (affine spin off, R_r from lever arms)", dict(yade_extra=ALL_YADE_OFF)),
    ("caps out of reach (mu_r = 1e12), affine spin off, R_r from lever arms", dict(mu_r=1e12, yade_extra=ALL_YADE_OFF)),
    ("no rolling resistance (mu_r = 0)", dict(mu_r=0.0)),
    ("no rolling resistance, affine spin off", dict(mu_r=0.0, yade_extra=SPIN_OFF)),
)
CYCLE_VARIANTS = (
    ("full law", dict()),
    ("twisting off, affine spin off", dict(twisting=False, yade_extra=SPIN_OFF)),
)


def run_variant(kw, n_cycles, kind="quick", steps_per_cycle=STEPS_PER_CYCLE, records_per_cycle=RECORDS_PER_CYCLE):
    """One crossengine.shear_cycle run; the difference and the floor, and the ratio."""
    t0 = time.perf_counter()
    r = X.shear_cycle(kind, steps_per_cycle=steps_per_cycle, records=records_per_cycle, n_cycles=n_cycles, **kw)
    d = r["cycle_max_rel_deviatoric_stress_diff"]
    f = r["perturbed_engine_max_rel_deviatoric_diff"]
    return {"steps": int(round(steps_per_cycle * n_cycles)), "max_rel_deviatoric_diff": d, "floor": f,
            "diff_over_floor": d / f if f > 0 else float("inf"),
            "diff_over_p0": r["cycle_max_deviatoric_diff_over_p0"], "max_abs_Z_diff": r["cycle_max_abs_Z_diff"],
            "wall_s": time.perf_counter() - t0}


@register("crossengine", part="trace", description="engine_ext against YADE: the cycle's difference traced to its terms")
def crossengine_trace(quick=False):
    if not X.yade_available():
        return {"figures": {"trace_status_yade": "not available: yade is not installed"},
                "markdown": "**Cross-engine trace**: not available — `yade` is not installed.", "assertions": []}
    # The same quick specimen and cycle in both modes: the trace names terms, a larger specimen
    # would only make the YADE-side Python loops (affine spin, lever arms) slower. Each variant
    # is one YADE process (~2 s of it start-up) and two engine runs.
    t0 = time.perf_counter()
    win = {name: run_variant(kw, WINDOW_CYCLES) for name, kw in WINDOW_VARIANTS if not (quick and name in FULL_ONLY)}
    cyc = {name: run_variant(kw, 1.0) for name, kw in CYCLE_VARIANTS}
    figs = {f"trace_window | {n} | {k}": v for n, r in win.items() for k, v in r.items()}
    figs.update({f"trace_cycle | {n} | {k}": v for n, r in cyc.items() for k, v in r.items()})
    figs["trace_wall_s"] = time.perf_counter() - t0
    full, cap = win["full law"], win["twisting cap only (affine spin off, R_r from lever arms)"]
    alloff = win["twisting off, affine spin off, R_r from lever arms"]
    nocap = win["caps out of reach (mu_r = 1e12), affine spin off, R_r from lever arms"]
    nr, nr_off = win["no rolling resistance (mu_r = 0)"], win["no rolling resistance, affine spin off"]
    c_full, c_off = cyc["full law"], cyc["twisting off, affine spin off"]
    asserts = [
        assertion(f"window: twisting, affine spin and lever arms off: difference / floor (<= {K_FLOOR:g})",
                  alloff["diff_over_floor"], K_FLOOR),
        assertion(f"window: both caps out of reach (twisting on), spin and lever arms off: difference / floor "
                  f"(<= {K_FLOOR:g}): the twisting spring itself agrees", nocap["diff_over_floor"], K_FLOOR),
        assertion(f"window: the twisting cap alone is systematic (difference / floor >= {SYSTEMATIC:g})",
                  cap["diff_over_floor"], SYSTEMATIC, ok=cap["diff_over_floor"] >= SYSTEMATIC),
        assertion("window: the twisting cap alone carries >= 80 % of the full law's difference",
                  cap["max_rel_deviatoric_diff"] / full["max_rel_deviatoric_diff"], 0.8,
                  ok=cap["max_rel_deviatoric_diff"] >= 0.8 * full["max_rel_deviatoric_diff"]),
        assertion(f"window, no rolling resistance: the affine spin is systematic (>= {SYSTEMATIC:g} x floor)",
                  nr["diff_over_floor"], SYSTEMATIC, ok=nr["diff_over_floor"] >= SYSTEMATIC),
        assertion(f"window, no rolling resistance, affine spin off: difference / floor (<= {K_FLOOR:g})",
                  nr_off["diff_over_floor"], K_FLOOR),
        assertion(f"cycle: twisting off in both and YADE's affine spin off: difference / floor (<= {K_FLOOR:g})",
                  c_off["diff_over_floor"], K_FLOOR),
        assertion(f"cycle: the full law stands above the floor (difference / floor > {K_FLOOR:g})",
                  c_full["diff_over_floor"], K_FLOOR, ok=c_full["diff_over_floor"] > K_FLOOR),
    ]
    rows = [f"| {n} | {r['steps']} | {r['max_rel_deviatoric_diff']:.2e} | {r['floor']:.2e} | {r['diff_over_floor']:.2g} |"
            for n, r in list(win.items())]
    rows += [f"| **whole cycle**: {n} | {r['steps']} | {r['max_rel_deviatoric_diff']:.2e} | {r['floor']:.2e} | "
             f"{r['diff_over_floor']:.2g} |" for n, r in cyc.items()]
    md = ["**Cross-engine trace** (verify/crossengine_trace.py): crossengine's cycle from the same start (quick "
          f"specimen at rest, no history, gamma_xy = 0.5 %, {STEPS_PER_CYCLE} steps a cycle), with terms switched "
          f"off in both engines, over the first {WINDOW_CYCLES:g} cycle and over the whole cycle. max |s_ee - "
          "s_YADE| / max |s_YADE| (deviatoric), beside engine_ext against itself from 1e-12 (floor):", "",
          "| variant | steps | vs YADE | floor | ratio |", "|---|---|---|---|---|", *rows, "",
          "The term is the **twisting cap**: YADE's 'split' caps the bending and the twisting moment apart "
          "(mu_r R/2 F_n each), the thesis caps their sum at mu_r R_r F_n (Eq. 3.21). Alone (the other two terms "
          f"off) it gives {cap['max_rel_deviatoric_diff']:.1e} of the full law's {full['max_rel_deviatoric_diff']:.1e}; "
          f"with both caps out of reach the twisting springs agree to {nocap['diff_over_floor']:.2g} x the floor. "
          "Two smaller terms remain when twisting is off: YADE's affine spin (NewtonIntegrator adds half the curl "
          "of every change of velGrad to each angVel; without rolling resistance it is the whole difference, "
          f"{nr['max_rel_deviatoric_diff']:.1e} against {nr_off['max_rel_deviatoric_diff']:.1e} without it) and the "
          "rolling radius (radii against the lever arms R - s/2, s/R in k_r and the cap). With all three off the "
          f"difference is {alloff['diff_over_floor']:.2g} x the floor; over the whole cycle, twisting and the "
          f"affine spin off give {c_off['diff_over_floor']:.2g} x the floor against {c_full['diff_over_floor']:.2g} x "
          "for the full law."]
    return {"figures": figs, "assertions": asserts, "markdown": "\n".join(md)}
