"""The campaign registry: each campaign registered once, as data, so that yade-batch rows, the
Slurm submitter (studies.cluster.slurm) and the request estimator find a campaign by its entry script
with no map of their own.

An entry names the campaign, its entry scripts (with the path family each one runs, for
campaign 1's three), the module that holds its command line, the command that writes its
report after a table, its default output folder and, where there is one, the module that
estimates a row's wall time. The command-line module holds PARAMS, the one description of the
campaign's parameters (studies.core.params), and what derives from it: TABLE_DEFAULTS,
table_argv, build_parser, and configs_of (the validated configurations a row would run).
Modules are named, not imported, so the registry depends on nothing until asked.

Adding a campaign: its package under studies/, an entry script at the top of studies/, and one
Campaign(...) in CAMPAIGNS below (docs/study_layer.md).
"""
from __future__ import annotations

import dataclasses
from typing import Dict, Optional, Tuple


@dataclasses.dataclass(frozen=True)
class Campaign:
    name: str
    scripts: Dict[str, Optional[str]]        # entry script -> the path family it runs (or None)
    cli: str                                 # module with PARAMS and what derives from it
    report: str                              # the report command after a table; {out}: the output folder
    default_out: str = ""                    # output folder of a row without `out`
    estimator: Optional[str] = None          # module with row_request(cfg, threads, out, max_wall)
    description: str = ""

    def params(self) -> tuple:
        """The campaign's parameters, described once (its cli module's PARAMS)."""
        import importlib
        return importlib.import_module(self.cli).PARAMS


CAMPAIGNS: Tuple[Campaign, ...] = (
    Campaign("campaign1", {"rayleigh.py": "rayleigh", "sh.py": "sh", "love.py": "love"}, "studies.campaign1.cli",
             "/usr/bin/python3 studies/rayleigh.py --report --out {out}", "results/campaign1/quick",
             estimator="studies.cluster.slurm_estimate", description="SH, Love and Rayleigh wave strain paths (thesis ch. 4)"),
    Campaign("campaign2", {"large_strain.py": None}, "studies.campaign2.cli",
             "yade -n -x studies/large_strain.py --report", "results/campaign2/quick",
             description="undrained simple shear to 100 % strain (thesis ch. 5)"),
    Campaign("campaign3", {"reconsolidation.py": None}, "studies.campaign3.cli",
             "yade -n -x studies/reconsolidation.py --report", "results/campaign3/quick",
             description="reconsolidation after cyclic shear (thesis ch. 6)"),
    Campaign("repose", {"angle_of_repose.py": None}, "studies.repose.cli",
             "yade -n -x studies/angle_of_repose.py --report", "results/angle_of_repose/quick",
             description="the angle of repose (thesis section 4.3.1)"),
)


def by_script(script_name: str) -> Optional[Campaign]:
    """The campaign whose entry script this is (a file name, e.g. 'rayleigh.py'), else None."""
    return next((c for c in CAMPAIGNS if script_name in c.scripts), None)


def by_name(name: str) -> Campaign:
    c = next((c for c in CAMPAIGNS if c.name == name), None)
    if c is None:
        raise KeyError(f"campaign {name!r}: registered are {', '.join(x.name for x in CAMPAIGNS)}")
    return c
