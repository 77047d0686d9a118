"""The golden-table comparison itself: a change, a missing and a new entry each fail, naming the entry."""

import pytest

from tests import golden


def test_a_changed_verdict_fails_naming_the_claim_and_both_verdicts():
    pinned = golden.load("paper/verdicts_quick.csv")
    measured = {**pinned, "mean period on the asymptotic zone": "reproduced"}
    with pytest.raises(AssertionError) as info:
        golden.assert_pinned("paper/verdicts_quick.csv", measured)
    text = str(info.value)
    assert "1 difference(s)" in text
    assert "claim 'mean period on the asymptotic zone' changed from 'not judged (horizon)' to 'reproduced'" in text
    assert "edit tests/data/paper/verdicts_quick.csv and give the reason in the commit message" in text


def test_missing_and_new_entries_are_differences():
    diffs = golden.differences({"a": "pass", "b": "warn"}, {"a": "pass", "c": "fail"}, noun="case")
    assert diffs == ["case 'b' is pinned as 'warn' but was not produced", "case 'c' is new ('fail') and not pinned"]
    assert golden.differences({"a": "pass"}, {"a": "pass"}) == []


@pytest.mark.parametrize("name, allowed", [
    ("paper/verdicts_quick.csv", {"reproduced", "partly", "not reproduced", "not judged (horizon)"}),
    ("paper/verdicts_full.csv", {"reproduced", "partly", "not reproduced", "not judged (horizon)"}),
    ("stress/outcomes_quick.csv", {"pass", "warn", "fail"}),
    ("stress/outcomes_full.csv", {"pass", "warn", "fail"}),
])
def test_the_tables_hold_only_verdicts(name, allowed):
    table = golden.load(name)
    assert table and set(table.values()) <= allowed


def test_quick_and_full_reproduce_judge_the_same_claims():
    assert list(golden.load("paper/verdicts_quick.csv")) == list(golden.load("paper/verdicts_full.csv"))
