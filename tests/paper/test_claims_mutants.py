"""Every judged claim of ``reproduce`` (paper/claims.py) at both sides of its stated tolerance, on hand-made runs.

A synthetic world stands in for the reproduction's runs: H(t) is built cycle by cycle so that its upward zero
crossings give exactly eq 23's frequency B - C exp(-t/tau) at the cycle mid times and its per-cycle maxima exactly
eq 22's envelope A exp(-(t/alpha)^beta) with the paper's Tables 1-2 for each chi; the impacts, energies, phases and
solver steps are placed by hand. Then one knob at a time is moved just inside and just outside a claim's
tolerance, with either sign, and ``judge`` must say so: a tolerance applied one-sided (``d - ref`` for
``abs(d - ref)``), a tolerance constant moved, or a claim reading the wrong run each turns at least one verdict.

The knobs sit at 0.9 and 1.1 (or 0.8 and 1.2) times each tolerance: far above the world's own errors (crossings
and peaks at 2 ms samples, ~1e-5 relative in the fitted parameters; everything else is exact), and close enough
that a tolerance changed by a quarter is caught. The claims' horizons (``NEEDS``) are set to zero here, so every
claim is judged on 12 s; the gate itself is tested on its own below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import SimpleNamespace

import numpy as np
import pytest

from selfimpact.paper import claims
from selfimpact.paper import values as pv
from selfimpact.runtime.result import Impact

DT, T, S0 = 2e-3, 12.0, 0.2


@dataclass(frozen=True)
class Knobs:
    """What the world is asked to show; the defaults reproduce every claim the world can (the mean period of the
    paper's own Table 2 laws over 12 s is 2-3 % above 0.738 s and the spread of the periods ~1 %: those two
    claims are judged on worlds of their own)."""

    duration: float = 0.0          # relative offset of the elastic impacts' duration from 2.68e-8 s
    drift: float = 0.0             # relative energy excursion of the chi = 1 run at one sample
    separation: float = 0.0        # theta1 where the chi = 0.4 run's sticking phases end [rad]
    table1: float = 0.0            # relative offset of A in the chi = 0.9 run's envelope
    table2: float = 0.0            # relative offset of C in the chi = 0.9 run's frequency
    extremum: float = 0.8          # chi of the least energy at the scan horizon
    limiting: float = 0.0          # J added to the energy above rest after the chi = 0.7 run's first impact
    fig10: float = 0.0             # the second start's end energy off the chi = 0.8 run's, in shares of the loss
    share: float = 0.01            # chi = 0: the second impact's loss over the first's
    ratio: float = 1.0             # chi = 0: each cycle's first loss over the previous cycle's
    momentum: float = 0.0          # H jump of one chi = 0.8 impact, in units of its gravity bound
    steps: float = 1.0             # solver steps at r = 1e12 over those at r = 1e8
    impacts_07: int = 5            # impacts per cycle at chi = 0.7
    impacts_06: int = 4            # impacts per cycle at chi = 0.6
    frequency: dict = field(default_factory=dict)   # chi -> (B, C, tau) replacing Table 2 in the H of that chi
    noisy_peaks: float = 0.0       # relative ripple on the chi = 0.7 run's envelope points
    late_separation: float = 0.0   # theta1 after T / 2 in the chi = 0.4 run (its later sticking phases end there)
    late_stick: float | None = None    # a chi = 0.4 sticking phase ending at this time, theta1 0.3 rad from T - 0.01
    grid: tuple = (0.2, 0.5, 0.76, 0.84)   # the scan's grid runs besides the figure runs
    impacts_06_first: int = 4      # impacts in the first cycle at chi = 0.6
    sustained_last: bool = False   # chi = 0: the last cycle sticks by a sustained second impact, no sticking phase
    long: bool = False             # add the 100 s rigid run at chi = 0.8 (the full reproduction's "long chi=0.8")


def _impact(t, *, v=1.0, lost=0.0, theta1=0.0, duration=pv.IMPACT_DURATION, momentum=0.0):
    return Impact(t=t, duration=duration, angles=(theta1, theta1), v_before=v, v_after=-0.8 * v, chi=0.8,
                  energy_lost=lost, impulse=0.0, max_penetration=0.0, momentum_change=momentum)


def _h(t, A, alpha, beta, B, C, tau, ripple=0.0):
    """H and its cycle starts: cycle k of period p_k with 2 pi / p_k = B - C exp(-m_k / tau) at its mid time m_k,
    amplitude A exp(-(t_k / alpha)^beta) at its peak t_k = s_k + p_k / 4."""
    starts, periods, amps = [S0], [], []
    while starts[-1] < t[-1] + 1.0:
        s, p = starts[-1], 2 * math.pi / B
        for _ in range(60):
            p = 2 * math.pi / (B - C * math.exp(-(s + p / 2) / tau))
        k = len(periods)
        periods.append(p)
        amps.append(A * math.exp(-((s + p / 4) / alpha) ** beta) * (1 + ripple * (-1) ** k))
        starts.append(s + p)
    starts, periods, amps = np.array(starts), np.array(periods), np.array(amps)
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(periods) - 1)
    return amps[k] * np.sin(2 * np.pi * (t - starts[k]) / periods[k]), starts[starts < t[-1]]


class World:
    """The outcomes ``judge`` reads, by run name, built from ``Knobs``."""

    def __init__(self, paper, knobs: Knobs):
        self.knobs, self.params = knobs, paper.parameters({"chi": 0.8})
        self.rest = float(paper.function("energy")([0.0] * 4, list(self.params.vector)))
        self.t = np.arange(0.0, T + DT / 2, DT)
        self.outcomes = {}
        kn = knobs
        self.first_impact = S0 + 0.1
        for chi in (1.0, 0.9, 0.8, 0.7, 0.6):
            self._figure_run(chi)
        sticks = [SimpleNamespace(mode="stick", t0=a + 0.5, t1=a + 0.6) for a in self._starts(0.8)[:-1]]
        theta = np.where(self.t > T / 2, kn.late_separation, kn.separation)
        if kn.late_stick is not None:
            sticks.append(SimpleNamespace(mode="stick", t0=kn.late_stick - 0.05, t1=kn.late_stick))
            theta = np.where(self.t > T - 0.01, 0.3, theta)
        self._add("chi=0.4", 0.4, self._plain_energy(0.4), self._impacts_per_cycle(0.8, 5), phases=sticks, x0=theta)
        self._plastic_run()
        for chi in kn.grid:
            self._add(f"grid chi={chi:g}", chi, self._plain_energy(chi), [], h_of=0.8)
        e08 = self.outcomes["chi=0.8"].run.series["energy"]
        lost = e08[0] - e08[-1]
        fig10 = e08.copy()
        fig10[-1] = e08[-1] + kn.fig10 * lost
        self._add("fig10 second start", 0.8, fig10, self.outcomes["chi=0.8"].run.impacts, x0_job="same-energy")
        for name, steps in (("r=1e8", 1000), ("r=1e12", round(1000 * kn.steps)), ("rtol=1e-08", 1100),
                            ("k=1e9", 1000), ("rigid chi=0.8", 10)):
            self._add(name, 0.8, self._plain_energy(0.8), [], steps=steps, h_of=0.8,
                      mode="rigid" if name.startswith("rigid") else "compliant",
                      settings={"chi": 0.8, name.split("=")[0]: 1.0} if name[0] in "rk" and "chi" not in name else None)
        self._add("rigid chi=0.4", 0.4, self._plain_energy(0.4), [], mode="rigid", h_of=0.8)
        if kn.long:
            t, self.t = self.t, np.arange(0.0, pv.PAPER_HORIZON + DT / 2, DT)
            self._add("long chi=0.8", 0.8, np.full_like(self.t, self.rest + 0.1), [], mode="rigid", steps=5000)
            self.outcomes["long chi=0.8"].job.t_end = pv.PAPER_HORIZON
            self.t = t

    # -- the pieces --------------------------------------------------------------------------------------

    def _laws(self, chi):
        key = 0.0 if chi < 0.5 else chi if chi in pv.TABLE_1 else 0.8
        env, frq = pv.TABLE_1[key], pv.TABLE_2[key]
        B, C, tau = self.knobs.frequency.get(chi, (frq["B"], frq["C"], frq["tau"]))
        A = env["A"] * (1 + (self.knobs.table1 if chi == 0.9 else 0.0))
        C = C * (1 + (self.knobs.table2 if chi == 0.9 else 0.0))
        ripple = self.knobs.noisy_peaks if chi == 0.7 else 0.0
        return A, env["alpha"], env["beta"], B, C, tau, ripple

    def _starts(self, chi):
        return _h(self.t, *self._laws(chi))[1]

    def _impacts_per_cycle(self, chi, n, **kw):
        return [_impact(a + 0.05 + 0.1 * j, **kw) for a in self._starts(chi)[:-1] for j in range(n)]

    def _plain_energy(self, chi):
        """E(t) - rest: 0.2 J until the first impact, then 0.1 J falling linearly to the scan's
        0.05 + (chi - extremum)^2 J at T."""
        end = 0.05 + (chi - self.knobs.extremum) ** 2
        e = np.where(self.t <= self.first_impact + 1e-9, 0.2,
                     0.1 + (end - 0.1) * (self.t - self.first_impact) / (T - self.first_impact))
        return self.rest + e

    def _figure_run(self, chi):
        kn = self.knobs
        n = kn.impacts_07 if chi == 0.7 else kn.impacts_06 if chi == 0.6 else 5
        impacts = self._impacts_per_cycle(chi, n, lost=0.01,
                                          duration=pv.IMPACT_DURATION * (1 + (kn.duration if chi == 1 else 0)))
        if chi == 0.6 and kn.impacts_06_first != n:
            a = self._starts(0.6)[0]
            impacts = [_impact(a + 0.05 + 0.1 * j, lost=0.01) for j in range(kn.impacts_06_first)] + impacts[n:]
        if chi == 0.9:
            # a contact at zero closing speed in every cycle: not an impact the count of impacts per cycle takes
            impacts += [_impact(a + 0.65, v=0.0, lost=0.0) for a in self._starts(chi)[:-1]]
            impacts.sort(key=lambda im: im.t)
        energy = self._plain_energy(chi)
        if chi == 1.0:
            energy = np.full_like(self.t, self.rest + 0.2)
            energy[len(energy) // 2] *= 1 + kn.drift
        # the loss of the first impact: what the energy drops at it (0.1 J), less the limiting knob at chi = 0.7
        first = 0.1 - (kn.limiting if chi == 0.7 else 0.0)
        impacts[0] = replace(impacts[0], t=self.first_impact, energy_lost=first,
                             momentum_change=kn.momentum * self._gravity() * impacts[0].duration if chi == 0.8 else 0.0)
        self._add(f"chi={chi:g}", chi, energy, impacts)

    def _plastic_run(self):
        kn = self.knobs
        impacts = []
        for k, a in enumerate(self._starts(0.0)[:-1]):
            first = 0.01 * kn.ratio**k
            impacts += [_impact(a + 0.1, lost=first, theta1=-0.3), _impact(a + 0.4, lost=kn.share * first, theta1=0.3)]
        sticks = [SimpleNamespace(mode="stick", t0=im.t + 0.05, t1=im.t + 0.2) for im in impacts[1::2]]
        if kn.sustained_last:
            impacts[-1] = replace(impacts[-1], sustained=True)
            sticks = sticks[:-1]
        self._add("chi=0", 1e-3, self._plain_energy(0.0), impacts, phases=sticks, h_of=0.0)

    def _gravity(self):
        v = self.params.values
        return (v["m1"] * v["d1"] + v["m2"] * (v["l1"] + v["d2"])) * v["g"]

    def _add(self, name, chi, energy, impacts, *, phases=(), x0=0.0, steps=1000, h_of=None, mode="compliant",
             settings=None, x0_job=None):
        h, _ = _h(self.t, *self._laws(chi if h_of is None else h_of))
        x = np.zeros((len(self.t), 4))
        x[:, 0] = x0                    # theta1: where the chi = 0.4 run's sticking phases end
        run = SimpleNamespace(trajectory=SimpleNamespace(t=self.t, x=x, stats={"nsteps": steps}),
                              series={"angular_momentum": h, "energy": energy}, impacts=list(impacts),
                              phases=list(phases), params=self.params, mode=mode,
                              nominal_duration=pv.IMPACT_DURATION if mode == "compliant" else None)
        job = SimpleNamespace(name=name, settings=settings or {"chi": chi}, t_end=T, mode=mode, x0=x0_job, options={})
        self.outcomes[name] = SimpleNamespace(job=job, run=run, error=None, wall=1.0)


@pytest.fixture(autouse=True)
def no_horizons(monkeypatch):
    monkeypatch.setattr(claims, "NEEDS", {k: claims.Need(0.0, 0, "none") for k in claims.NEEDS})


def _judge(paper, readings: bool = False, **knobs) -> dict[str, claims.Claim]:
    """The claims of a world by name. Without ``readings`` the chi = 0.6 threshold scan (half the time of a
    judgement) is skipped: only the four-impacts claim reads it, and its tests ask for it."""
    world = World(paper, Knobs(**knobs))
    with pytest.MonkeyPatch.context() as mp:
        if not readings:
            mp.setattr(claims, "threshold_for", lambda *a, **k: None)
        return {r.claim: r for r in claims.judge(world.outcomes, paper, quick=True)}


DURATION = "elastic impact duration"
ENERGY = "chi = 1 conserves energy"
FIVE = "five impacts per cycle for 0.7 < chi <= 1"
FOUR = "four distinct impacts per cycle at chi = 0.6"
SEPARATION = "chi <= 0.6: many small impacts until the links separate with both links vertical"
SPREAD = "the asymptotic period depends on masses and lengths only (not on chi)"
SAME = "same number of oscillations in a fixed time whatever chi"
R2 = "R^2 > 0.999 for every envelope fit (eq 22)"
ENV09, FRQ09 = "envelope fit at chi = 0.9", "frequency fit at chi = 0.9"
EXTREMUM = "the energy lost in a fixed time is largest near chi = 0.8"
LIMITING = "limiting curve independent of chi and of the initial condition"
FIG10 = "two starts with the same energy: the energy curves coincide after an initial phase"
TWO = "chi = 0: two impacts per cycle"
STICK = "chi = 0: the links separate after the first impact and stick after the second"
SIGNS = "chi = 0: first impact at negative theta, second at positive"
SHARE = "chi = 0: the energy is lost mainly in the first impact"
RATIO = "chi = 0: the ratio of successive losses tends to 1"
MOMENTUM = "angular momentum is conserved through impacts (no jumps)"
STEPS = "r has no bearing on the solver's efficiency"

REP, PART, NOT = claims.REPRODUCED, claims.PARTLY, claims.NOT

#: knob -> (the claims it moves, inside value, verdict inside, outside value, verdict outside)
TOLERANCES = {
    "duration": ([DURATION], 0.009, REP, 0.011, NOT),
    "drift": ([ENERGY], 0.9e-6, REP, 1.1e-6, NOT),
    "separation": ([SEPARATION], 0.04, REP, 0.06, PART),
    "table1": ([ENV09], 0.04, REP, 0.06, PART),
    "table2": ([FRQ09], 0.04, REP, 0.06, PART),
    "limiting": ([LIMITING], 0.0008, REP, 0.002, PART),
    "fig10": ([FIG10], 0.04, REP, 0.06, PART),
    "momentum": ([MOMENTUM], 0.8, REP, 1.2, NOT),
}


@pytest.fixture(scope="module")
def baseline(paper):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(claims, "NEEDS", {k: claims.Need(0.0, 0, "none") for k in claims.NEEDS})
        return _judge(paper, readings=True)


def test_the_world_reproduces_every_claim_it_is_built_for(baseline):
    for claim in (DURATION, ENERGY, FIVE, FOUR, SEPARATION, R2, ENV09, FRQ09, EXTREMUM, LIMITING, FIG10, TWO, STICK,
                  SIGNS, SHARE, RATIO, MOMENTUM, STEPS, SAME):
        assert baseline[claim].verdict == REP, (claim, baseline[claim].measured, baseline[claim].reason)
    # every Table 1-2 row: the world's laws are the paper's own, recovered to ~1e-5
    tables = [r for r in baseline.values() if r.where in ("Table 1", "Table 2")]
    assert len(tables) == 10 and all(r.verdict == REP for r in tables), [(r.claim, r.measured) for r in tables]
    assert baseline[DURATION].measured.startswith("2.68e-08 s (mean of 75 impacts")     # 5 in each of 15 cycles
    assert baseline[SAME].measured == "chi 0.9: 15, chi 0.8: 15, chi 0.7: 15, chi 0.6: 15 in 12 s"
    assert baseline[LIMITING].measured == ("energy above rest after the first impact: chi=0.9: 0.10000 J, chi=0.8: "
                                           "0.10000 J, chi=0.7: 0.10000 J, chi=0.6: 0.10000 J, fig10 second start: "
                                           "0.10000 J")
    assert baseline[STICK].measured == "15/15 cycles separate after the first, 15/15 stick after the second"
    assert baseline[SIGNS].measured == "15/15 cycles"
    assert baseline[TWO].measured == "median 2 over 15 cycles (chi = 1e-3)"
    assert baseline[SEPARATION].measured.endswith("over 15 sticking phases")
    assert "largest relative difference 0 %" in baseline[ENV09].reason
    # four equal impacts 0.1 s apart in each cycle: every reading counts 4, up to thresholds of the impacts' own size
    assert "closing speed > 0.1 rad/s: 0.0001 .. 0.944 rad/s" in baseline[FOUR].reason


def test_five_equal_impacts_are_not_four_under_any_reading(paper):
    rows = _judge(paper, readings=True, impacts_06=5)
    assert rows[FOUR].verdict == NOT and "every impact: 5" in rows[FOUR].measured


@pytest.mark.parametrize("sign", [1, -1])
@pytest.mark.parametrize("knob", list(TOLERANCES))
def test_each_tolerance_holds_on_both_sides(paper, knob, sign):
    names, inside, verdict_in, outside, verdict_out = TOLERANCES[knob]
    rows_in = _judge(paper, **{knob: sign * inside})
    rows_out = _judge(paper, **{knob: sign * outside})
    for name in names:
        assert rows_in[name].verdict == verdict_in, (knob, sign, rows_in[name].measured)
        assert rows_out[name].verdict == verdict_out, (knob, sign, rows_out[name].measured)


def test_the_table_rows_have_a_third_verdict_beyond_a_quarter(paper):
    rows = _judge(paper, table1=-0.3, table2=0.3)
    assert rows[ENV09].verdict == rows[FRQ09].verdict == NOT
    assert "largest relative difference 30 %" in rows[ENV09].reason
    rows = _judge(paper, table1=0.2, table2=-0.2)
    assert rows[ENV09].verdict == rows[FRQ09].verdict == PART


def test_the_limiting_curve_has_a_third_verdict_beyond_a_tenth(paper):
    # the energies above rest after the first impact are 0.1 J: a spread of 0.011 J is 11 % of their mean
    assert _judge(paper, limiting=0.011)[LIMITING].verdict == NOT
    assert _judge(paper, limiting=-0.009)[LIMITING].verdict == PART


@pytest.mark.parametrize("extremum, verdict", [(0.76, REP), (0.84, REP), (0.7, NOT), (0.9, NOT)])
def test_the_loss_extremum_is_judged_within_005_of_08_either_side(paper, extremum, verdict):
    rows = _judge(paper, extremum=extremum)
    assert rows[EXTREMUM].verdict == verdict and rows[EXTREMUM].measured.startswith(
        f"largest loss at chi = {extremum:g} ")


@pytest.mark.parametrize("share, verdict", [(0.04, REP), (0.06, PART)])
def test_the_second_plastic_loss_must_be_below_5_percent(paper, share, verdict):
    assert _judge(paper, share=share)[SHARE].verdict == verdict


@pytest.mark.parametrize("ratio, verdict", [(1.04, REP), (0.96, REP), (1.06, PART), (0.94, PART)])
def test_the_plastic_loss_ratio_tends_to_one_within_005_either_side(paper, ratio, verdict):
    rows = _judge(paper, ratio=ratio)
    assert rows[RATIO].verdict == verdict, rows[RATIO].measured
    assert rows[RATIO].measured.startswith(f"mean of the last 10 ratios {ratio:.3f}")


@pytest.mark.parametrize("steps, verdict", [(1.2, REP), (1 / 1.2, REP), (1.3, NOT), (1 / 1.3, NOT)])
def test_the_switch_steepness_changes_the_steps_by_less_than_a_quarter(paper, steps, verdict):
    assert _judge(paper, steps=steps)[STEPS].verdict == verdict


def test_fewer_impacts_per_cycle_are_counted_as_such(paper):
    rows = _judge(paper, impacts_07=4)
    assert rows[FIVE].verdict == PART and "chi 0.7: median 4, 0 % of cycles" in rows[FIVE].measured
    assert "chi 0.8: median 5, 100 % of cycles" in rows[FIVE].measured


def test_a_rippled_envelope_fails_the_r2_claim(paper):
    # +-1.5 % on alternate peaks of chi = 0.7: R^2 0.996 (the others 1 - 1e-9)
    rows = _judge(paper, noisy_peaks=0.015)
    assert rows[R2].verdict == PART and rows[ENV09].verdict == REP


@pytest.mark.parametrize("offset, verdict", [(0.009, REP), (-0.009, REP), (0.012, PART), (-0.012, PART)])
def test_the_period_spread_over_chi_is_within_one_percent(paper, offset, verdict):
    # every chi on one frequency law, chi = 0.7 at 2 pi / B off by ``offset``: the spread of the mean periods is
    # |offset| / (1 + offset / 5) of their mean
    same = {c: (8.53, 0.0, 12.0) for c in (0.9, 0.8, 0.6, 1e-3, 0.0)}
    same[0.7] = (8.53 / (1 + offset), 0.0, 12.0)
    rows = _judge(paper, frequency=same)
    assert rows[SPREAD].verdict == verdict, rows[SPREAD].measured


@pytest.mark.parametrize("offset, verdict", [(0.05, REP), (-0.05, REP), (0.13, NOT), (-0.13, NOT)])
def test_the_same_number_of_oscillations_within_one_cycle(paper, offset, verdict):
    # 12 s at 0.737 s is 16 cycles; 5 % shorter or longer moves it by <= 1 cycle, 13 % by 2
    same = {c: (8.53, 0.0, 12.0) for c in (0.9, 0.8, 0.6, 0.0)}
    same[0.7] = (8.53 * (1 + offset), 0.0, 12.0)
    rows = _judge(paper, frequency=same)
    assert rows[SAME].verdict == verdict, rows[SAME].measured


# -- the mean period, the gate, the four-impact reading --------------------------------------------------------

def _sine(period: float, horizon: float):
    t = np.arange(0.0, horizon + DT / 2, DT)
    return SimpleNamespace(trajectory=SimpleNamespace(t=t, x=np.zeros((len(t), 4))),
                           series={"angular_momentum": np.sin(2 * np.pi * (t - 0.1) / period)}, impacts=[])


@pytest.mark.parametrize("offset, verdict", [(0.004, REP), (-0.004, REP), (0.006, NOT), (-0.006, NOT)])
def test_the_mean_period_is_within_half_a_percent_either_side(paper, offset, verdict):
    row = claims.period_claim(_sine(pv.MEAN_PERIOD * (1 + offset), 12.0), paper, {})
    assert row.verdict == verdict and row.measured.startswith(f"{pv.MEAN_PERIOD * (1 + offset):.4f} s at chi 0.8")


@pytest.mark.parametrize("seconds, cycles, judged", [(12.0, 0, True), (12.0 + 2e-7, 0, True), (12.01, 0, False),
                                                     (0.0, 17, True), (0.0, 18, False), (12.0, 17, True)])
def test_the_gate_judges_a_claim_only_at_its_horizon(seconds, cycles, judged):
    run = _sine(0.7, 12.0)                  # 12 s, 17 complete cycles (starts at 0.1 + 0.7 n s)
    claim = claims.Claim("w", "c", "p", "m", REP, "why")
    out = claims.gate(claim, [run, _sine(0.7, 13.0)], claims.Need(seconds, cycles, "because"))
    assert (out == claim) is judged
    if not judged:
        assert out.verdict == claims.NOT_JUDGED and "(would be: reproduced). why" in out.reason
        assert out.reason.startswith("needs ") and "the runs here reach 12 s, 17 cycles" in out.reason


# -- the readings, the sensitivity table, the phases a claim leaves out ------------------------------------------

def test_each_reading_of_distinct_counts_what_it_says():
    def ims(speeds, times, losses):
        return [_impact(t, v=v, lost=e) for v, t, e in zip(speeds, times, losses)]

    for kind, threshold in claims.READINGS.values():
        assert claims._distinct([], 0.74, kind, threshold) == 0
    cycle = ims([1.0, 0.5, 0.1, 0.01], [0.0, 0.1, 0.1074, 0.2], [0.5, 0.3, 0.199, 0.001])
    assert claims._distinct(cycle, 0.74, "all", 0.0) == 4
    assert claims._distinct(cycle, 0.74, "speed", 0.1) == 2                # strictly faster than 0.1 rad/s
    assert claims._distinct(cycle, 0.74, "relative speed", 0.5) == 1       # strictly above half the fastest
    assert claims._distinct(cycle, 0.74, "time gap", 0.01) == 3            # 0.0074 s apart is not distinct
    assert claims._distinct(cycle, 0.74, "energy share", 0.199) == 2       # strictly above 19.9 % of 1 J
    with pytest.raises(ValueError, match="rate"):
        claims._distinct(cycle, 0.74, "rate", 0.1)


def test_the_four_impact_readings_are_over_the_first_13_cycles(paper):
    # 5 impacts in the first cycle, 4 in every other: the 13-cycle median is 4, the first cycle's 5
    rows = _judge(paper, readings=True, impacts_06_first=5)
    assert rows[FOUR].verdict == REP
    world = World(paper, Knobs(impacts_06_first=5))
    every = claims.chi06_readings(world.outcomes["chi=0.6"].run)[0]
    assert every["reading"] == "every impact" and every["first cycle"] == 5.0 and every["range"] == "4-5"
    assert every["Fig. 5's 13 cycles"] == 4.0 and every["all cycles"] == 4.0
    assert claims.distinct_counts(world.outcomes["chi=0.6"].run, "all", 0.0).tolist() == [5] + [4] * 14


def test_the_separation_is_the_worst_phase_and_an_unfinished_one_is_left_out(paper):
    # later phases end at 0.06 rad: the worst one decides
    rows = _judge(paper, late_separation=0.06)
    assert rows[SEPARATION].verdict == PART
    assert "0.000 .. 0.060 rad over 15 sticking phases" in rows[SEPARATION].measured
    # a phase ending between the last two samples is finished (and ends at 0.3 rad); one ending at the run's end is not
    assert _judge(paper, late_stick=T - DT / 2)[SEPARATION].verdict == PART
    rows = _judge(paper, late_stick=T)
    assert rows[SEPARATION].verdict == REP and rows[SEPARATION].measured.endswith("over 15 sticking phases")


def test_a_coarse_scan_judges_the_extremum_within_its_own_step(paper):
    # grid 1e-3, 0.2, 0.4 .. 1 (step 0.1): the least energy at 0.9 is one step from 0.8, within max(0.05, step)
    rows = _judge(paper, grid=(0.2, 0.5), extremum=0.9)
    assert rows[EXTREMUM].verdict == REP and "grid of 9 chi" in rows[EXTREMUM].measured
    assert _judge(paper, grid=(0.2, 0.5), extremum=0.4)[EXTREMUM].verdict == NOT


def test_a_sustained_second_impact_sticks_without_a_phase(paper):
    rows = _judge(paper, sustained_last=True)
    assert rows[STICK].verdict == REP and rows[STICK].measured.endswith("15/15 stick after the second")


def test_the_locked_links_period_in_the_reason_is_the_compound_pendulums(paper):
    # two uniform rods of 0.1 kg and 0.1 m locked straight: J about the hip m l^2 / 3 + m l^2 / 12 + m (1.5 l)^2,
    # m g d with d = l from the hip (the centre of the pair)
    m, l, g = 0.1, 0.1, 9.81
    period = 2 * math.pi * math.sqrt((m * l**2 / 3 + m * l**2 / 12 + m * (1.5 * l) ** 2) / (2 * m * g * l))
    row = claims.period_claim(_sine(0.74, 12.0), paper, {})
    assert f"2 pi sqrt(J/(m g d)) = {period:.4f} s" in row.reason and f"{period:.4f}" == "0.7325"


def test_the_sensitivity_table_cuts_the_long_run_at_each_horizon_and_window(paper):
    world = World(paper, Knobs(long=True))
    sens = claims.sensitivity(world.outcomes)
    horizons = [f"horizon {h:g} s, all cycles" for h in claims.SENS_HORIZONS]
    assert list(sens) == ["chi=0.8", "r=1e8", "r=1e12", "rtol=1e-08", "k=1e9", "rigid chi=0.8", *horizons[:4],
                          horizons[4], "horizon 100 s, skip cycle 1", "horizon 100 s, 2nd half"]
    assert [sens[k]["horizon"] for k in horizons] == [20.0, 40.0, 60.0, 80.0, 100.0]
    # the k -> infinity row is the long run cut at the figure runs' horizon, without a cost of its own
    assert sens["rigid chi=0.8"]["horizon"] == T and sens["rigid chi=0.8"]["steps"] is None
    assert [sens[k]["steps"] for k in horizons] == [None] * 4 + [5000]
    assert sens["r=1e8"]["steps"] == 1000 and sens["r=1e8"]["wall"] == 1.0
    full = sens["horizon 100 s, all cycles"]
    assert sens["horizon 100 s, skip cycle 1"]["cycles"] == full["cycles"] - 1
    assert sens["horizon 100 s, 2nd half"]["cycles"] == full["cycles"] - full["cycles"] // 2
    # the mean period claim then reads the long run and names the 20 s rows only among its numerics
    row = claims.period_claim(world.outcomes["long chi=0.8"].run, paper, sens, world.outcomes["chi=0.8"].run)
    assert "rigid limit (horizon 20 s, all cycles: " in row.reason and "r=1e8: " not in row.reason
    p20 = claims.cycles_upto(world.outcomes["chi=0.8"].run, 20.0).mean_period()
    assert "100 s: " in row.reason
    assert row.measured.endswith(f"over 20 s: {p20:.4f} s ({claims._pct(p20, pv.MEAN_PERIOD)})")
