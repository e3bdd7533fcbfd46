"""Golden outputs: every command on the bundled specs and seeded simulations, hashed.

The hashes in ``golden_outputs.json`` pin the exact bytes of each output, so a
refactoring that changes any of them is caught.  When a change of output is
intended, regenerate the file and say so in the commit message::

    .venv/bin/python -m tests.golden --update          # rewrite golden_outputs.json
    .venv/bin/python -m tests.golden --dump DIR        # write the outputs themselves (to diff)
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden_outputs.json"

SPEC_NAMES = (
    "pih",
    "non-collaboration",
    "rrc-internal",
    "rrc-external",
    "hrc-direct",
    "hrc-indirect",
    "masking",
)

#: (name, arguments); outputs written into the working folder are hashed as name/file.
COMMANDS: list[tuple[str, list[str]]] = [
    ("validate-text", ["validate", *(f"specs/{s}.yaml" for s in SPEC_NAMES)]),
    ("validate-json", ["validate", "-f", "json", *(f"specs/{s}.yaml" for s in SPEC_NAMES)]),
    ("schema", ["schema"]),
    *[
        (f"evaluate-{s}-{f}", ["evaluate", f"specs/{s}.yaml", "-f", f])
        for s in SPEC_NAMES
        for f in ("table", "json", "csv", "markdown")
    ],
    (
        "evaluate-filter",
        ["evaluate", "specs/pih.yaml", "-f", "csv", "--task-plan", "RD-T2", "--variant", "SA=on"],
    ),
    ("evaluate-kitting-npv", ["evaluate", "specs/kitting.yaml", "--rank-by", "npv"]),
    (
        "evaluate-kitting-json",
        ["evaluate", "specs/kitting.yaml", "-f", "json", "--rank-by", "payback"],
    ),
    ("whatif-strategy", ["whatif", "specs/kitting.yaml", "--strategy", "CAM2"]),
    (
        "whatif-action-json",
        ["whatif", "specs/kitting.yaml", "--action", "Inspect", "--time", "3", "-f", "json"],
    ),
    ("export-prism", ["export", "specs/pih.yaml", "--to", "prism", "-t", "RD-T1"]),
    ("export-dot", ["export", "specs/rrc-internal.yaml", "--to", "dot"]),
    (
        "export-mermaid-chain",
        [
            "export",
            "specs/pih.yaml",
            "--to",
            "mermaid",
            "-t",
            "RS-T2",
            "--graph",
            "chain",
            "--variant",
            "SB=on",
        ],
    ),
    (
        "whatif-text",
        ["whatif", "specs/pih.yaml", "-t", "RD-T1", "--subplan", "SP3", "--success", "1"],
    ),
    (
        "whatif-json",
        [
            "whatif",
            "specs/pih.yaml",
            "-t",
            "RD-T1",
            "--subplan",
            "SP3",
            "--success",
            "1",
            "-f",
            "json",
        ],
    ),
    (
        "simulate-pih",
        [
            "simulate",
            "pih",
            "--replicates",
            "8",
            "--seed",
            "7",
            "--no-plots",
            "--out",
            "pih-out",
            "-q",
        ],
    ),
    ("simulate-masking", ["simulate", "masking", "--no-plots", "--out", "masking-out", "-q"]),
    *[
        (f"data-{f}", ["evaluate", "specs/pih.yaml", "--data", "pih-out/runs.csv", "-f", f])
        for f in ("table", "json", "markdown")
    ],
    (
        "data-csv",
        [
            "evaluate",
            "specs/pih.yaml",
            "--data",
            "pih-out/runs.csv",
            "-f",
            "csv",
            "-o",
            "results.csv",
            "--subplan-times",
            "sp.csv",
        ],
    ),
    (
        "ttest",
        [
            "ttest",
            "sp.csv",
            "--response",
            "time",
            "--group",
            "experiment",
            "--a",
            "#12",
            "--b",
            "#16",
            "--where",
            "subplan=SP3",
        ],
    ),
    (
        "ttest-json",
        [
            "ttest",
            "sp.csv",
            "--response",
            "time",
            "--group",
            "experiment",
            "--a",
            "#12",
            "--b",
            "#16",
            "--where",
            "subplan=SP4",
            "-f",
            "json",
            "--welch",
        ],
    ),
    (
        "anova",
        [
            "anova",
            "results.csv",
            "--factors",
            "SA,SB,SC",
            "--by",
            "task_plan",
            "--where",
            "configuration=RD",
        ],
    ),
    (
        "anova-json",
        [
            "anova",
            "results.csv",
            "--factors",
            "SA,SB,SC",
            "--by",
            "task_plan",
            "--where",
            "configuration=RD",
            "-f",
            "json",
        ],
    ),
    (
        "compare",
        [
            "compare",
            "results.csv",
            "--by",
            "configuration",
            "--reference",
            "RS",
            "--cost-ratio",
            "1.5",
        ],
    ),
    ("compare-json", ["compare", "results.csv", "--by", "configuration", "-f", "json"]),
    (
        "report-nominal",
        ["report", "specs/rrc-external.yaml", "--out", "report-nominal", "--no-plots", "-q"],
    ),
    (
        "report-data",
        [
            "report",
            "specs/pih.yaml",
            "--data",
            "pih-out/runs.csv",
            "--out",
            "report-data",
            "--no-plots",
            "-q",
            "--ttest",
            "SP3:#12:#16",
            "--whatif",
            "#8:SP3:1",
            "--whatif",
            "RD-T2:SP2",
        ],
    ),
]


def _files(folder: Path) -> Iterator[Path]:
    return (p for p in sorted(folder.rglob("*")) if p.is_file())


def run_all(work: Path) -> dict[str, bytes]:
    """Run every command in ``work`` (a copy of specs/ inside); return output name -> bytes."""
    from typer.testing import CliRunner

    from collabassess.cli.app import app

    shutil.copytree(ROOT / "specs", work / "specs")
    runner = CliRunner()
    outputs: dict[str, bytes] = {}
    import os

    previous = Path.cwd()
    os.chdir(work)
    try:
        for name, args in COMMANDS:
            before = {p for p in _files(work)}
            result = runner.invoke(app, args, env={"COLUMNS": "120", "NO_COLOR": "1"})
            outputs[f"{name}/exit"] = str(result.exit_code).encode()
            outputs[f"{name}/stdout"] = result.stdout_bytes
            outputs[f"{name}/stderr"] = result.stderr_bytes
            for path in sorted(set(_files(work)) - before):
                outputs[f"{name}/{path.relative_to(work)}"] = path.read_bytes()
    finally:
        os.chdir(previous)
    return outputs


def digests(outputs: dict[str, bytes]) -> dict[str, str]:
    return {name: hashlib.sha256(data).hexdigest() for name, data in sorted(outputs.items())}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--update", action="store_true")
    parser.add_argument("--dump", type=Path)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        outputs = run_all(Path(tmp))
    if args.dump:
        for name, data in outputs.items():
            target = args.dump / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    if args.update:
        GOLDEN.write_text(json.dumps(digests(outputs), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
