"""Every hoop command writes the bits it wrote before the code was reshaped (tests/data/goldens.json).

The commands run in a fresh interpreter (32-bit JAX, two CPU devices where the command takes
``--cpu-devices``), as a user runs them. A golden changes only with a documented change of
meaning (CHANGELOG.md); regenerate it with ``python tests/goldens.py --write NAME``.
"""

import json
import subprocess
import sys

import pytest
from goldens import COMMANDS, GOLDEN_FILE

GOLDEN = json.loads(GOLDEN_FILE.read_text())


@pytest.fixture(scope="module")
def current():
    out = subprocess.run(
        [sys.executable, str(GOLDEN_FILE.parent.parent / "goldens.py"), *COMMANDS],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_outputs_equal_the_goldens_bit_for_bit(current, name):
    assert set(GOLDEN) == set(COMMANDS)
    for file, expected in GOLDEN[name].items():
        got = current[name][file]
        if isinstance(expected, dict):
            differ = sorted(k for k in expected.keys() | got.keys() if expected.get(k) != got.get(k))
            assert not differ, f"{name}: {file}: {differ}"
        else:
            assert got == expected, f"{name}: {file}"
