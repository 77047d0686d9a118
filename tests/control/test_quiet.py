"""The control API prints nothing unless asked (control/quiet.py, ocp.swing, ocp.identify): CasADi's NaN/Inf
warnings and IPOPT's log are held back and counted, shown at ``print_level`` > 0; CVODES' warnings in
``identify`` shown only when ``verbose``, a trial it cannot integrate rejected, a guess it cannot integrate
refused by name.

About 5 s: two swings on ``swing`` at N = 25 (~1 s each) and three short identifications.
"""

import re
import sys

import pytest

from selfimpact.control import ocp, quiet
from selfimpact.runtime import Model, SettingError

WARNING = re.compile(r"failed: (?:NaN|Inf) detected for output")


@pytest.fixture(scope="module")
def swing_model():
    return Model.load("swing")


def test_a_default_swing_prints_nothing_and_counts_the_overflows(capfd, swing_model):
    res = ocp.swing(swing_model, N=25)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    # measured: two of IPOPT's second-order corrections overflow an RK4 rollout (CasADi printed a warning for each)
    assert res.success and res.nonfinite_evaluations == 2


def test_print_level_shows_ipopts_log_and_every_warning_it_counts(capfd, swing_model):
    res = ocp.swing(swing_model, N=25, print_level=3)
    out, err = capfd.readouterr()
    assert "EXIT: Optimal Solution Found." in out and "Number of Iterations....: 74" in out
    assert len(WARNING.findall(out + err)) == res.nonfinite_evaluations == 2


def test_the_held_streams_count_a_warning_written_in_pieces(capsys):
    with quiet.held(False) as tally:
        sys.stderr.write('CasADi - WARNING("solver:nlp_g failed: NaN dete')
        sys.stderr.write('cted for output g, at (row 44, col 0).")\nnext')
        print("solver:nlp_jac_g failed: Inf detected for output jac_g_x", end="")   # no newline: counted at the end
        print("an unrelated line mentioning NaN")
    assert tally.nonfinite == 2 and capsys.readouterr() == ("", "")
    with quiet.held(True, tally):
        print("IPOPT's log")
        sys.stderr.write("x failed: Inf detected for output g\n")
    assert tally.nonfinite == 3 and capsys.readouterr() == ("IPOPT's log\n", "x failed: Inf detected for output g\n")


def test_identify_holds_cvodes_back_and_rejects_a_trial_it_cannot_integrate(capfd, paper):
    # from (xi, log10 k) = (0.5, 7) the first two Levenberg-Marquardt trials are too stiff for CVODES (measured:
    # CV_TOO_MUCH_WORK; ~400 lines of CVODES and CasADi warnings before)
    res = ocp.identify(paper, T=0.3, guess=(0.5, 7.0), max_iter=2)
    assert capfd.readouterr() == ("", "")
    assert res.failed_evaluations == 2 and res.nonfinite_evaluations > 0 and res.iterations == 2
    assert res.message == "stopped at max_iter = 2 after 2 iterations"
    loud = ocp.identify(paper, T=0.3, guess=(0.5, 7.0), max_iter=2, verbose=True)
    out, err = capfd.readouterr()
    assert "mxstep steps taken before reaching tout" in out + err
    assert len(WARNING.findall(out + err)) == loud.nonfinite_evaluations == res.nonfinite_evaluations


def test_identify_refuses_a_guess_cvodes_cannot_integrate(capfd, paper):
    with pytest.raises(SettingError, match=r"guess = \(0\.5, 9\.0\): CVODES cannot integrate the model over "
                                           r"T = 0\.3 s there \(CV_TOO_MUCH_WORK\); start nearer"):
        ocp.identify(paper, T=0.3, guess=(0.5, 9.0))
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("value", [1, "yes", None])
def test_verbose_is_a_bool(paper, value):
    with pytest.raises(SettingError, match=f"verbose = {re.escape(repr(value))}: allowed True or False"):
        ocp.identify(paper, T=0.3, verbose=value)
