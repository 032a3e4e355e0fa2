"""The campaign registry (studies.core.campaigns): every entry script at the top of studies/ that runs
a table is registered once, every registered script and module exists, and the Slurm submitter
finds a campaign's report through it."""
import importlib

from studies import REPO_ROOT
from studies.cluster import slurm
from studies.core import campaigns



def test_every_table_script_is_registered_once():
    scripts = [s for c in campaigns.CAMPAIGNS for s in c.scripts]
    assert len(scripts) == len(set(scripts))
    for s in scripts:
        assert (REPO_ROOT / "studies" / s).is_file(), s
    for c in campaigns.CAMPAIGNS:
        cli = importlib.import_module(c.cli)
        assert isinstance(cli.TABLE_DEFAULTS, dict) and callable(cli.table_argv), c.name
        if c.estimator:
            assert callable(importlib.import_module(c.estimator).row_request)


def test_lookup_by_script_and_name():
    assert campaigns.by_script("love.py").scripts["love.py"] == "love"
    assert campaigns.by_script("large_strain.py").name == "campaign2"
    assert campaigns.by_script("nothing.py") is None
    try:
        campaigns.by_name("campaign9")
    except KeyError as exc:
        assert "campaign1" in str(exc)
    else:
        raise AssertionError("an unregistered name was accepted")


def test_slurm_checks_a_row_through_the_registry():
    """A campaign-2 row is parsed by campaign 2's own command line; an unknown column is refused."""
    row = dict(line=7, description="x", values={"description": "x", "mode": "'quick'", "monotonic": "1"})
    try:
        slurm.check_row("large_strain.py", dict(row, values=dict(row["values"], bogus="1")))
    except slurm.SlurmError as exc:
        assert "bogus" in str(exc) and "large_strain.py" in str(exc)
    else:
        raise AssertionError("an unknown column was accepted")
    assert slurm.check_row("demo.py", row) is None


def test_every_campaign_has_a_report_option():
    """Each registered report command is its entry script's own --report, and each command line
    parses it (campaign 3's --summary is the same switch)."""
    for c in campaigns.CAMPAIGNS:
        assert "--report" in c.report and any(s in c.report for s in c.scripts), c
    from studies.campaign3 import cli as c3
    assert c3.build_parser().parse_args(["--report"]).summary is True


def test_only_entry_scripts_at_the_top_of_studies():
    """studies/ holds entry scripts (and __init__.py) at its top: the registered ones and the demo;
    library modules live in packages by role (docs/study_layer.md)."""
    entry = {s for c in campaigns.CAMPAIGNS for s in c.scripts} | {"demo.py"}   # demo: runs no table
    top = {p.name for p in (REPO_ROOT / "studies").glob("*.py")} - {"__init__.py"}
    assert top == entry, sorted(top ^ entry)
    for name in top:
        assert 'if __name__ == "__main__"' in (REPO_ROOT / "studies" / name).read_text(), name
