"""Every hoop command writes the bits it wrote before the code was reshaped (tests/data/goldens.json).

The commands run one after another in a fresh interpreter (32-bit JAX, one CPU device), as a
user runs them. Every array and number a golden holds must come back
bit for bit; fields added since (a new status rate, a definition) are allowed. A golden
changes only with a documented change of meaning (CHANGELOG.md); regenerate it with
``python tests/goldens.py --write NAME``.
"""

import json
import os
import subprocess
import sys

import pytest
from conftest import as_a_user
from goldens import COMMANDS, GOLDEN_FILE

GOLDEN = json.loads(GOLDEN_FILE.read_text())


@pytest.fixture(scope="module")
def current():
    # Compiled as a user's commands are: without the suite's quick compile (conftest.py).
    env = as_a_user(dict(os.environ))
    out = subprocess.run(
        [sys.executable, str(GOLDEN_FILE.parent.parent / "goldens.py"), *COMMANDS],
        capture_output=True, text=True, timeout=600, check=False, env=env,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def missing_or_different(expected, got, path=""):
    """The paths at which ``got`` lacks or changes a value of ``expected`` (extra keys allowed)."""
    if isinstance(expected, dict):
        if not isinstance(got, dict):
            return [path or "/"]
        out = []
        for k, v in expected.items():
            out += missing_or_different(v, got[k], f"{path}/{k}") if k in got else [f"{path}/{k}"]
        return out
    if isinstance(expected, list):
        if not isinstance(got, list) or len(got) != len(expected):
            return [path]
        return [p for i, (e, g) in enumerate(zip(expected, got, strict=True))
                for p in missing_or_different(e, g, f"{path}[{i}]")]  # fmt: skip
    return [] if expected == got else [path]


def test_the_comparison_catches_a_changed_or_missing_value():
    golden = {"a": {"x": "1.5", "y": ["2", "3"]}, "b": "sha"}
    assert missing_or_different(golden, {**golden, "new": 1}) == []
    assert missing_or_different(golden, {"a": {"x": "1.5", "y": ["2", "4"]}, "b": "sha"}) == ["/a/y[1]"]
    assert missing_or_different(golden, {"a": {"y": ["2", "3"]}, "b": "sha"}) == ["/a/x"]


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_outputs_equal_the_goldens_bit_for_bit(current, name):
    assert set(GOLDEN) == set(COMMANDS)
    differ = missing_or_different(GOLDEN[name], current[name])
    assert not differ, f"{name}: {differ[:10]}"
