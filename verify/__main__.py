"""CLI: /usr/bin/python3 -m verify [CHECK ...] [--json PATH] [--report DIR] [--quick]"""
from __future__ import annotations

import argparse
import sys

from . import registry


def main(argv=None):
    ap = argparse.ArgumentParser(prog="/usr/bin/python3 -m verify",
                                 description="Run verification checks of the DEM framework.")
    ap.add_argument("checks", nargs="*", metavar="CHECK",
                    help=f"checks to run (default: all): {', '.join(registry.CHECK_NAMES)}")
    ap.add_argument("--json", metavar="PATH", help="write the nested results as JSON")
    ap.add_argument("--report", metavar="DIR", help="write DIR/verify_report.md and PNGs")
    ap.add_argument("--quick", action="store_true", help="smaller samples (seconds)")
    ap.add_argument("--list", action="store_true", help="list registered checks and exit")
    a = ap.parse_args(argv)

    if a.list:
        reg = registry.registered()
        for n in registry.CHECK_NAMES:
            print(f"{n:12s} parts: {', '.join(reg.get(n, [])) or '-'}")
        for m, why in registry._UNAVAILABLE.items():
            print(f"(optional {m}: {why})")
        return 0
    try:
        res = registry.run_checks(a.checks or None, quick=a.quick, keep_plots=bool(a.report))
    except ValueError as exc:
        ap.error(str(exc))
    bad = 0
    for name, r in res.items():
        st = r["status"]
        nfail = sum(1 for x in r.get("assertions", []) if not x["ok"])
        print(f"{name:12s} {st}" + (f"  ({nfail} self-check(s) failed)" if nfail else ""))
        if st == "fail" or st.startswith("error"):
            bad += 1
    from . import report
    if a.json:
        report.write_json(res, a.json)
        print(f"json: {a.json}")
    if a.report:
        print(f"report: {report.write_report(res, a.report, quick=a.quick)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
