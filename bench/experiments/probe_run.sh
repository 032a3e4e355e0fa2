#!/bin/bash
# One run of the bench's shear scene (1 thread, reordered) on a build carrying
# pair_loop_probes.patch, with the probe knobs given as VAR=value arguments; prints the
# throughput, the phases per step and the time-stamp-counter split of the lane loop per batch
# of 32 touching pairs. Usage (repository root): bench/experiments/probe_run.sh TILES STEPS [VAR=value ...]
# e.g. bench/experiments/probe_run.sh 4,4,2 300 EE_PREPASS=5
set -e
tiles=$1; steps=$2; shift 2
env EE_TSC=1 "$@" PYTHONPATH=build/python:. /usr/bin/python3 -m bench.compare_builds --worker build/python \
  --pack bench/out/specimen_2000_seed0.npz --threads 1 --tiles "$tiles" --steps "$steps" --reorder 2>&1 |
/usr/bin/python3 -c "
import json, sys
lines = sys.stdin.read().splitlines()
t = [l for l in lines if l.startswith('TSC')][0].split()
d = json.loads([l for l in lines if l.startswith('{')][-1])
chunk, comp, wb, nb, pre = (int(t[k]) for k in (2, 4, 6, 8, 10))
ph = d['phase_us_per_step']
print('$*', 'N', d['n'], 'Mpps %.2f' % (d['pps'] / 1e6), 'pairs %.0f us, gather %.0f us' % (ph['pairs'], ph['gather']),
      '| TSC per batch: pass %.0f walk %.0f arithmetic %.0f write-back %.0f' % (pre / nb, (chunk - pre - comp - wb) / nb, comp / nb, wb / nb),
      '| sxy %.9g Pa' % d['stress_Pa'][0][1])
"
