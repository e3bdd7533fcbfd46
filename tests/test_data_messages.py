"""Every refusal of evaluate --data in full: file, line, column, code, message and hint.

A user meets these on their own data; each one must say where, what and the fix.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from collabassess.data.experiments import Uncertainty, measure_experiments
from collabassess.engine.check import load_spec, load_spec_text
from collabassess.exception import DataError
from tests.conftest import SPECS
from tests.test_data_exact import SERIES_SPEC

HEADER = "experiment,replicate,action,time,success,task_plan"
PIH_HEADER = "experiment,replicate,action,time,success,task_plan,SA,SB,SC"
GOOD = "e1,1,A,1.0,1,P"

CASES = [
    # (spec, header, rows, code, line, column, in the message, in the hint)
    ("series", HEADER, [], "no-rows", 1, None, "header but no rows", "one row per executed action"),
    # A spreadsheet's export: semicolons, decimal commas.
    ("series", HEADER.replace(",", ";"), ["e1;1;A;1,5;1;P"], "csv-syntax", 2, None,
     "the row has 2 fields, the header 1", "the file is separated by semicolons"),
    # Semicolons with decimal points: one header field, so the columns are missing.
    ("series", HEADER.replace(",", ";"), ["e1;1;A;1.5;1;P"], "missing-column", 1, "experiment",
     "the header has no column 'experiment'", "the file is separated by semicolons"),
    ("series", HEADER, ['e1,1,A,"1,5",1,P'], "not-a-number", 2, "time", "'1,5' is not a number",
     "write a point as the decimal separator: 1.5"),
    # Unquoted, the decimal comma splits the number: the pair under 'time' is named.
    ("series", HEADER, ["e1,1,A,1,5,1,P"], "csv-syntax", 2, None,
     "the row has 7 fields, the header 6",
     "a decimal comma? 1,5 is read as two fields: write 1.5, or put the number in quotes"),
    ("series", HEADER, ["e1,1,A,1.5,1,P,extra"], "csv-syntax", 2, None,
     "the row has 7 fields, the header 6", "every row needs as many fields as the header"),
    ("series", HEADER, [GOOD, " ,1,A,1.0,1,P"], "empty-cell", 3, "experiment",
     "the experiment name is empty", "name every row's experiment"),
    ("series", HEADER, [GOOD, "e1,1,Z9,1.0,1,P"], "unknown-action", 3, "action",
     "action 'Z9' is not in the spec", "use the spec's action ids"),
    # A typo of an id the spec has: the closest one is named.
    ("series", HEADER, [GOOD, "e1,1,AA,1.0,1,P"], "unknown-action", 3, "action",
     "action 'AA' is not in the spec", "did you mean 'A'? use the spec's action ids"),
    # A second row of one action in one episode: one attempt more, a mean time moved.
    ("series", HEADER, [GOOD, GOOD], "repeated-row", 3, "action",
     "episode '1' of 'e1' has a second row for 'A' (the first is on line 2)",
     "remove the repeated row, or check the replicate column"),
    ("series", HEADER, [GOOD, "e1,1,A,1.0,yes,P"], "bad-success", 3, "success",
     "success must be 0 or 1, got 'yes'", "write 1 when the action succeeded, 0 when it failed"),
    ("series", HEADER, ["e1,1,A,1.0,1,Z"], "unknown-task-plan", 2, "task_plan",
     "task plan 'Z' is not in the spec", "task plans: P, Q"),
    ("series", "experiment,replicate,action,time,success", ["e1,1,A,1.0,1"], "missing-column", 1,
     None, "the spec has several task plans, so the data needs a task_plan column",
     "add a task_plan column with one of P, Q"),
    ("series", HEADER, [GOOD, "e1,1,C,1.0,1,Q"], "metadata-varies", 3, "task_plan",
     "'task_plan' is 'Q' here but 'P' on line 2 of the same experiment 'e1'",
     "metadata columns must be constant within an experiment"),
    ("series", HEADER, ["e1,1,S,1.0,1,P", "e1,1,T,2.0,1,P"], "no-episodes", 2, "action",
     "experiment 'e1' has only setup and troubleshooting rows: no episode ran",
     "add the rows of its executed manipulation actions"),
    ("series", HEADER, [GOOD, "e1,1,U,1.0,1,P"], "action-not-in-variant", 3, "action",
     "'U' is not part of task plan 'P' in this variant (no factors)",
     "check the experiment's factor columns"),
    # A row lost: troubleshooting with no failed check, an action without one it waits for.
    ("series", HEADER, [GOOD, "e1,1,C,0.5,1,P", "e1,1,B,3,1,P", "e1,1,D,0.25,1,P",
                        "e1,1,T,8,1,P"], "troubleshooting-without-failure", 6, "action",
     "episode '1' of 'e1' has a troubleshooting row but no failed detection action",
     "add the failed check's row (success 0), or check the replicate column"),
    ("series", HEADER, [GOOD, "e1,1,B,3.0,1,P", "e1,2,A,1.0,1,P", "e1,2,C,0.5,1,P"],
     "missing-row", 3, "action",
     "episode '1' of 'e1' runs 'B' but has no row for 'C', which it waits for",
     "add the missing row, or check the replicate column"),
    ("series", HEADER, [GOOD, "e1,1,C,1.0,0,P", "e1,1,B,1.0,1,P"], "after-failure", 4, "action",
     "episode '1' of 'e1' goes on after the failed detection action on line 3",
     "an episode stops at its first failed detection action"),
    ("series", HEADER, ["e1,1,A,1.0,0,P"], "failure-not-detection", 2, "success",
     "'A' is not a detection action, so its failure cannot be observed",
     "write 1, or make it a detection action in the spec"),
    ("series", HEADER, ["e1,1,A,0,1,P", "e1,1,C,0,1,P"], "subplan-zero-time", 2, "time",
     "sub-plan SP1 of experiment 'e1' has a mean time of 0 s",
     "times must be measured in seconds and > 0"),
    ("pih", "experiment,replicate,action,time,success,task_plan,SA,SB",
     ["e1,1,GD,3.0,1,RD-T1,on,off"], "missing-column", 1, "SC",
     "task plan 'RD-T1' has factor 'SC', but the data has no column 'SC'",
     "add it with on/off (or 1/0) per row"),
    ("pih", PIH_HEADER, ["e1,1,GD,3.0,1,RD-T1,on,maybe,off"], "bad-level", 2, "SB",
     "'maybe' is not a factor level", "write 1/0, +/-, true/false, on/off or yes/no"),
    # A bad level on an experiment's first row is that row's error, not "metadata varies"
    # on the next; on a later row too, and a backslash in it is shown as typed.
    ("pih", PIH_HEADER, ["e1,1,GD,3.0,1,RD-T1,on,maybe,off", "e1,1,GD,2.0,1,RD-T1,on,off,off"],
     "bad-level", 2, "SB", "'maybe' is not a factor level", "write 1/0"),
    ("pih", PIH_HEADER, ["e1,1,GD,3.0,1,RD-T1,on,off,off", "e1,1,GD,2.0,1,RD-T1,on,o\\ff,off"],
     "bad-level", 3, "SB", "'o\\ff' is not a factor level", "write 1/0"),
    # A row of another task plan is that, even where the factor columns come first.
    ("pih", "experiment,replicate,action,time,success,SA,SB,SC,task_plan",
     ["e1,1,GD,3.0,1,on,off,off,RD-T1", "e1,1,GD,2.0,1,,off,off,RS-T1"], "metadata-varies", 3,
     "task_plan", "'task_plan' is 'RS-T1' here but 'RD-T1' on line 2 of the same experiment",
     "metadata columns must be constant within an experiment"),
    ("pih", PIH_HEADER, ["e1,1,GD,3.0,1,RD-T1,on,off,off", "e1,1,GD,2.0,1,RD-T1,on,yes,off"],
     "metadata-varies", 3, "SB", "'SB' is 'yes' here but 'off' on line 2 of the same experiment",
     "metadata columns must be constant within an experiment"),
    ("pih", PIH_HEADER, ["e1,1,GD,3.0,1,RD-T1,on,off,off", "e1,1,S_LD_H,1.0,1,RD-T1,on,off,off"],
     "action-not-in-variant", 3, "action",
     "'S_LD_H' is not part of task plan 'RD-T1' in this variant (SA=on, SB=off, SC=off)",
     "check the experiment's factor columns"),
]  # fmt: skip


@pytest.fixture(scope="module")
def specs() -> dict[str, object]:
    return {
        "series": load_spec_text(SERIES_SPEC, "two-checks.yaml"),
        "pih": load_spec(SPECS / "pih.yaml"),
    }


@pytest.mark.parametrize(
    ("spec", "header", "rows", "code", "line", "column", "message", "hint"),
    CASES,
    ids=[f"{c[3]}-{i}" for i, c in enumerate(CASES)],
)
def test_every_refusal_says_where_what_and_the_fix(
    specs: dict[str, object],
    tmp_path: Path,
    spec: str,
    header: str,
    rows: list[str],
    code: str,
    line: int,
    column: str | None,
    message: str,
    hint: str,
) -> None:
    path = tmp_path / "runs.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    with pytest.raises(DataError) as info:
        measure_experiments(specs[spec], path, uncertainty=Uncertainty(draws=100))  # type: ignore[arg-type]
    (d,) = info.value.diagnostics
    assert (d.file, d.line, d.code) == (str(path), line, code)
    assert d.dotted_path == (column or "")
    assert message in d.message
    assert hint in d.hint


@pytest.mark.parametrize(
    ("action", "hint"),
    [("Z9", "use the spec's action ids"), ("AA", "did you mean 'A'? use the spec's action ids")],
)
def test_an_unknown_action_names_a_close_id_only_when_there_is_one(
    specs: dict[str, object], tmp_path: Path, action: str, hint: str
) -> None:
    path = tmp_path / "runs.csv"
    path.write_text(f"{HEADER}\n{GOOD}\ne1,1,{action},1.0,1,P\n")
    with pytest.raises(DataError) as info:
        measure_experiments(specs["series"], path, uncertainty=Uncertainty(draws=100))  # type: ignore[arg-type]
    (d,) = info.value.diagnostics
    assert (d.code, d.hint) == ("unknown-action", hint)


def test_a_level_may_be_spelled_differently_on_the_rows_of_one_experiment(
    specs: dict[str, object], tmp_path: Path
) -> None:
    """``on`` / ``1`` / ``yes`` are one level: the same experiment, the same APR."""
    actions = ["GD", "L_LD_H", "R_LD_P", "L_Pic_H", "R_Pic_P", "L_Pla_H", "Ins_T1"]
    actions += ["L_Res", "R_Res"]
    answers = []
    for spellings in (["on,off,off"], ["on,off,off", "1,0,false", "yes,-,no"]):
        path = tmp_path / f"runs-{len(spellings)}.csv"
        lines = [
            f"e1,{replicate},{action},{1.0 + 0.1 * k},1,RD-T1,{spellings[k % len(spellings)]}"
            for replicate in (1, 2)
            for k, action in enumerate(actions)
        ]
        path.write_text("\n".join([PIH_HEADER, *lines]) + "\n")
        study = measure_experiments(specs["pih"], path, uncertainty=Uncertainty(draws=100))  # type: ignore[arg-type]
        (experiment,) = study.experiments
        answers.append((experiment.variant, experiment.apr))
    assert answers[0] == answers[1]
    assert answers[0][0] == {"SA": True, "SB": False, "SC": False}


def test_a_spec_given_as_the_data_is_named_a_yaml_file(tmp_path: Path) -> None:
    """It got the semicolon hint (its header line was one field with a ';' in a comment)."""
    from tests.conftest import run_cli

    spec = str(SPECS / "kitting.yaml")
    done = run_cli("evaluate", spec, "--data", spec)
    assert done.returncode == 2
    assert "error[not-csv]: this is a YAML file, not a CSV table" in done.stderr
    assert "semicolons" not in done.stderr


def test_a_missing_column_names_the_closest_one(tmp_path: Path) -> None:
    """``anova --block Day`` on a ``day`` column: the case slip is named."""
    from tests.conftest import run_cli

    table = tmp_path / "b.csv"
    table.write_text("day,A,B,y\nd1,-,-,1\nd1,+,-,2\nd2,-,+,3\nd2,+,+,4.5\n")
    done = run_cli("anova", str(table), "--factors", "A,B", "--response", "y", "--block", "Day")
    assert done.returncode == 2
    assert "hint: did you mean 'day'? columns present: day, A, B, y" in done.stderr
