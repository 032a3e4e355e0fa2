"""Wall-time and memory requests of a campaign-1 table row, from what the runs have measured.

    steps  = sum over the row's paths of max_cycles / (f dt)     (dt of Eq. 3.23, N = 15)
    wall   = SAFETY_TIME * steps * n / (pps_1t * speedup(threads)) + MARGIN_S
    memory = SAFETY_MEM * (BASE_MB + n * MB_PER_PARTICLE)

pps_1t (particle-steps per second on one thread) is the smallest measured among the
summary.json files of earlier campaign-1 runs (their `steps_per_s` times `n_particles`,
divided by the speedup of their threads), searched under the row's `out` folder and
results/campaign1; else the bench's `ext_pps_1t` (bench/out/bench.json); else PPS_FALLBACK.
A row's own `max_wall` caps the wall request (the run stops itself there with a checkpoint).
The source of each figure is recorded with the submission.

Measured on this project's 2-core VM (docs/cluster.md): a campaign-1 YADE process holds
about 300 MB (maximum resident set of `yade -n -x studies/rayleigh.py` for 400 and
2000 spheres: 299 and 301 MB); engine_ext's state is about 1 kB per particle
(bench: ext_bytes_per_particle 928 B); two threads gave 1.2-1.8x one.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from studies import REPO_ROOT as ROOT

SAFETY_TIME = 2.0          # cluster nodes and shared machines differ from where pps was measured
SAFETY_MEM = 1.5
MARGIN_S = 900.0           # specimen (made on first use), outputs, figures
BASE_MB = 300.0            # a YADE process with numpy, matplotlib and engine_ext
MB_PER_PARTICLE = 0.002    # engine state, contact history, the run's rows (about 2 kB per particle)
PPS_FALLBACK = 1.0e6       # a cautious guess (a quarter of this VM's one-thread figure)
THREAD_EFFICIENCY = 0.5    # each thread beyond the first counts half (measured 0.2-0.8 on 2 cores)


def speedup(threads: int) -> float:
    return 1.0 + THREAD_EFFICIENCY * (max(1, int(threads)) - 1)


def time_step_s() -> float:
    """Eq. 3.23 for the campaign-1 spheres (dt = pi / (2 N) sqrt(m* / k_n), N = 15), as the engine
    takes it for them: its own critical_timestep, walls of the campaign's E included."""
    import engine_ext as ee
    from studies.campaign1.config import CAMPAIGN as C, STEPS_PER_CYCLE_N
    return ee._core.critical_timestep([0.5 * C.diameter_m], C.material(), [C.wall_young_Pa],
                                      STEPS_PER_CYCLE_N)["dt_s"]


def measured_pps_1t(roots) -> tuple:
    """(pps per thread, where from) over earlier runs' summary.json files under roots."""
    best = None
    for root in roots:
        root = Path(root)
        if not root.is_dir():
            continue
        for p in root.rglob("summary.json"):
            try:
                s = json.loads(p.read_text())
                sps, n = s.get("steps_per_s"), s.get("n_particles")
                th = (s.get("parameters") or {}).get("threads", 1)
            except (OSError, ValueError, AttributeError):
                continue
            if s.get("engine", "engine_ext") != "engine_ext" or not sps or not n:
                continue
            pps = float(sps) * float(n) / speedup(th)
            if best is None or pps < best[0]:
                best = (pps, str(p))
    if best:
        return best
    bench = ROOT / "bench" / "out" / "bench.json"
    try:
        v = json.loads(bench.read_text()).get("ext_pps_1t")
        if v:
            return float(v), str(bench)
    except (OSError, ValueError):
        pass
    return PPS_FALLBACK, "PPS_FALLBACK (no measurement found)"


def row_request(cfgs, threads, out_dir=None, max_wall_s=None) -> dict:
    """Wall time (s) and memory (MB) for one row: cfgs, the run configurations of its paths
    (studies.campaign1.config.run_config)."""
    dt = time_step_s()
    steps = sum(c["max_cycles"] / (c["frequency_hz"] * dt) for c in cfgs)
    n = max(c["n_particles"] for c in cfgs)
    roots = ([out_dir] if out_dir else []) + [ROOT / "results" / "campaign1"]
    pps, src = measured_pps_1t(roots)
    wall = SAFETY_TIME * steps * n / (pps * speedup(threads)) + MARGIN_S
    if max_wall_s:
        wall = min(wall, float(max_wall_s) + 600.0)
    mem = SAFETY_MEM * (BASE_MB + n * MB_PER_PARTICLE)
    return dict(time_s=float(math.ceil(wall / 60.0) * 60.0), mem_mb=int(math.ceil(mem / 100.0) * 100),
                steps=steps, n_particles=n, pps_1t=pps, pps_source=src, dt_s=dt)
