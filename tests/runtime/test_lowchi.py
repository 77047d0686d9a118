"""Sticking-entry windows at low chi measured from the samples (runtime/bracket.py): the chain, its lock, the
landing on the pressed sample and the integrator pass that vouches for it, against eq 17 and the refinement."""

import numpy as np
import pytest

from selfimpact.runtime import bracket, impacts
from selfimpact.runtime.integrate import Integrator
from selfimpact.runtime.simulate import simulate

from .test_bracket import _measure


@pytest.fixture(scope="module")
def bare_001(paper):
    # chi = 0.01 over 2 s: three swings, each ending in an impact, a slow bounce and sticking (at 0.225,
    # 1.031 and 1.811 s); every stick entry's window has force at its last sample
    run = simulate(paper, {"chi": 0.01}, t_end=2.0, impacts=False)
    run.model = paper
    return run


def test_every_sticking_entry_is_bracketed(bare_001):
    found, finder = _measure(bare_001)
    b = finder._brackets[0]
    # pinned (measured): 6 impacts, all from the samples; 3 of the windows are stick entries, landed and vouched
    assert finder.counts == {"bracketed": 6, "refined": 0}
    assert b.rejected == {}
    assert len(b.landing) == len(bare_001.stick_switches) == 3
    # the locked flight lands on the pressed sample (measured: angles 1.6e-10 rad, rates 1e-7 of the closing
    # speed) far inside the landing tolerances; the integrator pass agrees with the free flights (measured
    # 1.4e-10 rad, 2e-8 of the fastest closing)
    for _, miss, v_c in b.landing:
        assert np.all(miss[:2] <= 1e-8) and np.all(miss[2:] <= 1e-4 * v_c)
    assert b.vouched and all(np.all(m[:2] <= 1e-8) and np.all(m[2:] <= 1e-5 * sc) for _, m, sc in b.vouched)
    times = [im.t for im in found]
    assert times == sorted(times)


def test_sticking_entries_match_eq_17_and_the_refinement(bare_001):
    fast, _ = _measure(bare_001)
    slow, finder = _measure(bare_001, refine_all=True)
    assert finder.counts == {"bracketed": 0, "refined": 6}
    for a, b in zip(fast, slow, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-10)
        assert a.duration == pytest.approx(b.duration, rel=2e-3)
        if a.v_before > 1.0:
            # eq 17 (measured |chi_eff - chi| <= 2.2e-7). The refinement's chi_eff is 1e-5..5e-4 higher on these
            # 2 rad/s impacts: its start state comes from a dense sample inside the soft switch's onset, whose
            # damping has already slowed the closing; the bracket's is the free flight's at the gap's zero
            assert a.chi == pytest.approx(0.01, abs=1e-5)
            assert b.chi == pytest.approx(0.01, abs=1e-3)


def test_the_vouching_pass_catches_a_wrong_restitution(bare_001, monkeypatch):
    # every measured impact end made 5e-4 of its closing speed faster (chi_eff 5e-4 off, 5 times the goal's
    # tolerance): the stick entries' integrator passes see it (and the clean windows' landings, whose rate
    # tolerance is relative to the small opening speed): every window is refined
    found0, _ = _measure(bare_001)
    integ = Integrator(bare_001.model, bare_001.params, bare_001.options)
    finder = impacts.ImpactFinder(integ)
    b = finder._bracket(0, integ.contacts[0])
    real = b._fn

    def skewed(name, acc, width):
        f = real(name, acc, width)
        if name != "_end_summary":
            return f

        def call(Xk, s, xa):
            sb, Xb, summ = (np.array(o) for o in f(Xk, s, xa))
            eps = 5e-4 * summ[0]                    # summ[0]: the closing speed
            Xb[2] -= eps / 2
            Xb[3] += eps / 2                        # the gap rate theta2' - theta1' moves by eps
            return sb, Xb, summ
        return call

    monkeypatch.setattr(b, "_fn", skewed)
    found = finder.find(bare_001.trajectory)
    assert b.rejected == {"the run's integrator disagrees with the chain": 3,
                          "does not land on the run's next sample": 3}
    assert finder.counts == {"bracketed": 0, "refined": 6}
    assert len(found) == len(found0)


def test_a_broken_vouching_pass_falls_back(bare_001, monkeypatch):
    monkeypatch.setattr(bracket, "VOUCH_RATE", -1.0)
    found, finder = _measure(bare_001)
    assert finder._brackets[0].rejected == {"the run's integrator disagrees with the chain": 3}
    assert finder.counts == {"bracketed": 3, "refined": 3}
    assert len(found) == 6


@pytest.mark.parametrize("roots, expect", [((0.5,), 0.5), ((0.25, 0.75), 0.75), ((), None)])
def test_a_closing_inside_one_free_step_is_found(roots, expect):
    # a gap y(t) on one step [0, 2e-4] s with (gap, rate) at its ends only: a plain closing, a dip below zero
    # and back (both ends above zero: the free flight from a slow bounce's end), and no closing
    h = 2e-4
    if len(roots) == 1:
        y, dy = (lambda s: s - 0.5), (lambda s: 1.0)
    elif len(roots) == 2:
        y, dy = (lambda s: (s - 0.25) * (s - 0.75)), (lambda s: 2 * s - 1.0)
    else:
        y, dy = (lambda s: (s - 0.5) ** 2 + 0.01), (lambda s: 2 * s - 1.0)
    lo = np.array([[[y(0.0), dy(0.0) / h]]])
    hi = np.array([[[y(1.0), dy(1.0) / h]]])
    has, sub = bracket._closings(lo, hi, np.array([[h]]))
    assert bool(has[0, 0]) == (expect is not None)
    if expect is not None:
        s0, s1, *rest = sub[0, 0]
        t = bracket.cubic_root(s0 * h, s1 * h, *rest)
        assert t == pytest.approx(expect * h, rel=1e-12)
