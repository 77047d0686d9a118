"""Every run judges its own result: ``judge(run)``, used by ``simulate`` (the API, the CLI, the stress suite and
the sweeps see the same findings). A finding names the check, what was measured against which bound, and the
likely cause. Severities: ``fail`` (a physical law or a numerical precondition is broken: the numbers are wrong),
``warn`` (a trap is near: they need care), ``note`` (what a reader should know; not part of the verdict, which is
the worst of fail and warn).

- ``solver``: the integration stopped before t_end, or was interrupted (fail, status 'interrupted').
- ``non_finite``: a non-finite value in the samples or the energy (fail).
- ``energy_rise``: a passive run cannot gain energy: E may rise above its running minimum by at most
  ``max(ENERGY_FLOOR, ENERGY_PER_RTOL rtol) * scale + ENERGY_ABS``, scale = max(abs(E0), E0 - V_min), plus the
  switches' own artefact 0.41 k / r^2 (fail). The floor covers what rtol 1e-10 keeps over the paper's runs (chi =
  1: 1.9e-7 relative over 20 s); a looser rtol loosens it in proportion (measured 1.7 rtol at rtol 1e-4). A warning
  with a switch too soft for k: U(delta) k delta^2 / 2 is then not the switched force's potential.
- ``switch_too_soft``: the switch must be sharp on the impact's scale, r v / omega0 >> 1 (NUMERICS trap 3), judged
  at the slowest impact closing faster than BAND_SPEED (else the fastest): below SHARP_FAIL fail, below SHARP_WARN
  warn (measured: chi_eff 0.803..0.813 for a nominal 0.8 at 4.4); its advice is an r that passes it. Slower chatter
  is not judged, nor a stopper without impacts (a start resting on it closes at rounding speeds).
- ``adhesive_leak`` and ``switch_step``: ``selfimpact.numeric.contact_checks`` on the parameters used (after
  ``--set``): without the adhesion cut the switch leaks an adhesive torque; r above ~1e13 makes it a step in
  double precision (warn).
- ``chi_band``: an impact closing faster than ``judged_speed`` (BAND_SPEED, and r v / omega0 >= 100), not
  overlapping another stopper's, must restitute within ``CHI_BAND`` of the nominal chi (warn). Slower ones feel the
  external load (measured: chi_eff 0.40 -> 0.44 below 0.1 rad/s at chi = 0.4): the model's physics, not an error.
- ``unphysical_impact``: 0 <= chi_eff <= 1 and energy lost >= 0, within ``IMPACT_TOL`` (fail); impacts of several
  stoppers overlapping in time are judged together (energy lost >= 0: coupled through M, one stopper may leave
  faster than it came). Contacts closing slower than the gap's resolution (peak penetration v / omega0 under 100
  ulps of the angle) are removed from the impacts and counted (``below_resolution``, a note: resting or grazing).
- ``event_cap`` and ``projected``: the rigid mode's C step (solver ``cstep``) ended an accumulation at its cap of
  events per step by a plastic impact, or moved a state inside the stopper back onto it (warn; a smaller step).
- ``step_halving``: the C step's samples' error, estimated from the horizon run again at 2h (or h/2; RK4's error
  falls as h^4), above HALVING_WARN (warn) or HALVING_FAIL (fail) of their scale (a fixed step has no error
  control). Measured: <= 1.9e-7 on the paper's scene at h = 1e-4 s over 20 s; 0.028 on links of 0.1 mm at
  h = 5e-4 s, whose end rates were 66 rad/s off.
- ``unmeasured_contact``: contact windows whose impacts could not be measured (their re-integration failed):
  their impacts are missing from the list; fail when the energy changed across them by more than
  UNMEASURED_FAIL of the energy scale (they carried the motion's losses), warn otherwise.
- ``joint_wrap``: a stopper's gap fell below -2 pi (warn): joint angles are not wrapped, so a joint that turns a
  full turn open does not meet the stopper's other face.
- ``mostly_rigid``: a compliant run spent more than half its time in the rigid mode (warn: its numbers are the
  rigid model's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from selfimpact.numeric import contact_checks

ENERGY_FLOOR = 1e-6      # relative to the energy scale: what rtol 1e-10 keeps (chi = 1: <= 1.9e-7 over 20 s)
ENERGY_PER_RTOL = 10     # relative rise per unit rtol above the floor (measured 1.7 rtol at rtol 1e-4)
ENERGY_ABS = 1e-9        # J
CHI_BAND = 0.01          # absolute, on chi_eff
BAND_SPEED = 1.0         # rad/s: impacts that carry the motion (below, chatter under external load)
SHARP_FAIL = 1.0         # r v / omega0 below this: the switch sits near 1/2 through the impact (NUMERICS trap 3)
SHARP_WARN = 10.0        # below this the restitution measurably changes (chi_eff 0.813 for 0.8 at 4.4)
IMPACT_TOL = 1e-3        # on chi_eff in [0, 1] and on energy lost relative to the impact's kinetic energy
ULPS = 100               # resolution of the gap in ulps of the angle
HALVING_WARN = 1e-6      # the C step's change at h/2, relative to the states' scale
HALVING_FAIL = 1e-3
UNMEASURED_FAIL = 1e-3   # energy change across unmeasured contact windows, relative to the energy scale


@dataclass(frozen=True)
class Finding:
    """One check that did not pass.

    Attributes
    ----------
    check : str
        The check's name (see the module).
    severity : {"fail", "warn", "note"}
        ``fail``: the numbers are wrong; ``warn``: they need care; ``note``: for the reader.
    message : str
        What was measured against which bound, and the likely cause.
    value : float or None
        The measured value, in the check's unit (energy_rise: J; switch_too_soft: r v / omega0 [1];
        chi_band and unphysical_impact: chi_eff [1]; event_cap and projected: steps; step_halving: [1];
        unmeasured_contact: J; joint_wrap: rad; mostly_rigid: s; below_resolution: rad/s).
    bound : float or None
        The bound it was held against, in the same unit.
    """

    check: str
    severity: str
    message: str
    value: float | None = None
    bound: float | None = None

    def as_dict(self) -> dict:
        """The fields by name (an entry of the sidecar's ``checks.findings``)."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class Verdict:
    """The findings of one run.

    Attributes
    ----------
    findings : tuple of Finding
        Every check that did not pass, in the order checked.
    """

    findings: tuple[Finding, ...]

    @property
    def status(self) -> str:
        """``pass`` (no finding), ``warn`` (warnings only) or ``fail`` (any failed check)."""
        if any(f.severity == "fail" for f in self.findings):
            return "fail"
        return "warn" if any(f.severity == "warn" for f in self.findings) else "pass"

    def as_dict(self) -> dict:
        """``{"status": ..., "findings": [Finding.as_dict(), ...]}``: the sidecar's ``checks``."""
        return {"status": self.status, "findings": [f.as_dict() for f in self.findings]}


def _state_at(impact, nx: int) -> np.ndarray:
    """A state with the impact's angles and zero rates (the contacts' inertias depend on the angles only)."""
    x = np.zeros(nx)
    x[:len(impact.angles)] = impact.angles
    return x


def resolution_speed(contact, x) -> float:
    """Closing speed [rad/s] whose peak penetration v / omega0 is ULPS ulps of the largest angle of x."""
    n = len(x) // 2
    return contact.omega0(x) * ULPS * np.spacing(max(1.0, float(np.max(np.abs(x[:n])))))


def judged_speed(contact, x) -> float:
    """Closing speed [rad/s] above which an impact of ``contact`` at x must realise the nominal restitution:
    faster than BAND_SPEED (external load negligible) and with r v / omega0 >= 100 (the switch sharp to ~1 %)."""
    return max(BAND_SPEED, 100 * contact.omega0(x) / contact.r)


def _by_name(model, run) -> dict:
    return {c.name: c for c in model.contacts(run.params)} if model.stopper else {}


def screen_impacts(model, run) -> tuple[list, list]:
    """Split a run's impacts into physical ones and contacts below the gap's resolution (see the module)."""
    if not model.stopper or run.mode == "rigid":
        return list(run.impacts), []
    contacts = _by_name(model, run)
    keep, below = [], []
    for im in run.impacts:
        contact = contacts.get(im.contact)
        if contact is None or not math.isfinite(contact.k):
            keep.append(im)
            continue
        v_res = resolution_speed(contact, _state_at(im, model.nx))
        (keep if abs(im.v_before) > v_res or im.sustained else below).append(im)
    return keep, below


def judge(model, run, below_resolution: list = ()) -> Verdict:
    """The findings of ``run`` (a ``simulate.Run``) of ``model``; ``below_resolution``: the contacts
    ``screen_impacts`` removed."""
    found: list[Finding] = []
    tr = run.trajectory
    if tr.failure is not None:
        interrupted = tr.failure.reason.startswith("interrupted")
        found.append(Finding("solver", "fail", ("run interrupted" if interrupted else "integration failed")
                             + f" at t = {tr.failure.t:.9g} s: {tr.failure.reason}"))
    found += _step_events(tr.stats) + _halving(tr.stats)
    energy = run.series.get("energy")
    if run.unresolved and energy is not None and len(energy):
        found.append(_unmeasured(model, run, energy))
    if not np.all(np.isfinite(tr.x)) or (energy is not None and not np.all(np.isfinite(energy))):
        found.append(Finding("non_finite", "fail", "non-finite values in the samples: the solution blew up"))
    contacts = model.contacts(run.params) if model.stopper else []
    contact = [f for j, c in enumerate(contacts) for f in _one_contact(model, run, c, j, len(contacts) > 1)]
    found += contact
    if energy is not None and len(energy) > 1 and np.all(np.isfinite(energy)) and np.all(np.isfinite(tr.x)):
        soft = any(f.check == "switch_too_soft" for f in contact)
        found += _energy(model, energy, run, soft)
    if below_resolution:
        v = max(abs(im.v_before) for im in below_resolution)
        found.append(Finding("below_resolution", "note", f"{len(below_resolution)} contacts closed slower than "
                             "the gap's resolution (peak penetration under 100 ulps of the angle; fastest "
                             f"{v:.3g} rad/s) and are not reported as impacts: the links were resting or "
                             "grazing at the stopper", float(v), None))
    found += _impacts(model, run)
    if len(tr.x):
        for c in contacts:
            gaps = c.gaps(tr.x)[:, 0]
            if np.any(gaps < -2 * math.pi):
                found.append(Finding("joint_wrap", "warn", f"the {c.name} stopper's gap reached {gaps.min():.3g} rad, "
                                     "below -2 pi: the model does not wrap joint angles, so the stopper's other face "
                                     "is not met (a real joint cannot turn a full turn)", float(gaps.min()),
                                     -2 * math.pi))
    rigid_time = sum(p.t1 - p.t0 for p in run.phases if p.mode.startswith("rigid-"))
    if run.mode == "compliant" and tr.t[-1] > 0 and rigid_time > 0.5 * (tr.t[-1] - tr.t[0]):
        found.append(Finding("mostly_rigid", "warn", f"the compliant run spent {rigid_time:.4g} s of "
                             f"{tr.t[-1] - tr.t[0]:.4g} s in the rigid mode (chatter cascades the compliant "
                             "integrator could not afford): its numbers there are the rigid model's",
                             rigid_time, 0.5 * (tr.t[-1] - tr.t[0])))
    return Verdict(tuple(found))


def energy_scale(model, run) -> float:
    """The run's energy scale [J], independent of where V = 0 is put: the larger of abs(E0) and E0 - V_min, the
    initial energy above the lowest potential (the emitted ``mechanical_energy`` at rest, least over the
    links hanging down or standing up: the extremes of a potential in cos(theta_i))."""
    e0 = float(run.series["energy"][0])
    if not model.has("mechanical_energy"):
        return abs(e0)
    f = model.function("mechanical_energy")
    n = model.nq
    corners = np.array([[math.pi * ((i >> j) & 1) for j in range(n)] + [0.0] * n for i in range(2**n)])
    v_min = float(np.min(np.array(f.map(len(corners))(corners.T, list(run.params.vector)))))
    return max(abs(e0), e0 - v_min)


def switch_artefact(model, run) -> float:
    """Largest energy rise [J] the smooth switches themselves can make: the stored term U(delta) k delta^2 / 2 is
    not the potential of the switched force, and one passage through a switch's width changes E by at most
    (k / 2) int U'(delta) delta^2 d(delta) = (k / 2) (pi^2 / 12) / r^2 ~ 0.41 k / r^2 (summed over the contacts)."""
    if not model.stopper:
        return 0.0
    # k / r / r: r**2 overflows at r = 1e300
    return sum(0.5 * math.pi**2 / 12 * c.k / c.r / c.r for c in model.contacts(run.params)
               if math.isfinite(c.k) and math.isfinite(c.r))


_STEP_EVENTS = (("capped", "event_cap", "reached its cap of {cap} events per step: each ended an accumulation of "
                 "impacts there by a plastic one, not at resting_speed as the model does"),
                ("projected", "projected", "found the links inside the stopper by more than contact_tolerance (a "
                 "graze between its samples, or after the event cap) and moved them back onto it"))


def _step_events(stats: dict) -> list[Finding]:
    """The fixed-step rigid mode (solver ``cstep``) departs from the model in two places, counted per step."""
    out = []
    for key, check, what in _STEP_EVENTS:
        if stats.get(key):
            n = int(stats[key])
            what = what.format(cap=stats.get("event_cap", 0))
            out.append(Finding(check, "warn", f"{n} step(s) of the C step {what}; lower the step", float(n), 0.0))
    return out


def _halving(stats: dict) -> list[Finding]:
    err = stats.get("halving_error")
    if err is None or err <= HALVING_WARN:      # nan falls through: a failed re-run is judged as a failure
        return []
    severity = "fail" if not err <= HALVING_FAIL else "warn"
    return [Finding("step_halving", severity, f"the C step's samples are off by about {err:.3g} of their scale "
                    f"(estimated from the horizon run again at twice or half the step; bound {HALVING_WARN:g}, fail "
                    f"above {HALVING_FAIL:g}): the fixed step is too long for this motion; lower the step", float(err),
                    HALVING_WARN)]


def _unmeasured(model, run, energy: np.ndarray) -> Finding:
    """The contact windows the impact measurement could not re-integrate, judged by the energy change across
    them."""
    t = run.trajectory.t
    change = 0.0
    for t0, t1, _ in run.unresolved:
        i0, i1 = (min(int(np.searchsorted(t, v)), len(t) - 1) for v in (t0, t1))
        change += abs(float(energy[i1] - energy[i0]))
    bound = UNMEASURED_FAIL * energy_scale(model, run)
    t0, t1, why = run.unresolved[0]
    span = sum(b - a for a, b, _ in run.unresolved)
    return Finding("unmeasured_contact", "fail" if not change <= bound else "warn",
                   f"{len(run.unresolved)} contact window(s) ({span:.3g} s in all, the first {t0:.6g} .. {t1:.6g} s: "
                   f"{why}) could not be measured: their impacts are missing from the list; the energy changed by "
                   f"{change:.3g} J across them (fail above {bound:.3g} J, {UNMEASURED_FAIL:g} of the energy scale)",
                   change, bound)


def _energy(model, energy: np.ndarray, run, soft: bool) -> list[Finding]:
    rise_all = energy - np.minimum.accumulate(energy)
    rise = float(np.max(rise_all))
    scale, artefact = energy_scale(model, run), switch_artefact(model, run)
    cstep = run.options.solver == "cstep"      # fixed steps: no rtol to loosen the bound
    rtol = 0.0 if cstep else run.options.rtol
    bound = max(ENERGY_FLOOR, ENERGY_PER_RTOL * rtol) * scale + artefact + ENERGY_ABS
    if rise <= bound:
        return []
    k = int(np.argmax(rise_all))
    where = (f"energy rose by {rise:.3g} J (to {energy[k]:.6g} J at t = {run.trajectory.t[k]:.6g} s) in a passive "
             f"run, bound {bound:.3g} J ("
             + (f"{ENERGY_FLOOR:g}" if cstep else f"max({ENERGY_FLOOR:g}, {ENERGY_PER_RTOL:g} rtol)")
             + f" x {scale:.3g} J + the switch's {artefact:.2g} J + {ENERGY_ABS:g} J)")
    if cstep:
        return [Finding("energy_rise", "fail", where + f": the numbers are wrong; the C step's fixed step "
                        f"{run.options.step:g} s is too long for this motion (lower the step)", rise, bound)]
    if soft:    # E is then not a Lyapunov function of the switched force: the rise is the switch's artefact
        return [Finding("energy_rise", "warn", where + ": with the switch too soft for k (see switch_too_soft) the "
                        "energy output is not conserved by the switched force; raise r", rise, bound)]
    return [Finding("energy_rise", "fail", where + ": the numbers are wrong; likely a tolerance too loose "
                    "(lower rtol) or a switch too soft for k (raise r)", rise, bound)]


def _one_contact(model, run, contact, j: int, named: bool) -> list[Finding]:
    out = []
    mine = [im for im in run.impacts if im.contact == contact.name]
    compliant = [im for im in mine if im.duration > 0 and not im.sustained]
    # the impacts that happened: the compliant ones measured, else closings estimated from the samples, else those
    # the rigid mode finished in a handover
    speeds, source = [abs(im.v_before) for im in compliant], ""
    if not speeds:
        speeds, source = _closing_speeds(model, run, j), " (closing speeds estimated from the samples before each " \
            "contact: impacts not measured)"
    if not speeds:
        speeds, source = [abs(im.v_before) for im in mine if abs(im.v_before) > 0], " (closing speeds of the rigid " \
            "impacts that finished its chatter cascades)"
    carrying = [v for v in speeds if v >= BAND_SPEED]
    # the slowest impact that carries the motion (or the fastest, or 1 rad/s when there is none)
    v_ref = min(carrying) if carrying else max(speeds, default=1.0)
    # where the impacts happen: their configurations (the chain's inertia varies); else the run's start
    at = [_state_at(im, model.nx) for im in (compliant or mine)] or [run.x0]
    w0, k, r = max(contact.omega0(x) for x in at), contact.k, contact.r
    which = f"the {contact.name} stopper: " if named else ""
    for _, msg, _ in contact_checks(k, r, k / w0**2, contact.load(), bool(contact.blocks.get("adhesion_cut", True)),
                                    v_ref):
        name = "adhesive_leak" if "adhesive" in msg else "switch_step" if "ulps" in msg else None
        if name is not None and (run.mode != "rigid" or name == "switch_step"):
            out.append(Finding(name, "warn", which + msg))
    if run.mode == "rigid" or not speeds:
        return out      # the rigid mode does not use the switch; nor does a run whose stopper saw no impact
    sharpness = r * v_ref / w0
    # the advice holds whichever impact is the slowest to carry the motion at the new r: this check judges none
    # slower than BAND_SPEED while any carries it
    v_low = min(v_ref, BAND_SPEED)
    if sharpness < SHARP_WARN:
        how = "far too soft" if sharpness < 0.1 else "too soft" if sharpness < SHARP_FAIL else "soft"
        msg = (f"{which}r = {r:g} is {how} for k = {k:g} N m/rad: r v / omega0 = {sharpness:.3g} at v = "
               f"{v_ref:.3g} rad/s (omega0 = {w0:.3g} rad/s), so the switch is smeared over the impact "
               f"({'near 1/2 through it: k, c and chi change' if sharpness < SHARP_FAIL else 'chi changes'}); "
               f"use r >= {SHARP_WARN * w0 / v_low:.2g} (this check's bound at every impact faster than "
               f"{v_low:.3g} rad/s; r >= {100 * w0 / v_low:.2g} keeps their chi_eff within 1 % of the nominal chi)")
        msg += source
        chi = contact.restitution(at[0])
        if compliant and math.isfinite(chi):
            carried = [im for im in compliant if abs(im.v_before) >= BAND_SPEED]
            chis = [im.chi for im in carried or compliant]
            msg += f" (measured chi_eff {min(chis):.4g} .. {max(chis):.4g} against the nominal {chi:.4g})"
        out.append(Finding("switch_too_soft", "fail" if sharpness < SHARP_FAIL else "warn", msg, sharpness,
                           SHARP_FAIL if sharpness < SHARP_FAIL else SHARP_WARN))
    return out


def _closing_speeds(model, run, j: int = 0) -> list[float]:
    """Closing speeds [rad/s] of contact j in a compliant run whose impacts were not measured: the gap rate at
    the last sample before each growth of its contact impulse (within gravity x one output interval of the speed
    at contact)."""
    impulse = run.series.get("impulse")
    if run.mode != "compliant" or impulse is None or len(run.trajectory.t) < 2:
        return []
    first = np.asarray(impulse).reshape(len(run.trajectory.t), -1)[:, j]
    before = np.nonzero(np.diff(first) > 1e-12)[0]
    if not len(before):
        return []
    before = before[np.concatenate([[True], np.diff(before) > 1])]   # the first of each run
    contact = model.contacts(run.params)[j]
    rates = contact.gaps(run.trajectory.x[before])[:, 1]
    # a closing slower than the gap's resolution is a resting contact, as screen_impacts has it for measured ones
    return [float(v) for x, v in zip(run.trajectory.x[before], rates) if v > resolution_speed(contact, x)]


def _coupled(impacts) -> list[list]:
    """The impacts in groups: an impact whose contact overlaps another stopper's in time (within its duration;
    the rigid mode's simultaneous impacts share their instant) is one group with it. In a group each stopper's
    chi_eff and share of the energy are not bounded by themselves (the impulses couple through M); their sum of
    energy lost is."""
    order = sorted(impacts, key=lambda im: im.t)
    groups: list[list] = []
    end = -math.inf
    for im in order:
        if groups and im.t <= end + 1e-12 and im.contact not in {o.contact for o in groups[-1]}:
            groups[-1].append(im)
        else:
            groups.append([im])
            end = -math.inf
        end = max(end, im.t + (im.duration if math.isfinite(im.duration) else 0.0))
    return groups


def _impacts(model, run) -> list[Finding]:
    """Impacts on the switch's sharp side must have 0 <= chi_eff <= 1 and lose energy >= 0 (the soft ones are
    named by ``switch_too_soft``; their restitution is the smeared switch's)."""
    out, bad, groups = [], [], _coupled(run.impacts)
    contacts, rigid = _by_name(model, run), run.mode == "rigid" or not model.stopper
    energy = run.series.get("energy")
    e_scale = float(np.max(np.abs(energy))) if energy is not None and len(energy) else 0.0

    def sharp(im) -> bool:
        """On the switch's sharp side (r v / omega0 >= SHARP_WARN); every rigid-mode impact."""
        c = contacts.get(im.contact)
        return rigid or c is None or c.r * abs(im.v_before) / c.omega0(_state_at(im, model.nx)) >= SHARP_WARN

    def tol(ims) -> float:
        # IMPACT_TOL of the impacts' own kinetic energy ~ |impulse v| / 2, plus the rounding of E itself (1e3 ulps
        # of the largest |E| of the run)
        return (IMPACT_TOL * 0.5 * sum(abs(im.impulse * im.v_before) for im in ims) + 1e3 * np.spacing(e_scale)
                + ENERGY_ABS)

    for group in groups:
        ims = [im for im in group if not im.sustained and math.isfinite(im.chi) and sharp(im)]
        if len(group) == 1 and ims:
            im = ims[0]
            if not (-IMPACT_TOL <= im.chi <= 1 + IMPACT_TOL) or im.energy_lost < -tol(ims):
                bad.append(im)
        elif ims and sum(im.energy_lost for im in group) < -tol(group):
            bad.append(min(group, key=lambda im: im.energy_lost))
    if bad:
        im = bad[0]
        out.append(Finding("unphysical_impact", "fail", f"{len(bad)} impacts break 0 <= chi_eff <= 1 or lose "
                           f"negative energy (first at t = {im.t:.9g} s on the {im.contact} stopper: chi_eff "
                           f"{im.chi:.4g}, energy lost {im.energy_lost:.3g} J, closing at {im.v_before:.3g} rad/s)",
                           float(im.chi), 1.0))
    if run.mode == "compliant" and model.stopper:
        alone = {id(g[0]) for g in groups if len(g) == 1}     # a coupled impact has no nominal chi of its own
        off = []
        for im in run.impacts:
            c = contacts.get(im.contact)
            if c is None or im.sustained or not im.duration > 0 or id(im) not in alone:
                continue
            x = _state_at(im, model.nx)
            chi = c.restitution(x)
            if math.isfinite(chi) and abs(im.v_before) >= judged_speed(c, x) and abs(im.chi - chi) > CHI_BAND:
                off.append((im, chi, judged_speed(c, x)))
        if off:
            worst, chi, v_judge = max(off, key=lambda o: abs(o[0].chi - o[1]))
            out.append(Finding("chi_band", "warn", f"{len(off)} impacts faster than {v_judge:.3g} rad/s restitute "
                               f"outside chi = {chi:.4g} +- {CHI_BAND:g} (worst {worst.chi:.4g} at t = {worst.t:.6g} "
                               f"s on the {worst.contact} stopper): the contact does not realise the nominal "
                               "restitution (a soft switch, or k and r too far apart)", float(worst.chi), CHI_BAND))
    return out
