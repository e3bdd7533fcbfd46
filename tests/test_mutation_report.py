"""The mutation report: its scores by hand, and the argued equivalents are well formed."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from tests import mutation
from tests.mutation import Mutant, render


def _mutant(module: str, status: str, removed: str = "a < b", added: str = "a <= b") -> Mutant:
    diff = f"--- {module}\n+++ {module}\n@@ -1 +1 @@\n-    {removed}\n+    {added}"
    return Mutant(f"pkg.mod.x_f__mutmut_{id(status)}", module, "f", status, removed, added, diff)


def test_scores_count_argued_equivalents_out(monkeypatch: pytest.MonkeyPatch) -> None:
    """m.py: 8 killed, 1 timeout, 1 argued survivor -> 9/9 = 100 %, raw 9/10 = 90 %;
    n.py: 3 killed, 1 survivor, 1 not checked -> 3/4 = 75 %."""
    argued = [{"module": "m.py", "function": "f", "removed": "x = 1", "added": "x = 2", "why": "w"}]
    monkeypatch.setattr(mutation, "_arguments", lambda: argued)
    mutants = [_mutant("m.py", "killed") for _ in range(8)]
    mutants += [_mutant("m.py", "timeout"), _mutant("m.py", "survived", "x = 1", "x = 2")]
    mutants += [_mutant("n.py", "killed") for _ in range(3)]
    mutants += [_mutant("n.py", "survived"), _mutant("n.py", "not checked")]
    text = render(mutants)
    assert "| `m.py` | 10 | 9 | 1 | 1 | 0 | 90.0 % | 100.0 % |" in text
    assert "| `n.py` | 5 | 3 | 1 | 0 | 1 | 75.0 % | 75.0 % (below 90 %) |" in text
    assert "| **all** | 15 | 12 | 2 | 1 | 1 | 85.7 % | 92.3 % |" in text
    assert "The run was not finished: 1 mutants were not checked." in text
    assert "### `f` " in text and "equivalent: w" in text and "survived, not argued" in text


def test_an_explained_survivor_still_counts_as_a_survivor(monkeypatch: pytest.MonkeyPatch) -> None:
    """``equivalent = false``: the explanation is shown, the score is 1/2 = 50 %."""
    explained = [
        {"module": "m.py", "function": "f", "removed": "x = 1", "added": "x = 2",
         "why": "moves the last bit", "equivalent": False},
    ]  # fmt: skip
    monkeypatch.setattr(mutation, "_arguments", lambda: explained)
    mutants = [_mutant("m.py", "killed"), _mutant("m.py", "survived", "x = 1", "x = 2")]
    text = render(mutants)
    assert "| `m.py` | 2 | 1 | 1 | 0 | 0 | 50.0 % | 50.0 % (below 90 %) |" in text
    assert "### `f` (" in text and "): survived, not equivalent: moves the last bit" in text


def test_every_argued_equivalent_names_a_mutated_module_and_says_why() -> None:
    config = tomllib.loads((mutation.ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    document = tomllib.loads(mutation.EQUIVALENT.read_text())
    for pattern in document.get("pattern", []):
        assert set(pattern) == {"module", "functions", "removed_pattern", "added_pattern", "why"}
        assert pattern["module"] in config["only_mutate"] and pattern["functions"]
        assert len(pattern["why"]) > 20
    entries = document["mutant"]
    assert entries
    keys = set()
    for entry in entries:
        assert set(entry) - {"equivalent"} == {"module", "function", "removed", "added", "why"}
        assert isinstance(entry.get("equivalent", True), bool)
        assert entry["module"] in config["only_mutate"]
        assert entry["removed"] != entry["added"] and len(entry["why"]) > 20
        keys.add((entry["module"], entry["function"], entry["removed"], entry["added"]))
    assert len(keys) == len(entries)  # no entry twice


def test_a_pattern_argues_only_for_its_functions(monkeypatch: pytest.MonkeyPatch) -> None:
    pattern = {
        "module": "m.py",
        "functions": ["f"],
        "removed_pattern": r"x = np\.asarray\(x, dtype=float\)",
        "added_pattern": r"x = np\.asarray\(x, (dtype=None)?\)",
        "why": "float arithmetic follows",
    }
    monkeypatch.setattr(mutation, "_arguments", lambda: [pattern])
    removed = "x = np.asarray(x, dtype=float)"
    inside = _mutant("m.py", "survived", removed, "x = np.asarray(x, )")
    outside = Mutant("n", "m.py", "g", "survived", removed, "x = np.asarray(x, )", "")
    assert mutation._argument_for(inside, [pattern]) == "float arithmetic follows"
    assert mutation._argument_for(outside, [pattern]) is None


def test_the_report_was_made_from_the_current_code() -> None:
    """Every mutated module's code (AST without docstrings) hashes as when the report was made."""
    reported = mutation.reported_hashes(mutation.REPORT.read_text())
    modules = mutation._modules()
    assert set(reported) == set(modules), (
        "mutation/REPORT.md lists no code hash for some mutated module: "
        "rerun `python -m tests.mutation`"
    )
    stale = [m for m in modules if mutation.code_hash(mutation.ROOT / m) != reported[m]]
    assert not stale, (
        f"{', '.join(stale)} changed since mutation/REPORT.md was written: "
        "rerun `python -m tests.mutation` and review the survivors"
    )


def test_the_code_hash_ignores_docstrings_and_comments_but_not_code(tmp_path: Path) -> None:
    base = tmp_path / "a.py"
    base.write_text('"""Module."""\n\ndef f(x):\n    """Doc."""\n    return x + 1\n')
    reworded = tmp_path / "b.py"
    reworded.write_text('"""Other words."""\n\n\ndef f(x):  # a comment\n    return x + 1\n')
    changed = tmp_path / "c.py"
    changed.write_text('"""Module."""\n\ndef f(x):\n    """Doc."""\n    return x + 2\n')
    assert mutation.code_hash(base) == mutation.code_hash(reworded)
    assert mutation.code_hash(base) != mutation.code_hash(changed)


def test_reported_hashes_are_read_back_from_a_rendered_report() -> None:
    module = "collabassess/kinematics/fcam.py"
    text = render([_mutant(module, "killed")])
    assert mutation.reported_hashes(text) == {module: mutation.code_hash(mutation.ROOT / module)}


def _all_row(report: str) -> list[str]:
    (row,) = [line for line in report.splitlines() if line.startswith("| **all** |")]
    return [cell.strip() for cell in row.strip("|").split("|")][1:]


def test_the_verification_doc_states_the_reported_score() -> None:
    """docs/verification.md quotes the report's totals, not an older run's."""
    mutants, killed, survived, argued, unchecked, _, score = _all_row(mutation.REPORT.read_text())
    doc = " ".join((mutation.ROOT / "docs" / "verification.md").read_text().split())
    assert (
        f"{mutants} mutants, {killed} killed by the quick tests, {survived} survivors, "
        f"{argued} of them argued equivalent"
    ) in doc
    if unchecked == "0":
        assert f"score of {score}" in doc
    else:
        assert f"{unchecked} mutants were not checked" in doc
    if score == "-":
        assert "states no score" in doc


def test_a_module_the_run_has_not_reached_has_no_score() -> None:
    text = render([_mutant("m.py", "not checked"), _mutant("m.py", "not checked")])
    assert "| `m.py` | 2 | 0 | 0 | 0 | 2 | - | - |" in text
    assert "| **all** | 2 | 0 | 0 | 0 | 2 | - | - |" in text
    assert "The run was not finished: 2 mutants were not checked." in text


def _survivors_listed(report: str) -> dict[str, set[str]]:
    """module -> mutmut names of the survivors the report prints (``### `f` (N): ...``)."""
    sections = re.split(r"^## Survivors in `([^`]+)`$", report, flags=re.MULTILINE)
    listed: dict[str, set[str]] = {}
    for module, body in zip(sections[1::2], sections[2::2], strict=True):
        names = set()
        for function, number in re.findall(r"^### `([^`]+)` \((\d+)\):", body, re.MULTILINE):
            local = "xǁ" + function.replace(".", "ǁ") if "." in function else "x_" + function
            names.add(f"{local}__mutmut_{number}")
        listed[module] = names
    return listed


def test_the_stored_verdicts_are_the_reports() -> None:
    """mutation/results.json, from which a run goes on, counts as the report's table says,
    names the survivors it prints, and was made from the same code."""
    report = mutation.REPORT.read_text()
    stored = mutation.stored_results()
    hashes = mutation.reported_hashes(report)
    document = json.loads(mutation.RESULTS.read_text())
    pinned = tomllib.loads((mutation.ROOT / "pyproject.toml").read_text())["project"]
    assert f"mutmut=={document['mutmut']}" in pinned["optional-dependencies"]["mutation"]
    assert document["config"] == mutation.config_hash(), "[tool.mutmut] changed: rerun it"
    listed = _survivors_listed(report)
    assert set(stored) == set(mutation._modules())
    for module, record in stored.items():
        assert record["code_hash"] == hashes[module], f"{module}: rerun `python -m tests.mutation`"
        statuses = record["status"]
        killed = sum(s in mutation.KILLED for s in statuses.values())
        missed = {name for name, s in statuses.items() if s in mutation.MISSED}
        assert f"| `{module}` | {len(statuses)} | {killed} | {len(missed)} |" in report
        assert missed == listed.get(module, set())
        functions = {name.split("__mutmut_")[0] for name in statuses}
        assert functions <= set(record["function_hashes"])


def test_stored_verdicts_seed_a_fresh_mutants_folder(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """save_results then restore_results gives mutmut back the same verdicts and hashes;
    a .meta already there (a run in progress) is left alone."""
    module = "collabassess/kinematics/fcam.py"
    codes = {
        "collabassess.kinematics.fcam.x_f__mutmut_1": 1,
        "collabassess.kinematics.fcam.x_f__mutmut_2": 0,
        "collabassess.kinematics.fcam.xǁCǁm__mutmut_1": None,
    }
    hashes = {"x_f": "0123456789ab", "xǁCǁm": "ba9876543210"}
    mutants = tmp_path / "mutants"
    monkeypatch.setattr(mutation, "MUTANTS", mutants)
    monkeypatch.setattr(mutation, "RESULTS", tmp_path / "results.json")
    statuses = {1: "killed", 3: "killed", 0: "survived", None: "not checked"}
    monkeypatch.setattr(mutation, "_status_by_exit_code", lambda: statuses)
    meta = mutants / f"{module}.meta"
    meta.parent.mkdir(parents=True)
    meta.write_text(json.dumps(mutation._seed_meta(codes, hashes)))
    mutation.save_results([module])
    record = mutation.stored_results()[module]
    assert record["status"] == {"x_f__mutmut_1": "killed", "x_f__mutmut_2": "survived",
                                "xǁCǁm__mutmut_1": "not checked"}  # fmt: skip
    assert mutation.restore_results() == 0  # the .meta is there: kept as it is
    meta.unlink()
    assert mutation.restore_results() == 2
    seeded = json.loads(meta.read_text())
    assert seeded["exit_code_by_key"] == codes and seeded["hash_by_function_name"] == hashes


def test_the_survivors_to_re_test_are_the_stored_ones(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    module = "collabassess/kinematics/fcam.py"
    record = {"code_hash": "0", "function_hashes": {}, "status": {
        "x_f__mutmut_1": "killed", "x_f__mutmut_2": "survived", "x_f__mutmut_3": "no tests",
        "x_f__mutmut_4": "not checked", "x_f__mutmut_5": "timeout"}}  # fmt: skip
    results = tmp_path / "results.json"
    results.write_text(json.dumps({"mutmut": "3.10.0", "modules": {module: record}}))
    monkeypatch.setattr(mutation, "RESULTS", results)
    prefix = "collabassess.kinematics.fcam."
    assert mutation.stored_survivors() == [prefix + "x_f__mutmut_2", prefix + "x_f__mutmut_3"]


def test_stored_verdicts_are_not_reused_under_another_configuration(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    results = tmp_path / "results.json"
    monkeypatch.setattr(mutation, "RESULTS", results)
    monkeypatch.setattr(mutation, "_mutmut_version", lambda: "3.10.0")
    assert mutation.seeding_problem() == "results.json is missing"
    document = {"mutmut": "3.10.0", "config": mutation.config_hash(), "tests": "x", "modules": {}}
    results.write_text(json.dumps(document))
    assert mutation.seeding_problem() is None and mutation.tests_changed()
    results.write_text(json.dumps({**document, "config": "0" * 16}))
    assert "[tool.mutmut]" in (mutation.seeding_problem() or "")
    results.write_text(json.dumps({**document, "mutmut": "3.9.0"}))
    assert "mutmut 3.9.0" in (mutation.seeding_problem() or "")
