"""``validate`` warns where ``evaluate --semantics concurrent`` would refuse the spec.

The oracle is the sweep's own refusal: the run is made (it refuses before any
work) and validate's finding must appear exactly where it does.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from collabassess.api import validate_files
from collabassess.cli.evaluate_cmd import EvaluateRequest, run_evaluate
from collabassess.cli.options import Semantics
from collabassess.engine.refusals import CONCURRENT_REFUSED
from tests.conftest import run_cli


def _spec(tmp_path: Path, factors: int) -> Path:
    """Two lanes, one check, and ``factors`` strategies that each shorten A a little."""
    strategies = {
        f"F{i}": {"effects": [{"change": "A", "time": 1.0 - 0.01 * (i + 1)}]}
        for i in range(factors)
    }
    doc = {
        "version": 1,
        "task": {"name": "many"},
        "agents": {f"R{i}": {"type": "robot", "manipulators": ["arm"]} for i in (1, 2)},
        "actions": {
            "S": {"kind": "setup", "time": 2.0},
            "T": {"kind": "troubleshooting", "time": 8.0},
            "A": {"time": 1.0, "cv": 0.5},
            "B": {"time": 1.5, "cv": 0.5},
            "C": {"time": 0.5, "success": 0.9, "detection": True, "cv": 0.5},
            "E": {"time": 0.7, "cv": 0.5},
        },
        "strategies": strategies,
        "task_plans": {
            "P": {
                "agents": ["R1", "R2"],
                "lanes": {"R1": ["A", "C", "E"], "R2": ["B"]},
                "factors": list(strategies),
            }
        },
    }
    path = tmp_path / f"f{factors}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.mark.parametrize("factors", [3, 4])
def test_the_warning_appears_exactly_where_the_concurrent_run_refuses(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, factors: int
) -> None:
    from collabassess.engine import refusals, sweep

    # A limit of 10 variants: 2^3 = 8 fit, 2^4 = 16 do not (the same rule as at 2^16).
    monkeypatch.setattr(sweep, "PER_VARIANT_CHAIN_LIMIT", 10)
    monkeypatch.setattr(refusals, "PER_VARIANT_CHAIN_LIMIT", 10)
    spec = _spec(tmp_path, factors)
    outcome = validate_files([spec])
    found = [d for d in outcome.diagnostics if d.code == CONCURRENT_REFUSED]
    request = EvaluateRequest(
        spec=spec, semantics=Semantics.concurrent, output=tmp_path / "out.json", quiet=True
    )
    refused = run_evaluate(request) == 2
    assert refused == (factors == 4) == bool(found)
    assert not outcome.unusable


def test_validate_warns_at_the_real_limit_with_the_reason_and_the_fix(tmp_path: Path) -> None:
    spec = _spec(tmp_path, 17)
    result = run_cli("validate", str(spec))
    assert result.returncode == 0, result.stdout  # a warning: the thesis semantics still works
    assert "warning[concurrent-refused]" in result.stdout
    assert "131,072 strategy variants" in result.stdout and "65,536" in result.stdout
    assert "--where" in result.stdout and "--scheduler" in result.stdout
    assert run_cli("validate", "--strict", str(spec)).returncode == 1
    quiet = run_cli("validate", "--ignore", CONCURRENT_REFUSED, "--strict", "-q", str(spec))
    assert CONCURRENT_REFUSED not in quiet.stdout
    # The run it warns about: refused before any work, with the same limit.
    typed = run_cli("evaluate", str(spec), "--semantics", "concurrent", "-q")
    assert typed.returncode == 2 and "131,072 variants" in typed.stderr
    # 2^16 variants are within the limit: no warning.
    fine = validate_files([_spec(tmp_path, 16)])
    assert CONCURRENT_REFUSED not in [d.code for d in fine.diagnostics]


@pytest.mark.slow
def test_the_bundled_specs_are_not_refused() -> None:
    from tests.conftest import SPECS

    outcome = validate_files(sorted(SPECS.glob("*.yaml")))
    assert CONCURRENT_REFUSED not in [d.code for d in outcome.diagnostics]
