"""Every command's output on the bundled specs and seeded simulations is pinned byte for byte."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.golden import GOLDEN, digests, run_all


@pytest.mark.slow  # every command on every bundled spec: 1.2 min
def test_outputs_match_the_golden_hashes(tmp_path: Path) -> None:
    expected = json.loads(GOLDEN.read_text())
    actual = digests(run_all(tmp_path))
    changed = sorted(k for k in expected.keys() | actual.keys() if expected.get(k) != actual.get(k))
    assert not changed, (
        "outputs changed (if intended: python -m tests.golden --update): " + ", ".join(changed)
    )
