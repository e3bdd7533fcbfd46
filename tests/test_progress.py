"""Progress of long work: told per chunk by the sweep, drawn only on a terminal, after 1 s."""

from __future__ import annotations

import io
import itertools
import sys

import pytest

from collabassess.cli import progress
from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.engine.sweep import PER_VARIANT_CHUNK, sweep_spec
from tests.conftest import SPECS


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_concurrent_sweep_tells_its_progress_chunk_by_chunk() -> None:
    told: list[tuple[int, int]] = []
    spec = load_spec(SPECS / "pih.yaml")
    options = EvaluationOptions(semantics="concurrent", cv=0.3)
    sweep_spec(spec, options=options, progress=lambda done, total: told.append((done, total)))
    assert told[-1] == (24, 24)
    assert len(told) == 4  # four plans of six variants, each one chunk (<= 8 variants)
    assert all(b - a <= PER_VARIANT_CHUNK for (a, _), (b, _) in itertools.pairwise(told))


def test_the_bar_is_drawn_only_on_a_terminal_and_after_the_delay(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with progress.progress_bar("evaluating") as update:
        update(1, 2, "variants")  # at once: too early to draw
    assert terminal.getvalue() == ""
    monkeypatch.setattr(progress, "SHOW_AFTER_SECONDS", 0.0)
    with progress.progress_bar("evaluating") as update:
        update(1, 2, "variants")
    assert "evaluating" in terminal.getvalue()
    piped = io.StringIO()
    monkeypatch.setattr(sys, "stderr", piped)
    with progress.progress_bar("evaluating") as update:
        update(1, 2, "variants")
    assert piped.getvalue() == ""
