"""The chapter 5-6 state search (studies.campaign3.state_search): the knob's range, the
bracket logic on a known monotone response, and the refusal of an unreachable target. The
trials themselves are real walled specimens (minutes each) and run in the study, not here."""
import subprocess
import sys

import pytest

from studies.campaign3 import state_search as Q


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan")])
def test_knob_outside_its_range_is_refused(bad):
    with pytest.raises(Q.StateSearchError, match=r"prep_mu .*\[0, 1\]"):
        Q.check_knob(bad)


def _search_on(response, monkeypatch, specimen="mono"):
    calls = []

    def fake_trial(spec, m, *a, **k):
        calls.append(m)
        return None, dict(prep_mu=m, sigma_v0_kPa=response(m), K0=0.4, Zm=4.0)
    monkeypatch.setattr(Q, "trial", fake_trial)
    return Q.search(specimen), calls


def test_search_brackets_and_lands_within_five_percent(monkeypatch):
    """sigma'_v0 = 130 + 100 mu (kPa): the thesis's 151.3 lies at mu = 0.213; the search starts at
    the thesis's 0.5 and 0.2 and ends within 5 %."""
    (best, done), calls = _search_on(lambda m: 130.0 + 100.0 * m, monkeypatch)
    assert calls[:2] == [0.5, 0.2]
    assert abs(best["sigma_v0_kPa"] / 151.3 - 1) <= Q.TOLERANCE


def test_search_steps_down_when_every_trial_is_too_high(monkeypatch):
    """sigma'_v0 = 150 + 80 mu: too high at 0.5 (190) and 0.2 (166, 10 % above 151.3), so the next
    trial halves the lowest knob (0.1 -> 158, within 5 %)."""
    (best, done), calls = _search_on(lambda m: 150.0 + 80.0 * m, monkeypatch)
    assert calls[2] == pytest.approx(0.1) and abs(best["sigma_v0_kPa"] / 151.3 - 1) <= Q.TOLERANCE


def test_unreachable_target_is_refused_with_the_trials(monkeypatch):
    """Above the target even without friction: halving to 0.05, then mu = 0, then refused."""
    with pytest.raises(Q.StateSearchError, match=r"not reachable within \[0, 1\].*trials"):
        _search_on(lambda m: 200.0 + 10.0 * m, monkeypatch)


def test_cli_refusal_is_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "studies.campaign3.state_search", "--trial", "--prep-mu", "2"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "prep_mu" in r.stderr and "Traceback" not in r.stderr
