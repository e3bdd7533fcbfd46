"""Acceptance tests: the CLI for every output format, exit codes and file safety."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import FIXTURES, SPECS, run_cli


def test_evaluate_default_is_bundled_peg_in_hole_table() -> None:
    result = run_cli("evaluate")
    assert result.returncode == 0, result.stderr
    assert "peg-in-hole" in result.stdout and "Ranking by APR" in result.stdout


def test_evaluate_json_contract() -> None:
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "--format", "json")
    assert result.returncode == 0, result.stderr
    doc = json.loads(result.stdout)
    assert {"spec", "task", "results"} <= set(doc)
    first = doc["results"][0]
    for key in (
        "task_plan",
        "variant",
        "pattern",
        "systems",
        "subplans",
        "states",
        "stationary",
        "apr",
        "economics",
    ):
        assert key in first
    assert first["variant"] == {"SA": True, "SB": True, "SC": True}
    assert first["pattern"] == "rrc-internal" and first["systems"] == {"NEXTAGE": "multi-arm"}
    assert first["states"] == ["S0", "S1", "S2", "S3", "S4", "S5"]
    assert set(first["subplans"][0]) >= {"id", "actions", "time", "success"}
    assert sum(first["stationary"]) == pytest.approx(1.0)
    pi = first["stationary"]
    sp4 = first["subplans"][3]
    assert first["apr"] == pytest.approx(pi[4] * sp4["success"] / sp4["time"], rel=1e-12)
    assert {"cash_flow_per_second", "present_value"} <= set(first["economics"])
    assert len(doc["results"]) == 24 and doc["ranking"][0]["rank"] == 1


def test_evaluate_csv_columns() -> None:
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "-f", "csv")
    rows = list(csv.reader(io.StringIO(result.stdout)))
    assert rows[0][:5] == ["task_plan", "SA", "SB", "SC", "apr"]
    assert rows[1][:4] == ["RD-T1", "on", "on", "on"]
    assert rows[17][1] == ""  # RS has no SA factor (it is always applied)


def test_evaluate_markdown_and_filters() -> None:
    result = run_cli(
        "evaluate",
        str(SPECS / "pih.yaml"),
        "-f",
        "markdown",
        "--task-plan",
        "RD-T2",
        "--where",
        "SA=on,SC=off",
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("# Assessment of peg-in-hole")
    assert result.stdout.count("### RD-T2[") == 2  # SB on and off
    assert "```mermaid" in result.stdout
    one = run_cli("evaluate", str(SPECS / "pih.yaml"), "-f", "csv", "--variant", "SA=on")
    rows = one.stdout.splitlines()[1:]
    # --variant is one variant per plan: the named factors as given, the others off
    # (RS has SA always applied, so it is not one of its factors).
    assert [r.split(",")[:4] for r in rows] == [
        ["RD-T1", "on", "off", "off"],
        ["RD-T2", "on", "off", "off"],
        ["RS-T1", "", "off", "off"],
        ["RS-T2", "", "off", "off"],
    ]


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--task-plan", "XX"], "--task-plan 'XX' is not a task plan of this spec"),
        (["--variant", "SZ=on"], "--variant 'SZ' is not a factor"),
        (["--variant", "SA=maybe"], "write FACTOR=on or FACTOR=off"),
        (["--where", "SZ=on"], "--where 'SZ' is not a factor"),
        (["--where", "SZ=on", "-f", "csv"], "--where 'SZ' is not a factor"),
        (["--where", "SZ=on", "--sensitivity"], "--where 'SZ' is not a factor"),
    ],
)
def test_evaluate_bad_selection(args: list[str], fragment: str) -> None:
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), *args)
    assert result.returncode == 2
    assert fragment in result.stderr and "Traceback" not in result.stderr


def test_output_file_is_not_overwritten_without_force(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("precious")
    result = run_cli("evaluate", "-f", "json", "-o", str(target))
    assert result.returncode == 2 and "--force" in result.stderr
    assert target.read_text() == "precious"
    result = run_cli("evaluate", "-f", "json", "-o", str(target), "--force")
    assert result.returncode == 0
    assert json.loads(target.read_text())["results"]
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]  # no temp files left


@pytest.mark.parametrize("fmt", ["text", "json", "github"])
def test_validate_formats(fmt: str) -> None:
    good = str(SPECS / "pih.yaml")
    bad = str(FIXTURES / "invalid" / "dangling_action.yaml")
    ok = run_cli("validate", good, "--format", fmt)
    assert ok.returncode == 0
    found = run_cli("validate", good, bad, "--format", fmt)
    assert found.returncode == 1
    if fmt == "json":
        doc = json.loads(found.stdout)
        assert doc["valid"] is False and doc["diagnostics"][0]["code"] == "ref-action"
        assert doc["diagnostics"][0]["line"] == 12
    elif fmt == "github":
        assert found.stdout.startswith(f"::error file={bad},line=12,col=37,")
        assert "\n" not in found.stdout.strip()
    else:
        assert f"{bad}:12:37: task_plans.P.sequence[2]: error[ref-action]" in found.stdout


def test_github_annotation_escaping() -> None:
    from collabassess.diagnostics import Diagnostic
    from collabassess.report.diagnostics import render_github

    line = render_github(
        [Diagnostic("a,b:c.yaml", 3, 4, ("k",), "x", "50% bad\nnext", "h")], ["a,b:c.yaml"]
    )
    assert line == (
        "::error file=a%2Cb%3Ac.yaml,line=3,col=4,title=collabassess x::"
        "k: 50%25 bad%0Anext (hint: h)\n"
    )


def test_validate_unusable_beats_findings() -> None:
    result = run_cli(
        "validate",
        str(FIXTURES / "invalid" / "empty.yaml"),
        str(FIXTURES / "invalid" / "dangling_action.yaml"),
    )
    assert result.returncode == 2


def test_schema_command_and_version() -> None:
    schema = json.loads(run_cli("schema").stdout)
    assert schema["title"] == "collabassess spec v1"
    assert "actions" in schema["properties"]
    assert run_cli("--version").stdout.startswith("collabassess ")


def test_light_imports_for_help_and_validate() -> None:
    code = (
        "import sys, runpy\n"
        "from collabassess.cli.app import app\n"
        "for argv in (['--help'], ['validate', sys.argv[1]]):\n"
        "    try:\n"
        "        app(argv, standalone_mode=False)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "heavy = ['scipy.stats', 'pandas', 'statsmodels', 'sklearn', 'matplotlib']\n"
        "print('HEAVY=' + ','.join(m for m in heavy if m in sys.modules))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(SPECS / "pih.yaml")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "HEAVY="


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["simulate", "pih", "--replicates", "1"], "--replicates 1 must be at least 2"),
        (["simulate", "pih", "--jobs", "0"], "--jobs 0 must be at least 1"),
        (["simulate", "masking", "--episodes", "0"], "--episodes must be >= 1"),
        (
            ["ttest", "no-such.csv", "--response", "t", "--group", "g", "--a", "x", "--b", "y"],
            "does not exist",
        ),
        (["anova", "no-such.csv", "--factors", "A"], "does not exist"),
    ],
)
def test_bad_options_are_refused_with_the_fix(
    tmp_path: Path, args: list[str], fragment: str
) -> None:
    result = run_cli(
        *args,
        "--out" if args[0] == "simulate" else "--alpha",
        str(tmp_path / "o") if args[0] == "simulate" else "0.05",
        cwd=tmp_path,
    )
    assert result.returncode == 2, result.stderr
    assert fragment in result.stderr and "Traceback" not in result.stderr


def test_text_tables_show_labels_as_written_and_titles_unwrapped() -> None:
    """rich reads "[none]" as markup and drops it, and wraps a table's title to the
    table's width: the text output keeps kitting[none] in titles and cells, and a
    variant's title on one line."""
    result = run_cli("evaluate", str(SPECS / "kitting.yaml"), "--horizon", "1h")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "kitting[none] — hrc-direct; R1: single-arm, R2: single-arm, OP: human" in lines
    assert any(line.startswith("│ kitting[none] │") for line in lines)
    narrow = run_cli("evaluate", str(SPECS / "hrc-indirect.yaml"))
    assert "P1 — hrc-indirect; R1: single-arm, H1: human" in narrow.stdout.splitlines()
