"""Throughput of YADE's reference law (CohFrictMat, studies/interop/yade_reference.py) on a packing;
see docs/yade_reference.md.

    /usr/bin/python3 bench/yade_runner.py makepack --out /tmp/pack2000.npz --n 2000
    /usr/bin/python3 bench/yade_runner.py bench --packing /tmp/pack2000.npz --threads 1 2 --steps 2000
"""
import argparse
import json
import sys

from studies.interop.yade_runner import make_test_packing, run_yade_cyclic_shear


def _main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a1 = sub.add_parser("makepack")
    a1.add_argument("--out", required=True)
    a1.add_argument("--n", type=int, default=2000)
    a1.add_argument("--seed", type=int, default=1)
    a2 = sub.add_parser("bench")
    a2.add_argument("--packing", required=True)
    a2.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    a2.add_argument("--steps", type=int, default=2000)
    a2.add_argument("--repeat", type=int, default=1)
    a2.add_argument("--params", default="{}", help="JSON of extra parameters")
    a = ap.parse_args(argv)
    if a.cmd == "makepack":
        r = make_test_packing(a.out, n=a.n, seed=a.seed)
        print(json.dumps(r, indent=1))
        return 0
    extra = json.loads(a.params)
    rows = []
    for rep in range(a.repeat):
        for t in a.threads:
            p = dict(extra)
            p["n_steps"] = a.steps
            r = run_yade_cyclic_shear(a.packing, t, p)
            rows.append(r)
            print("threads=%d rep=%d N=%d steps=%d wall=%.3f s  %.4g particle-steps/s  Z=%.3f  dV/V=%.2e  "
                  "p=%.4g Pa  rss=%d kB" % (r["threads"], rep, r["n_particles"], r["n_steps"], r["wall_s"],
                                           r["particle_steps_per_s"], r["Z"], r["volume_rel_change"],
                                           r["p_final_Pa"], r["peak_rss_kB"]))
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_main())
