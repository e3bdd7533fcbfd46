"""The bad-input corpus: every file gets its located diagnostic, fast, never a traceback."""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import pytest

from collabassess.api import from_dict, validate_files
from collabassess.exception import SpecInvalid
from tests.conftest import FIXTURES, run_cli

EXPECTED = {
    "agent_cost_per_hour_and_second.yaml": ("cost-per-hour-and-second", 4),
    "bad_economics.yaml": ("wrong-type", 13),
    "bonded_not_human.yaml": ("bonded-not-human", 11),
    "bool_as_yes.yaml": ("wrong-type", 11),
    "coordination_same_lane.yaml": ("coordination-lanes", 15),
    "coordination_single.yaml": ("coordination-size", 15),
    "custom_tag.yaml": ("yaml-tag", 2),
    "cycle.yaml": ("plan-cycle", 14),
    "dangling_action.yaml": ("ref-action", 12),
    "dangling_agent.yaml": ("ref-agent", 12),
    "dangling_strategy.yaml": ("ref-strategy", 12),
    "detection_last.yaml": ("detection-last", 12),
    "duplicate_key.yaml": ("duplicate-key", 11),
    "effect_bad_after.yaml": ("ref-action", 17),
    "effect_negative_time.yaml": ("negative-time", 16),
    "effect_no_kind.yaml": ("effect-kind", 16),
    "effect_unknown_action.yaml": ("ref-action", 16),
    "empty.yaml": ("empty-file", 1),
    "inf_time.yaml": ("not-finite", 11),
    "lane_not_manipulator.yaml": ("lane-executor", 15),
    "lane_repeat.yaml": ("lane-repeat", 12),
    "list_key.yaml": ("yaml-key", 2),
    "malformed.yaml": ("yaml-syntax", 3),
    "missing_version.yaml": ("missing-key", 1),
    "multi_document.yaml": ("yaml-multidoc", 13),
    "nan_time.yaml": ("not-finite", 11),
    "negative_time.yaml": ("out-of-range", 11),
    "no_troubleshooting.yaml": ("troubleshooting-unresolved", 9),
    "non_utf8.yaml": ("not-utf8", 2),
    "pattern_mismatch.yaml": ("pattern-mismatch", 12),
    "python_tag.yaml": ("yaml-tag", 2),
    "quoted_number.yaml": ("wrong-type", 11),
    "setup_ambiguous.yaml": ("setup-unresolved", 13),
    "setup_in_lane.yaml": ("action-kind", 12),
    "success_above_one.yaml": ("out-of-range", 11),
    "success_negative.yaml": ("out-of-range", 11),
    "strategy_negative_investment.yaml": ("out-of-range", 13),
    "strategy_unknown_money_key.yaml": ("unknown-key", 13),
    "success_not_detection.yaml": ("success-not-detection", 11),
    "tiny_time.yaml": ("out-of-range", 8),
    "top_list.yaml": ("not-a-mapping", 1),
    "top_scalar.yaml": ("not-a-mapping", 1),
    "unknown_key.yaml": ("unknown-key", 11),
    "unknown_top_key.yaml": ("unknown-key", 13),
    "wrong_type_time.yaml": ("wrong-type", 11),
    "wrong_version.yaml": ("bad-value", 1),
    "zero_setup_time.yaml": ("time-zero", 6),
    "zero_subplan_time.yaml": ("subplan-zero-time", 11),
}
UNUSABLE = {
    "empty.yaml",
    "malformed.yaml",
    "non_utf8.yaml",
    "top_list.yaml",
    "top_scalar.yaml",
    "duplicate_key.yaml",
    "custom_tag.yaml",
    "python_tag.yaml",
    "multi_document.yaml",
    "list_key.yaml",
}


def test_corpus_is_complete() -> None:
    on_disk = {p.name for p in (FIXTURES / "invalid").glob("*.yaml")}
    assert on_disk == set(EXPECTED)
    assert len(on_disk) >= 30


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_invalid_fixture_gets_located_diagnostic(name: str) -> None:
    code, line = EXPECTED[name]
    start = time.perf_counter()
    outcome = validate_files([FIXTURES / "invalid" / name])
    elapsed = time.perf_counter() - start
    found = {(d.code, d.line) for d in outcome.diagnostics}
    assert (code, line) in found, outcome.diagnostics
    assert all(d.file.endswith(name) and d.message and d.hint for d in outcome.diagnostics)
    assert outcome.unusable == (name in UNUSABLE)
    assert elapsed < 2.0


def _big_inputs(tmp: Path) -> dict[str, tuple[Path, str]]:
    laughs = ["version: 1", 'a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 12):
        prev = f"*a{i - 1}"
        laughs.append(f"a{i}: &a{i} [{', '.join([prev] * 8)}]")
    bomb = tmp / "billion_laughs.yaml"
    bomb.write_text("\n".join(laughs) + "\n")
    deep = tmp / "deep.yaml"
    deep.write_text("version: 1\nx: " + "[" * 100_000 + "]" * 100_000 + "\n")
    deep_map = tmp / "deep_map.yaml"
    deep_map.write_text("version: 1\nx: " + "{a: " * 100_000 + "1" + "}" * 100_000 + "\n")
    huge = tmp / "huge.yaml"
    with huge.open("w") as handle:
        handle.write("version: 1\ncomment: |\n")
        line = "  " + "x" * 98 + "\n"
        handle.write(line * (50 * 1024 * 1024 // len(line)))
    return {
        "bomb": (bomb, "yaml-too-large"),
        "deep": (deep, "yaml-too-deep"),
        "deep_map": (deep_map, "yaml-too-deep"),
        "huge": (huge, "file-too-large"),
    }


def test_hostile_inputs_are_refused_quickly(tmp_path: Path) -> None:
    for label, (path, code) in _big_inputs(tmp_path).items():
        start = time.perf_counter()
        outcome = validate_files([path])
        elapsed = time.perf_counter() - start
        assert outcome.unusable, label
        assert [d.code for d in outcome.diagnostics] == [code], label
        assert elapsed < 2.0, (label, elapsed)


@pytest.mark.parametrize(
    "name", ["cycle.yaml", "python_tag.yaml", "non_utf8.yaml", "effect_no_kind.yaml"]
)
def test_cli_reports_without_traceback(name: str) -> None:
    path = str(FIXTURES / "invalid" / name)
    result = run_cli("validate", path)
    assert result.returncode == (2 if name in UNUSABLE else 1)
    assert "Traceback" not in result.stdout + result.stderr
    assert f"{path}:" in result.stdout
    evaluated = run_cli("evaluate", path)
    assert evaluated.returncode == 2
    assert "Traceback" not in evaluated.stderr
    assert f"{path}:" in evaluated.stderr


def test_missing_file_is_unusable() -> None:
    result = run_cli("validate", "no/such/spec.yaml")
    assert result.returncode == 2
    assert "the file does not exist" in result.stdout


def test_an_effect_on_a_misspelt_action_suggests_the_defined_one(tmp_path: Path) -> None:
    """As a lane's reference does: a strategy's change of 'Plce' asks for 'Place'."""
    text = (FIXTURES / "invalid" / "effect_unknown_action.yaml").read_text()
    text = text.replace("  A3: {time: 1.5}", "  A3: {time: 1.5}\n  Place: {time: 1.0}")
    near = tmp_path / "near.yaml"
    near.write_text(text.replace("{change: A7,", "{change: Plce,"))
    case = tmp_path / "case.yaml"  # too short for a spelling match; case is the typo
    case.write_text(text.replace("{change: A7,", "{change: a3,"))
    far = tmp_path / "far.yaml"
    far.write_text(text)
    hints = {
        path.name: [(d.code, d.hint) for d in validate_files([path]).diagnostics]
        for path in (near, case, far)
    }
    assert hints == {
        "near.yaml": [("ref-action", "did you mean 'Place'?")],
        "case.yaml": [("ref-action", "did you mean 'A3'?")],
        "far.yaml": [("ref-action", "define it under actions")],
    }
    kitting = str(FIXTURES.parent.parent / "specs" / "kitting.yaml")
    whatif = run_cli("whatif", kitting, "--action", "inspct", "--time", "3")
    assert whatif.returncode == 2
    assert "--action 'inspct' is not an action of this spec (did you mean 'Inspect'?)" in (
        whatif.stderr
    )


def test_a_check_at_the_end_names_the_lane_or_the_sequence(tmp_path: Path) -> None:
    """A lane has a name; a single ``sequence`` has none of its own to show."""
    sequence = FIXTURES / "invalid" / "detection_last.yaml"  # P: {..., sequence: [A1, A3, A2]}
    [finding] = validate_files([sequence]).diagnostics
    assert finding.message == "the sequence ends with the detection action 'A2'"
    lanes = tmp_path / "lanes.yaml"
    lanes.write_text(
        "version: 1\ntask: {name: t}\nagents:\n  Y: {type: robot, manipulators: [left, right]}\n"
        "actions:\n  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n"
        "  a: {time: 1}\n  c: {time: 1, success: 0.9, detection: true}\n"
        "task_plans:\n  P: {agent: Y, lanes: {left: [a], right: [c]}}\n"
    )
    [finding] = [d for d in validate_files([lanes]).diagnostics if d.code == "detection-last"]
    assert finding.message == "lane 'right' ends with the detection action 'c'"


def test_a_text_cut_at_a_comma_inside_braces_gets_the_quoting_hint(tmp_path: Path) -> None:
    """``{goal: Pick a cover, place it}``: YAML reads 'place it' as a key; no key has a
    space, so the hint says to quote the text."""
    path = tmp_path / "comma.yaml"
    path.write_text(
        "version: 1\ntask: {name: t, goal: Pick a cover, place it}\nagents:\n"
        "  R: {type: robot}\nactions:\n  s: {kind: setup, time: 1}\n"
        "  f: {kind: troubleshooting, time: 2}\n  a: {time: 1}\n"
        "task_plans:\n  P: {agent: R, sequence: [a]}\n"
    )
    [finding] = validate_files([path]).diagnostics
    assert (finding.code, finding.line, finding.column) == ("unknown-key", 2, 37)
    assert finding.hint.startswith("put the text before it in quotes if it contains a comma")


def _one_action_time(folder: Path, written: str, flow: bool) -> Path:
    """A spec whose one action's time is ``written`` as typed, in {...} or as a block."""
    path = folder / "comma.yaml"
    action = f"  a: {{time: {written}}}\n" if flow else f"  a:\n    time: {written}\n"
    path.write_text(
        "version: 1\ntask: {name: t}\nagents:\n  R: {type: robot}\nactions:\n"
        "  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n"
        + action
        + "task_plans:\n  P: {agent: R, sequence: [a]}\n"
    )
    return path


@pytest.mark.parametrize(
    ("written", "number", "flow"),
    [("3,2", "3.2", True), ("3,05", "3.05", True), ("12,5", "12.5", True), ("3,2", "", False)],
)
def test_a_decimal_comma_inside_braces_gets_the_decimal_point_hint(
    tmp_path: Path, written: str, number: str, flow: bool
) -> None:
    """``{time: 3,2}``: YAML reads time 3 and a key 2 (or 05: as written, not 5)."""
    [finding] = validate_files([_one_action_time(tmp_path, written, flow)]).diagnostics
    if not flow:  # a block value "3,2" is a string: the schema asks for a number
        assert (finding.code, finding.line, finding.column) == ("wrong-type", 9, 11)
        assert finding.hint == "write the number with a decimal point: 3.2"
        return
    digits = written.split(",")[1]
    column = 13 + len(written) - len(digits)  # the key is the digits after the comma
    assert (finding.code, finding.line, finding.column) == ("unknown-key", 8, column)
    assert finding.hint == (
        f"a decimal comma? Inside {{...}} YAML reads `time: {written}` as "
        f"{written.split(',')[0]} and a key {digits}: write the number with a point ({number})"
    )


def test_a_backslash_in_double_quotes_gets_the_escape_hint(tmp_path: Path) -> None:
    path = tmp_path / "path.yaml"
    path.write_text('version: 1\ntask: {name: "C:\\data\\run"}\n')
    [finding] = validate_files([path]).diagnostics
    assert (finding.code, finding.line) == ("yaml-syntax", 2)
    assert "unknown escape character" in finding.message
    assert finding.hint.startswith("inside double quotes a backslash starts an escape")
    path.write_text("version: 1\ntask: {name: 'C:\\data\\run'}\n")  # single quotes: no escape
    assert all(d.code != "yaml-syntax" for d in validate_files([path]).diagnostics)


@pytest.mark.parametrize("flow", [True, False])
def test_three_digits_after_a_comma_may_separate_thousands(tmp_path: Path, flow: bool) -> None:
    [finding] = validate_files([_one_action_time(tmp_path, "1,000", flow)]).diagnostics
    assert finding.hint.endswith(
        "(1.000), or without the comma if it separates thousands (1000)"
        if flow
        else "1.000, or without the comma if it separates thousands (1000)"
    )


@pytest.mark.parametrize(
    ("name", "problem"),
    [("C:\\Users\\me", "expected hexdecimal number"), ("C:\\data", "unknown escape character")],
)
def test_a_windows_path_in_double_quotes_gets_the_escape_hint(
    tmp_path: Path, name: str, problem: str
) -> None:
    path = tmp_path / "windows.yaml"
    path.write_text(f'version: 1\ntask: {{name: "{name}"}}\n')
    [finding] = validate_files([path]).diagnostics
    assert finding.code == "yaml-syntax" and problem in finding.message
    assert finding.hint.startswith("inside double quotes a backslash starts an escape")


def test_a_number_key_after_a_text_is_no_decimal_comma(tmp_path: Path) -> None:
    path = tmp_path / "key.yaml"
    path.write_text(
        "version: 1\ntask: {name: t, goal: g, 2}\nagents:\n  R: {type: robot}\nactions:\n"
        "  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n  a: {time: 1}\n"
        "task_plans:\n  P: {agent: R, sequence: [a]}\n"
    )
    [finding] = validate_files([path]).diagnostics
    assert finding.code == "unknown-key" and "decimal comma" not in finding.hint


def _two_robots(lanes: dict[str, list[str]], coordination: list[list[str]]) -> dict[str, Any]:
    return {
        "version": 1,
        "task": {"name": "lane-ends-at-a-check"},
        "agents": {"R1": {"type": "robot", "manipulators": ["arm"]},
                   "R2": {"type": "robot", "manipulators": ["arm"]}},
        "actions": {"su": {"kind": "setup", "time": 2.0},
                    "ts": {"kind": "troubleshooting", "time": 10.0}, "a1": {"time": 1.8},
                    "a3": {"time": 2.0}, "b1": {"time": 2.6}, "z": {"time": 0.0},
                    "J": {"time": 1.2, "success": 0.88, "detection": True},
                    "K": {"time": 0.7, "success": 0.9, "detection": True}},
        "task_plans": {"cell": {"agents": ["R1", "R2"], "lanes": lanes,
                                "coordination": coordination}},
    }  # fmt: skip


@pytest.mark.parametrize(
    ("lanes", "coordination", "padded"),
    [
        # R2 ends at the joint check J; R1 goes on with a3 after it.
        ({"R1": ["a1", "J", "a3"], "R2": ["b1", "J"]}, [], {"R2": ["b1", "J", "z"]}),
        # R2 ends at check K, coordinated with a1, after which R1 goes on.
        ({"R1": ["a1", "a3"], "R2": ["b1", "K"]}, [["a1", "K"]], {"R2": ["b1", "K", "z"]}),
    ],
)
def test_a_lane_may_end_at_a_check_another_lane_goes_on_after(
    lanes: dict[str, list[str]], coordination: list[list[str]], padded: dict[str, list[str]]
) -> None:
    """Its outcome decides what the other lane does next, so it is no last action: the
    APR equals that of the same plan with a 0 s action after the check (both semantics)."""
    from collabassess.api import evaluate
    from collabassess.engine.concurrent import EvaluationOptions

    spec = from_dict(_two_robots(lanes, coordination))
    assert not [d for d in spec.warnings if d.code == "detection-last"]
    reference = from_dict(_two_robots({**lanes, **padded}, coordination))
    for semantics in ("thesis", "concurrent"):
        options = EvaluationOptions(semantics=semantics)
        got = evaluate(spec, options=options).plans[0].apr[0]
        want = evaluate(reference, options=options).plans[0].apr[0]
        assert got == pytest.approx(want, rel=1e-12), semantics


def test_a_check_at_the_end_of_a_lane_nothing_follows_is_still_refused() -> None:
    with pytest.raises(SpecInvalid) as caught:
        from_dict(_two_robots({"R1": ["a1", "a3"], "R2": ["b1", "K"]}, []))
    assert [d.code for d in caught.value.diagnostics] == ["detection-last"]


def test_an_effect_on_an_action_a_strategy_removed_names_the_strategies_on(
    tmp_path: Path,
) -> None:
    """Whether 'b' is there depends on the variant: the finding says which one."""
    path = tmp_path / "gone.yaml"
    path.write_text(
        "version: 1\ntask: {name: t}\nagents:\n  R: {type: robot}\nactions:\n"
        "  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n"
        "  a: {time: 1}\n  b: {time: 1}\n  c: {time: 1}\n"
        "task_plans:\n  P: {agent: R, sequence: [a, b], factors: [X, Y]}\n"
        "strategies:\n  X:\n    effects:\n      - {remove: b}\n"
        "  Y:\n    effects:\n      - {insert: c, after: b}\n"
    )
    [finding] = validate_files([path]).diagnostics
    assert finding.code == "effect-target" and finding.line == 19
    assert finding.message == (
        "cannot insert 'c' after 'b': 'b' is not in this task plan's variant "
        "(with strategies X, Y on)"
    )


@pytest.mark.parametrize(
    ("effect", "typo", "meant", "allowed"),
    [
        ("{change: c, failure_scal: 0.5}", "failure_scal", "failure_scale", "change, time,"),
        ("{insert: b, afterr: a}", "afterr", "after", "insert, after, lane"),
    ],
)
def test_a_typo_in_a_strategy_effect_gets_did_you_mean(
    tmp_path: Path, effect: str, typo: str, meant: str, allowed: str
) -> None:
    """The effect's kind (its tag) names the keys it takes, as an action's do."""
    path = tmp_path / "effect.yaml"
    path.write_text(
        "version: 1\ntask: {name: t}\nagents:\n  R: {type: robot}\nactions:\n"
        "  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n  a: {time: 1}\n"
        "  b: {time: 1}\n  c: {time: 1, success: 0.9, detection: true}\n"
        f"strategies:\n  S:\n    effects:\n      - {effect}\n"
        "task_plans:\n  P: {agent: R, sequence: [a, c], factors: [S]}\n"
    )
    [finding] = [d for d in validate_files([path]).diagnostics if d.code == "unknown-key"]
    assert (finding.code, finding.message, finding.line) == (
        "unknown-key",
        f"unknown key {typo!r}",
        14,
    )
    assert finding.hint.startswith(f"did you mean {meant!r}? allowed keys: {allowed}")


def test_a_coordinated_action_no_lane_holds_gets_the_closest_lane_action(tmp_path: Path) -> None:
    path = tmp_path / "coordination.yaml"
    path.write_text(
        "version: 1\ntask: {name: t}\nagents:\n  R: {type: robot}\n  H: {type: human}\n"
        "actions:\n  s: {kind: setup, time: 1}\n  f: {kind: troubleshooting, time: 2}\n"
        "  R_Check: {time: 1, success: 0.9, detection: true}\n"
        "  H_Inspect: {time: 1, success: 0.9, detection: true}\n  H_Stack: {time: 1}\n"
        "task_plans:\n  P:\n    agents: [R, H]\n"
        "    lanes: {R: [R_Check], H: [H_Inspect, H_Stack]}\n"
        "    coordination: [[R_Check, H_Inspct]]\n"
    )
    [finding] = validate_files([path]).diagnostics
    assert (finding.code, finding.line) == ("ref-action", 16)
    assert finding.message == "'H_Inspct' is not in any lane of this plan"
    assert finding.hint == "did you mean 'H_Inspect'? coordinate actions that the lanes contain"


def test_a_percentage_gets_its_fraction_not_an_example_number(tmp_path: Path) -> None:
    """``interest_rate: 0.4%`` got "write a number, e.g. 2.5" (250 % a period); now 0.004."""
    text = (FIXTURES.parent.parent / "specs" / "kitting.yaml").read_text()
    path = tmp_path / "pct.yaml"
    path.write_text(re.sub(r"interest_rate: [0-9.]+", "interest_rate: 0.4%", text))
    (finding,) = validate_files([path]).diagnostics
    assert finding.code == "wrong-type" and finding.path == ("economics", "interest_rate")
    assert finding.hint.startswith("write the fraction, without %: 0.4% is 0.004")
