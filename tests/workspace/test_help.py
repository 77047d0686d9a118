"""Every verb's --help shows an example of itself (issue 17 item 5)."""

import argparse

import pytest

from selfimpact import cli


def _verbs():
    parser = cli.build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


@pytest.mark.parametrize("verb", sorted(_verbs()))
def test_every_verb_help_shows_an_example(verb):
    sub = _verbs()[verb]
    text = sub.format_help()
    assert sub.formatter_class is argparse.RawDescriptionHelpFormatter   # the example keeps its lines
    assert "example" in text
    examples = [line.strip() for line in text.split("example", 1)[1].splitlines() if line.strip().startswith(
        "selfimpact ")]
    assert examples and all(line.split()[1] == verb for line in examples)
