"""The chapter 5-6 state search (studies.campaign3.state_search): the knob's range, the
bracket logic on a known monotone response, and the refusal of an unreachable target. The
trials themselves are real walled specimens (minutes each) and run in the study, not here."""
import subprocess
import sys

import numpy as np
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


def test_fluid_strain_after_reversals_measures_a_known_signal():
    """Triangle-wave gamma of amplitude 0.5 (100 outputs a half cycle); p' held at 0 for the
    first 0.2 of strain after each reversal and 50 kPa after: the measure is 0.2 (within one
    output, 0.01), and a specimen that never goes below 1 kPa gives 0."""
    from studies.campaign3 import state_report as SR
    t = np.arange(0, 401)
    g = np.interp(t, [0, 100, 300, 400], [0.0, 0.5, -0.5, 0.0])
    since = np.zeros_like(g)
    for k in range(1, len(g)):
        turn = k in (100, 300)
        since[k] = 0.0 if turn else since[k - 1] + abs(g[k] - g[k - 1])
    p = np.where((since < 0.2) & (t >= 100), 0.0, 50.0)
    assert abs(SR.fluid_strain_after_reversals(g, p) - 0.2) <= 0.01
    assert SR.fluid_strain_after_reversals(g, np.full_like(g, 50.0)) == 0.0


def test_rate_extrapolation_recovers_a_power_law():
    """Delta e = 0.01 (rate / 5e-2)^0.4 at three rates: the fit returns the exponent and the
    value at 5e-4 to round-off, with a standard error of about zero; two rates give no error."""
    from studies.campaign3 import state_report as SR
    rates = [5e-3, 5e-2, 5e-1]
    v, se, b = SR.extrapolate(rates, [0.01 * (r / 5e-2) ** 0.4 for r in rates])
    assert b == pytest.approx(0.4, rel=1e-9) and v == pytest.approx(0.01 * 0.01 ** 0.4, rel=1e-9)
    assert se < 1e-9
    assert SR.extrapolate(rates[:2], [1.0, 2.0])[1] is None


def test_a_run_at_the_thesis_rate_tests_the_extrapolation_and_does_not_join_it():
    from studies.campaign3 import state_report as SR
    rates = [0.5, 5e-2, 5e-3]
    values = [0.01 * (r / 5e-2) ** -0.2 for r in rates]
    ex, measured = SR.fit_and_measured(list(zip(rates, values)) + [(5e-4, 0.123)])
    assert measured == 0.123
    assert ex["rates_per_s"] == rates
    assert ex["value"] == pytest.approx(0.01 * (5e-4 / 5e-2) ** -0.2, rel=1e-9)   # the faster three's line
    assert SR.fit_and_measured([(5e-2, 0.01), (5e-4, 0.02)]) == (None, 0.02)       # one faster rate: no line
