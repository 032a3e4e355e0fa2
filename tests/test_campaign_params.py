"""The campaign contract (studies.core.params): one description of a campaign's parameters gives
its parser, its table columns with their defaults and a row's options.

The migration check: for every committed yade-batch table and every row, the options the
contract gives are those the hand-written command lines gave before it (run from git, at
BEFORE_CONTRACT in a subprocess), and they parse to the same arguments; so are the columns
and their defaults. Options are compared as a set of (option, values) groups: the contract
emits them in the order of PARAMS, the old code in its own order, and argparse's result does
not depend on the order of distinct options (none repeats in a row's argv)."""
import argparse
import importlib
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

import engine_ext
from studies.core import campaigns, params
from studies.core.params import Param

ROOT = Path(__file__).resolve().parents[1]
BEFORE_CONTRACT = "ab91ae8ba288c77616d2abd2a477dee91e482602"   # the last commit with hand-written command lines

DEMO = (
    Param("mode", default="quick", switch=True, choices=("quick", "reference"), always=True,
          choice_help=("fast", "the thesis's")),
    Param("e", float, default=[0.79], nargs="+", always=True, config="e_label"),
    Param("seed", int, 0, always=True, config="seed"),
    Param("path", column="paths"),
    Param("cycles", float, config="cycles"),
    Param("prep_mu", float, table_default=-1.0),
    Param("energy", bool),
    Param("report", bool, group="action", table=False),
    Param("calibrate", bool, group="action", table=False),
)


def test_parser_from_the_description():
    ap = params.add_to_parser(argparse.ArgumentParser(), DEMO)
    a = ap.parse_args([])
    assert (a.mode, a.e, a.seed, a.path, a.cycles, a.prep_mu, a.energy, a.report) == \
        ("quick", [0.79], 0, None, None, None, False, False)
    a = ap.parse_args(["--reference", "--e", "0.7", "0.75", "--cycles", "3", "--energy"])
    assert (a.mode, a.e, a.cycles, a.energy) == ("reference", [0.7, 0.75], 3.0, True)
    for bad in (["--quick", "--reference"], ["--report", "--calibrate"], ["--seed", "x"]):
        with pytest.raises(SystemExit):
            ap.parse_args(bad)
    assert params.config_kwargs(a, DEMO) == {"e_label": [0.7, 0.75], "seed": 0, "cycles": 3.0}


def test_columns_and_a_rows_options():
    """0, '' and a negative value where the default is negative leave an option out; `always`
    options are given whatever the row holds; a flag column gives the flag when non-zero."""
    assert params.table_defaults(DEMO) == dict(mode="quick", e=0.79, seed=0, paths="", cycles=0.0, prep_mu=-1.0,
                                               energy=0)
    row = types.SimpleNamespace(**params.table_defaults(DEMO))
    assert params.row_argv(row, DEMO) == ["--quick", "--e", "0.79", "--seed", "0"]
    row = types.SimpleNamespace(mode="reference", e=0.75, seed=3, paths="SHV", cycles=40, prep_mu=0.0, energy=1)
    assert params.row_argv(row, DEMO) == ["--reference", "--e", "0.75", "--seed", "3", "--path", "SHV",
                                          "--cycles", "40.0", "--prep-mu", "0.0", "--energy"]


def test_every_campaign_derives_its_command_line_from_params():
    for c in campaigns.CAMPAIGNS:
        cli = importlib.import_module(c.cli)
        assert c.params() is cli.PARAMS, c.name
        assert cli.TABLE_DEFAULTS == params.table_defaults(cli.PARAMS), c.name
        names = [p.name for p in cli.PARAMS]
        assert len(names) == len(set(names)), c.name
        for script, family in c.scripts.items():   # a row of defaults runs the campaign's defaults
            kw = {} if family is None else dict(family=family)
            row = types.SimpleNamespace(**cli.TABLE_DEFAULTS)
            assert vars(cli.build_parser(**kw).parse_args(cli.table_argv(row))) == \
                vars(cli.build_parser(**kw).parse_args([])), script


# ---- the migration: every committed table row as before --------------------------------------

_ROWS = r'''
import importlib, json, math, re, sys, types
from pathlib import Path
from studies.cluster import slurm
from studies.core import campaigns
out = {}
for t in sys.argv[1:]:
    script = re.search(r"studies/tables/\S+\.table\s+studies/(\w+\.py)", Path(t).read_text()).group(1)
    camp = campaigns.by_script(script)
    cli, family = importlib.import_module(camp.cli), camp.scripts[script]
    kw = {} if family is None else dict(family=family)
    out[Path(t).name] = rows = {"TABLE_DEFAULTS": repr(sorted(cli.TABLE_DEFAULTS.items()))}
    for r in slurm.read_table(t):
        vals = {k: v for k, v in r["values"].items() if k != "description" and not k.startswith("!")}
        v = {k: eval(x, dict(math.__dict__)) for k, x in vals.items()}   # as yade-batch does
        if set(v) - set(cli.TABLE_DEFAULTS):
            rows[str(r["line"])] = None      # a column this code does not read
            continue
        argv = cli.table_argv(types.SimpleNamespace(**{**cli.TABLE_DEFAULTS, **v}))
        rows[str(r["line"])] = [argv, repr(sorted(vars(cli.build_parser(**kw).parse_args(argv)).items()))]
print(json.dumps(out))
'''


def _rows_by(tree, tables):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), str(Path(engine_ext.__file__).parents[1])]))
    cp = subprocess.run([sys.executable, "-c", _ROWS, *map(str, tables)], cwd=tree, env=env, capture_output=True,
                        text=True, timeout=600)
    assert cp.returncode == 0, cp.stderr[-3000:]
    return json.loads(cp.stdout)


def _groups(argv):
    """argv as its sorted (option, values...) groups."""
    groups = []
    for x in argv:
        if x.startswith("--"):
            groups.append([x])
        else:
            groups[-1].append(x)
    assert len({g[0] for g in groups}) == len(groups), argv        # no option twice
    return sorted(map(tuple, groups))


@pytest.fixture(scope="module")
def before_contract(tmp_path_factory):
    """The studies/ package of BEFORE_CONTRACT, unpacked (skipped where git or that commit is not here)."""
    if subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", BEFORE_CONTRACT + "^{commit}"],
                      capture_output=True).returncode != 0:
        pytest.skip(f"commit {BEFORE_CONTRACT[:10]} (the command lines before the contract) is not in this clone")
    tree = tmp_path_factory.mktemp("before_contract")
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", BEFORE_CONTRACT, "studies"], capture_output=True,
                             check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    return tree


def test_every_committed_table_row_gives_the_options_it_gave_before(before_contract):
    tables = sorted((ROOT / "studies" / "tables").glob("*.table"))
    assert tables
    old, new = _rows_by(before_contract, tables), _rows_by(ROOT, tables)
    compared = 0
    for t in tables:
        o, n = old[t.name], new[t.name]
        assert o["TABLE_DEFAULTS"] == n["TABLE_DEFAULTS"], f"{t.name}: the columns or their defaults differ"
        for line, before in o.items():
            if line == "TABLE_DEFAULTS" or before is None:
                continue           # a row with a column added after the contract: nothing to compare
            after = n[line]
            assert _groups(after[0]) == _groups(before[0]), f"{t.name}:{line}: {after[0]} != {before[0]}"
            assert after[1] == before[1], f"{t.name}:{line}: the options parse otherwise"
            compared += 1
    assert compared > 0
