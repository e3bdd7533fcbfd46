"""Mutation testing: run mutmut on the core modules and write ``mutation/REPORT.md``.

mutmut (configured in ``pyproject.toml`` under ``[tool.mutmut]``) copies the
package into ``mutants/``, changes one thing at a time (an operator, a number, a
comparison, an argument, a name) and runs only the quick tests that reach the
changed function.  A mutant the tests do not notice *survives*.  This script
runs it and turns its results into a report: the score of each module and every
survivor with its diff, and, where a survivor has been argued to be equivalent
(it cannot change any result), the argument, read from
``mutation/equivalent.toml`` (an entry with ``equivalent = false`` instead
explains a survivor that does change a result, in its last bits or at one
boundary value no test can reach; it still counts as a survivor): either for
one mutant (module, function, the changed lines) or, as ``[[pattern]]``, for
one kind of change in the listed functions (regular expressions over the
changed lines).

    .venv/bin/python -m tests.mutation            # run mutmut (hours on 2 cores), report
    .venv/bin/python -m tests.mutation --report   # only rewrite the report from mutants/
    .venv/bin/python -m tests.mutation --survivors  # after new tests: re-test the survivors

Every mutant's verdict is kept in ``mutation/results.json`` (committed), with
mutmut's hash of each function, so a run can stop and go on later on another
machine: a run first writes the stored verdicts into a fresh ``mutants/`` as
mutmut's own ``.meta`` files, and mutmut then keeps the verdict of every
mutant whose function is unchanged and checks only the rest.

The score of a module is killed / (checked mutants - argued equivalents).
Timeouts count as killed (the mutant made the tests hang, which they notice);
a mutant in code that no quick test reaches counts as a survivor.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import re
import subprocess
import sys
import tomllib
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "mutation" / "REPORT.md"
EQUIVALENT = ROOT / "mutation" / "equivalent.toml"
RESULTS = ROOT / "mutation" / "results.json"
MUTANTS = ROOT / "mutants"
TARGET = 0.90
KILLED = {"killed", "timeout", "caught by type check", "segfault"}
#: What the tests let through: a survivor, or code no quick test reaches at all.
MISSED = {"survived", "no tests", "suspicious"}


@dataclass(frozen=True)
class Mutant:
    """One mutant: its mutmut name, the module, the function and the changed lines."""

    name: str
    module: str
    function: str
    status: str
    removed: str
    added: str
    diff: str


def _modules() -> list[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    return list(config["only_mutate"])


def code_hash(path: Path) -> str:
    """A hash of a module's code: its AST with every docstring removed.

    Docstrings, comments and layout do not change it (the mutants are made
    from the code), so a docstring-only edit leaves the report current.
    """
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()[:16]


HASH_HEADING = "## Code hashes of the mutated modules"
_HASH_LINE = re.compile(r"^- `(?P<module>[^`]+)`: `(?P<hash>[0-9a-f]{16})`$")


def reported_hashes(text: str) -> dict[str, str]:
    """The module -> code hash list of a report (empty if it has none)."""
    if HASH_HEADING not in text:
        return {}
    section = text.split(HASH_HEADING, 1)[1].split("\n## ", 1)[0]
    found = (_HASH_LINE.match(line.strip()) for line in section.splitlines())
    return {m["module"]: m["hash"] for m in found if m}


def _hash_lines(modules: list[str]) -> list[str]:
    return [
        HASH_HEADING,
        "",
        "This report was made from the code with these hashes (`tests.mutation.code_hash`:",
        "the AST without docstrings); a test fails when a module's code has changed since.",
        "",
        *[
            f"- `{module}`: `{code_hash(ROOT / module)}`"
            for module in modules
            if (ROOT / module).exists()
        ],
        "",
    ]


def _function_of(name: str) -> str:
    """``pkg.mod.x_name__mutmut_3`` -> ``name`` (``xǁClassǁmethod`` -> ``Class.method``)."""
    local = name.rsplit(".", 1)[-1].split("__mutmut_")[0]
    local = local.removeprefix("x_").removeprefix("xǁ")
    return local.replace("ǁ", ".")


def _changed(diff: str) -> tuple[str, str]:
    lines = diff.splitlines()
    removed = [x[1:].strip() for x in lines if x.startswith("-") and not x.startswith("---")]
    added = [x[1:].strip() for x in lines if x.startswith("+") and not x.startswith("+++")]
    return "\n".join(removed), "\n".join(added)


def _meta_path(module: str) -> Path:
    return MUTANTS / f"{module}.meta"


def _prefix(module: str) -> str:
    """``collabassess/plan/reduce.py`` -> ``collabassess.plan.reduce.`` (mutmut's names)."""
    return module.removesuffix(".py").replace("/", ".") + "."


def _status_by_exit_code() -> dict[int | None, str]:
    from mutmut.stats import status_by_exit_code

    return status_by_exit_code


def save_results(modules: list[str]) -> None:
    """Write every mutant's status, and mutmut's function hashes, to ``RESULTS``."""
    status_by_exit_code = _status_by_exit_code()
    stored: dict[str, Any] = {}
    for module in modules:
        meta = json.loads(_meta_path(module).read_text())
        prefix = _prefix(module)
        stored[module] = {
            "code_hash": code_hash(ROOT / module),
            "function_hashes": dict(sorted(meta["hash_by_function_name"].items())),
            "status": {
                name.removeprefix(prefix): status_by_exit_code[code]
                for name, code in sorted(meta["exit_code_by_key"].items())
            },
        }
    document = {
        "mutmut": _mutmut_version(),
        "config": config_hash(),
        "tests": tests_hash(),
        "modules": stored,
    }
    RESULTS.write_text(json.dumps(document, indent=1, ensure_ascii=False) + "\n")


def config_hash() -> str:
    """A hash of ``[tool.mutmut]``: which modules, which mutations, which tests judge.

    Another configuration numbers and judges the mutants otherwise, so stored
    verdicts made under it must not be reused.
    """
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]


def tests_hash() -> str:
    """A hash of every test file, to tell whether tests changed since a run."""
    digest = hashlib.sha256()
    for path in sorted((ROOT / "tests").rglob("*.py")):
        digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def seeding_problem() -> str | None:
    """Why the stored verdicts must not seed a run here (None: they may)."""
    if not RESULTS.exists():
        return f"{RESULTS.name} is missing"
    document = json.loads(RESULTS.read_text())
    if document.get("mutmut") != _mutmut_version():
        return f"they were made by mutmut {document.get('mutmut')}, not {_mutmut_version()}"
    if document.get("config") != config_hash():
        return "[tool.mutmut] in pyproject.toml changed since (mutants are numbered anew)"
    return None


def tests_changed() -> bool:
    """Whether a test file changed since the stored verdicts were made."""
    return bool(RESULTS.exists() and json.loads(RESULTS.read_text()).get("tests") != tests_hash())


def _mutmut_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mutmut")
    except PackageNotFoundError:
        return "unknown"


def stored_results() -> dict[str, Any]:
    """The module -> {code_hash, function_hashes, status} record of ``RESULTS``."""
    if not RESULTS.exists():
        return {}
    modules: dict[str, Any] = json.loads(RESULTS.read_text())["modules"]
    return modules


def stored_survivors() -> list[str]:
    """The mutmut names of every mutant stored as a survivor (or as reached by no test)."""
    return [
        _prefix(module) + name
        for module, record in stored_results().items()
        for name, status in record["status"].items()
        if status in MISSED
    ]


def restore_results() -> int:
    """Seed a fresh ``mutants/`` with the stored verdicts; the number of mutants seeded.

    A module whose ``.meta`` already exists keeps it (a run in progress here is
    newer).  mutmut, generating the mutants, keeps a seeded verdict only where
    the function's hash is still the stored one.
    """
    code_of: dict[str, int | None] = {}
    for code, status in _status_by_exit_code().items():
        code_of.setdefault(status, code)
    seeded = 0
    for module, record in stored_results().items():
        meta = _meta_path(module)
        if module not in _modules() or meta.exists():
            continue
        codes = {_prefix(module) + name: code_of[s] for name, s in record["status"].items()}
        meta.parent.mkdir(parents=True, exist_ok=True)
        meta.write_text(json.dumps(_seed_meta(codes, record["function_hashes"])))
        seeded += sum(code is not None for code in codes.values())
    return seeded


def _seed_meta(codes: dict[str, int | None], hashes: dict[str, str]) -> dict[str, Any]:
    """A ``.meta`` file in mutmut 3.10's layout with only verdicts and function hashes."""
    return {
        "exit_code_by_key": codes,
        "hash_by_function_name": hashes,
        "type_check_error_by_key": {},
        "durations_by_key": {},
        "estimated_durations_by_key": {},
        "source_span_by_key": {},
        "removed_span_by_key": {},
    }


def collect() -> list[Mutant]:
    """Every mutant of the configured modules with its status (needs a finished run)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    from mutmut.stats import status_by_exit_code

    out = []
    for module in _modules():
        meta = _meta_path(module)
        if not meta.exists():
            raise SystemExit(f"{meta} is missing: run `python -m tests.mutation` first")
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        for name, code in codes.items():
            status = status_by_exit_code[code]
            diff = get_diff_for_mutant(name, path=module) if status in MISSED else ""
            removed, added = _changed(diff)
            out.append(Mutant(name, module, _function_of(name), status, removed, added, diff))
    return out


def _arguments() -> list[dict[str, Any]]:
    if not EQUIVALENT.exists():
        return []
    document = tomllib.loads(EQUIVALENT.read_text())
    return [*document.get("mutant", []), *document.get("pattern", [])]


def _matches(entry: dict[str, Any], mutant: Mutant) -> bool:
    """An exact entry names one function and its changed lines; a pattern entry lists
    the functions it is claimed for and regular expressions for the changed lines."""
    if entry["module"] != mutant.module:
        return False
    if "removed_pattern" in entry:
        return (
            mutant.function in entry["functions"]
            and re.fullmatch(entry["removed_pattern"], mutant.removed) is not None
            and re.fullmatch(entry["added_pattern"], mutant.added) is not None
        )
    return bool(
        entry["function"] == mutant.function
        and entry["removed"].strip() == mutant.removed
        and entry["added"].strip() == mutant.added
    )


def _entry_for(mutant: Mutant, arguments: list[dict[str, Any]]) -> dict[str, Any] | None:
    return next((entry for entry in arguments if _matches(entry, mutant)), None)


def _argument_for(mutant: Mutant, arguments: list[dict[str, Any]]) -> str | None:
    """Why the mutant is equivalent, if it is argued to be (``equivalent = false``
    entries explain a survivor that does change a result, and count as survivors)."""
    entry = _entry_for(mutant, arguments)
    return str(entry["why"]) if entry is not None and entry.get("equivalent", True) else None


def _verdict(mutant: Mutant, arguments: list[dict[str, Any]]) -> str:
    entry = _entry_for(mutant, arguments)
    if entry is None:
        return f"{mutant.status}, not argued"
    if entry.get("equivalent", True):
        return f"equivalent: {entry['why']}"
    return f"{mutant.status}, not equivalent: {entry['why']}"


def _percent(part: int, whole: int) -> str:
    return f"{100 * part / whole:.1f} %" if whole else "-"


def render(mutants: list[Mutant]) -> str:
    """The Markdown report: a score table, then each survivor with its diff."""
    arguments = _arguments()
    by_module: dict[str, list[Mutant]] = defaultdict(list)
    for m in mutants:
        by_module[m.module].append(m)
    lines = [
        "# Mutation testing report",
        "",
        "Written by `python -m tests.mutation` (mutmut, quick unit tests only; see",
        "docs/verification.md).  Score = killed / (checked mutants - argued equivalents);",
        "a mutant in code no quick test reaches counts as a survivor.",
        "",
        "| module | mutants | killed | survived | argued equivalent | not checked "
        "| killed / checked | score |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    total: Counter[str] = Counter()
    for module, group in by_module.items():
        killed = sum(m.status in KILLED for m in group)
        survivors = [m for m in group if m.status in MISSED]
        unchecked = len(group) - killed - len(survivors)
        argued = sum(_argument_for(m, arguments) is not None for m in survivors)
        denominator = killed + len(survivors) - argued
        score = killed / denominator if denominator else None
        total.update(
            mutants=len(group),
            killed=killed,
            survived=len(survivors),
            argued=argued,
            unchecked=unchecked,
        )
        # No checked mutant, no score: a module the run has not reached claims nothing.
        shown = "-" if score is None else f"{100 * score:.1f} %"
        mark = "" if score is None or score >= TARGET else " (below 90 %)"
        raw = _percent(killed, killed + len(survivors))
        lines.append(
            f"| `{module}` | {len(group)} | {killed} | {len(survivors)} | {argued} "
            f"| {unchecked} | {raw} | {shown}{mark} |"
        )
    denominator = total["killed"] + total["survived"] - total["argued"]
    overall = f"{100 * total['killed'] / denominator:.1f} %" if denominator else "-"
    lines += [
        f"| **all** | {total['mutants']} | {total['killed']} | {total['survived']} | "
        f"{total['argued']} | {total['unchecked']} | "
        f"{_percent(total['killed'], total['killed'] + total['survived'])} | "
        f"{overall} |",
        "",
    ]
    if total["unchecked"]:
        lines += [
            f"**The run was not finished: {total['unchecked']} mutants were not checked.**",
            "",
        ]
    lines += _hash_lines(list(by_module))
    for module, group in by_module.items():
        survivors = [m for m in group if m.status in MISSED]
        if not survivors:
            continue
        lines += [f"## Survivors in `{module}`", ""]
        for m in survivors:
            verdict = _verdict(m, arguments)
            lines += [f"### `{m.function}` ({m.name.rsplit('__mutmut_', 1)[-1]}): {verdict}", ""]
            lines += ["```diff", m.diff.strip(), "```", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report", action="store_true", help="only rewrite the report")
    parser.add_argument("--jobs", type=int, default=2, help="mutants checked at once")
    parser.add_argument(
        "--survivors",
        action="store_true",
        help="re-test only the stored survivors (after tests were added)",
    )
    args = parser.parse_args(argv)
    if not args.report:
        problem = seeding_problem()
        if problem is not None:
            print(f"not restoring the stored verdicts: {problem}")
        else:
            print(f"restored {restore_results()} stored verdicts into {MUTANTS.name}/")
        if problem is None and tests_changed():
            print(
                "tests changed since the stored verdicts: --survivors re-tests the survivors; "
                "a test deleted or weakened needs a full run without mutation/results.json"
            )
        mutmut = Path(sys.executable).with_name("mutmut")
        names = stored_survivors() if args.survivors else []
        done = subprocess.run(
            [str(mutmut), "run", "--max-children", str(args.jobs), *names], cwd=ROOT, check=False
        )
        if done.returncode != 0:
            return done.returncode
    REPORT.parent.mkdir(exist_ok=True)
    REPORT.write_text(render(collect()))
    save_results(_modules())
    print(f"wrote {REPORT.relative_to(ROOT)} and {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
