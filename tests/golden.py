"""Golden tables: outcomes pinned in ``tests/data`` (claim -> verdict, stress case -> outcome).

A table is a two-column CSV with a header naming the key and the value. ``assert_pinned`` fails on
any key whose value changed, on a key that is gone and on a key that is new, and says which one
changed from what to what. A change is never re-pinned by a test: whoever changes a verdict on
purpose edits the CSV and gives the reason in the commit message.
"""

from __future__ import annotations

import csv
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"


def load(name: str) -> dict[str, str]:
    """The pinned table ``tests/data/<name>`` as {key: value} (first column: key, second: value)."""
    with open(DATA / name, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert len(header) == 2, f"{name}: expected two columns, got {header}"
    keys = [r[0] for r in body]
    assert len(set(keys)) == len(keys), f"{name}: a {header[0]} is pinned twice"
    return {r[0]: r[1] for r in body}


def differences(pinned: dict[str, str], measured: dict[str, str], noun: str = "claim") -> list[str]:
    """One line per difference, in the pinned table's order, then the new keys."""
    out = []
    for key, want in pinned.items():
        if key not in measured:
            out.append(f"{noun} {key!r} is pinned as {want!r} but was not produced")
        elif measured[key] != want:
            out.append(f"{noun} {key!r} changed from {want!r} to {measured[key]!r}")
    out += [f"{noun} {key!r} is new ({value!r}) and not pinned" for key, value in measured.items()
            if key not in pinned]
    return out


def assert_pinned(name: str, measured: dict[str, str], noun: str = "claim") -> None:
    diffs = differences(load(name), measured, noun)
    assert not diffs, (f"{len(diffs)} difference(s) from the golden table tests/data/{name}:\n  "
                       + "\n  ".join(diffs)
                       + f"\nIf the change is intended, re-pin on purpose: edit tests/data/{name} and give the "
                       "reason in the commit message.")
