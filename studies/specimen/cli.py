"""Command line of studies.specimen (`/usr/bin/python3 -m studies.specimen ...`; see its docstring)."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Optional, Sequence

from studies.specimen.build import FAMILY_SIZES, build, family, quick_specimen
from studies.specimen.cache import SpecimenCache
from studies.specimen.format import SpecimenFileError, describe
from studies.specimen.report import jsonable, print_report, specimen_report_from_file, write_json
from studies.specimen.search import SearchFailed, TargetUnreachable
from studies.specimen.yade_vtk import export_vtk, yade_round_trip


def _make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen",
                                 description="K0-consolidated periodic specimen at a target void ratio "
                                             "(subcommands: family, report, inspect, yade, vtk, quick, engine-build)")
    ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
    ap.add_argument("--e", type=float, required=True, help="target void ratio at the end of K0 consolidation")
    ap.add_argument("--n", type=int, default=2000, help="particle count (16672 for the thesis e = 0.79 size)")
    ap.add_argument("--out", required=True, help="specimen file (.npz); FILE.engine_state.npz is written beside it")
    ap.add_argument("--report", help="write the JSON report here")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--poly", action="store_true", help="campaign-3 Toyoura grading (campaigns 2 and 3)")
    ap.add_argument("--tol", type=float, default=0.005, help="tolerance on e (default 0.005)")
    ap.add_argument("--max-trials", type=int, default=8)
    ap.add_argument("--no-cache", action="store_true")
    ap.add_argument("--quiet", action="store_true")
    return ap


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    cmd = argv[0] if argv and argv[0] in ("family", "report", "inspect", "yade", "vtk", "quick", "engine-build") else None
    cache = SpecimenCache.default()     # results/specimens (STUDIES_SPECIMEN_CACHE moves the trials)
    try:
        if cmd == "family":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen family")
            ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
            ap.add_argument("--e", type=float, required=True)
            ap.add_argument("--out", required=True, help="output folder")
            ap.add_argument("--sizes", default=",".join(map(str, FAMILY_SIZES)))
            ap.add_argument("--seed", type=int, default=0)
            ap.add_argument("--threads", type=int, default=1)
            ap.add_argument("--poly", action="store_true")
            ap.add_argument("--quiet", action="store_true")
            a = ap.parse_args(argv[1:])
            res = family(a.campaign, a.e, a.out, [int(s) for s in a.sizes.split(",")], seed=a.seed,
                         threads=a.threads, poly=a.poly, quiet=a.quiet, cache=cache)
            print(json.dumps(jsonable(res), indent=1))
        elif cmd == "report":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen report")
            ap.add_argument("path")
            ap.add_argument("--out")
            a = ap.parse_args(argv[1:])
            rep = specimen_report_from_file(a.path)
            print_report(rep)
            if a.out:
                write_json(a.out, rep)
        elif cmd == "engine-build":       # which engine build the caches are keyed by (specimen.engine_build)
            from studies.specimen import engine_build
            return engine_build.main(argv[1:])
        elif cmd == "inspect":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen inspect",
                                         description="summary, material and provenance of a specimen file")
            ap.add_argument("path")
            print(describe(ap.parse_args(argv[1:]).path))
        elif cmd == "yade":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen yade")
            ap.add_argument("path")
            ap.add_argument("yade_out", help="scene file (.yade.gz or .xml)")
            a = ap.parse_args(argv[1:])
            print(json.dumps(jsonable(yade_round_trip(a.path, a.yade_out)), indent=1))
        elif cmd == "vtk":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen vtk")
            ap.add_argument("path")
            ap.add_argument("base")
            ap.add_argument("--binary", action="store_true")
            a = ap.parse_args(argv[1:])
            print("\n".join(export_vtk(a.path, a.base, a.binary)))
        elif cmd == "quick":
            ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m studies.specimen quick")
            ap.add_argument("--campaign", type=int, choices=(1, 2, 3), required=True)
            ap.add_argument("--e", type=float, required=True)
            ap.add_argument("--n", type=int, default=2000)
            ap.add_argument("--seed", type=int, default=0)
            ap.add_argument("--poly", action="store_true")
            ap.add_argument("--threads", type=int, default=1)
            a = ap.parse_args(argv[1:])
            print(quick_specimen(a.campaign, a.e, a.n, a.seed, a.poly, a.threads, quiet=False, cache=cache))
        else:
            a = _make_parser().parse_args(argv)
            rep = build(a.campaign, a.e, a.n, a.out, report=a.report, seed=a.seed, threads=a.threads, poly=a.poly,
                        tol=a.tol, quiet=a.quiet, max_trials=a.max_trials, cache=cache, store=not a.no_cache)
            print_report(rep)
    except TargetUnreachable as exc:
        print(f"refused: {exc}", file=sys.stderr)
        return 2
    except SearchFailed as exc:
        print(f"search failed: {exc}", file=sys.stderr)
        return 3
    except SpecimenFileError as exc:
        print(f"bad specimen file: {exc}", file=sys.stderr)
        return 4
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


