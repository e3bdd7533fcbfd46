"""Commands as plain functions: ``run_<command>(Request(...)) -> int``, called directly.

Each command's typer function only builds its request by keyword; these tests
build the same request themselves and check that the direct call writes what
the command line writes, refuses what it refuses (exit 2, the flag named), and
that its numbers agree with an independent oracle (R's published outputs,
scipy).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from collabassess.cli.anova_cmd import AnovaFormat, AnovaRequest, run_anova
from collabassess.cli.evaluate_cmd import EvaluateRequest, run_evaluate
from collabassess.cli.options import Semantics, TextOrJson
from collabassess.cli.report_cmd import ReportRequest, run_report
from collabassess.cli.trials_cmd import TrialsRequest, run_trials
from collabassess.cli.ttest_cmd import TtestRequest, run_ttest
from collabassess.cli.whatif_cmd import WhatifRequest, run_whatif
from tests.conftest import FIXTURES, SPECS, run_cli

TOOTH = FIXTURES / "anova" / "toothgrowth.csv"


def _json(path: Path) -> dict[str, object]:
    document: dict[str, object] = json.loads(path.read_text())
    return document


def test_requests_are_frozen_and_built_by_keyword_only() -> None:
    for request_type in (
        EvaluateRequest,
        WhatifRequest,
        ReportRequest,
        AnovaRequest,
        TtestRequest,
        TrialsRequest,
    ):
        parameters = request_type.__dataclass_params__  # type: ignore[attr-defined]
        assert parameters.frozen, request_type
        assert all(f.kw_only for f in dataclasses.fields(request_type)), request_type
    with pytest.raises(TypeError):
        EvaluateRequest(SPECS / "pih.yaml")  # type: ignore[misc]
    request = EvaluateRequest()
    with pytest.raises(dataclasses.FrozenInstanceError):
        request.seed = 1  # type: ignore[misc]


def test_every_command_has_a_request_and_a_run_function() -> None:
    import importlib

    from collabassess.cli.app import command_names

    modules = {"pih": "simulate", "masking": "simulate"}
    for name in command_names():
        if name == "simulate":
            continue
        leaf = name.split()[-1]
        module = importlib.import_module(f"collabassess.cli.{modules.get(leaf, leaf)}_cmd")
        run = getattr(module, f"run_{leaf}")
        request_type = run.__annotations__["request"]
        assert request_type.endswith("Request") and hasattr(module, request_type), name
        assert {f"run_{leaf}", request_type} <= set(module.__all__), name


def test_evaluate_called_directly_writes_what_the_command_line_writes(tmp_path: Path) -> None:
    spec = SPECS / "pih.yaml"
    direct = tmp_path / "direct.json"
    assert run_evaluate(EvaluateRequest(spec=spec, output_format="json", output=direct)) == 0
    typed = run_cli("evaluate", str(spec), "-f", "json", "-o", str(tmp_path / "typed.json"))
    assert typed.returncode == 0, typed.stderr
    assert direct.read_bytes() == (tmp_path / "typed.json").read_bytes()
    # The defaults of the request are the command line's: nothing given is the bundled study.
    bundled = tmp_path / "bundled.json"
    assert run_evaluate(EvaluateRequest(output_format="json", output=bundled)) == 0
    assert _json(bundled)["results"] == _json(direct)["results"]


def test_evaluate_refuses_a_bad_option_naming_its_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = SPECS / "pih.yaml"
    for request, flag in (
        (EvaluateRequest(spec=spec, cv=0.0), "--cv 0.0: must lie in"),
        (EvaluateRequest(spec=spec, max_states=2), "--max-states 2: must be at least 3"),
        (EvaluateRequest(spec=spec, monte_carlo=1), "--monte-carlo 1: takes 2 to"),
        (EvaluateRequest(spec=spec, data=spec, draws=10), "--draws must be at least 100"),
        (EvaluateRequest(spec=spec, data=spec, ci_level=1.0), "--ci-level must lie in (0, 1)"),
    ):
        assert run_evaluate(request) == 2
        assert flag in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before any work


@pytest.mark.parametrize("alpha", [0.0, 1.0, 2.0, float("nan")])
def test_every_command_refuses_an_alpha_outside_0_1_naming_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], alpha: float
) -> None:
    out = tmp_path / "report"
    for run in (
        lambda: run_report(ReportRequest(spec=SPECS / "pih.yaml", output=out, alpha=alpha)),
        lambda: run_ttest(TtestRequest(stats=("10,2,12", "8.5,3,15"), alpha=alpha)),
        lambda: run_anova(
            AnovaRequest(csv=TOOTH, factors="supp,dose", response="len", alpha=alpha)
        ),
    ):
        assert run() == 2
        assert f"--alpha {alpha!r} must lie in (0, 1), e.g. 0.05" in capsys.readouterr().err
    assert not out.exists()  # the report is refused before anything is written, data or not


def test_ttest_called_directly_matches_r_and_scipy(tmp_path: Path) -> None:
    from scipy import stats

    out = tmp_path / "welch.json"
    request = TtestRequest(
        csv=TOOTH,
        response="len",
        group="supp",
        a="OJ",
        b="VC",
        welch=True,
        output_format=TextOrJson.json,
        output=out,
    )
    assert run_ttest(request) == 0
    # R: t.test(len ~ supp, data = ToothGrowth): t = 1.9153, df = 55.309, p-value = 0.06063.
    welch = _json(out)
    assert round(float(welch["t"]), 4) == 1.9153  # type: ignore[arg-type]
    assert round(float(welch["df"]), 3) == 55.309  # type: ignore[arg-type]
    assert round(float(welch["p"]), 5) == 0.06063  # type: ignore[arg-type]
    published = tmp_path / "stats.json"
    summary = TtestRequest(
        stats=("10,2,12", "8.5,3,15"), output_format=TextOrJson.json, output=published
    )
    assert run_ttest(summary) == 0
    oracle = stats.ttest_ind_from_stats(10, 2, 12, 8.5, 3, 15)
    assert float(_json(published)["t"]) == pytest.approx(oracle.statistic, rel=1e-12)  # type: ignore[arg-type]
    assert float(_json(published)["p"]) == pytest.approx(oracle.pvalue, rel=1e-10)  # type: ignore[arg-type]
    assert run_ttest(TtestRequest(stats=("10,2,12",))) == 2


def test_anova_called_directly_matches_r(tmp_path: Path) -> None:
    out = tmp_path / "anova.json"
    request = AnovaRequest(
        csv=TOOTH,
        factors="supp, dose",
        response="len",
        output_format=AnovaFormat.json,
        output=out,
    )
    assert run_anova(request) == 0
    # R: summary(aov(len ~ supp * factor(dose))): F 15.572, 92.000 and 4.107.
    terms = {t["term"]: t for t in _json(out)["terms"]}  # type: ignore[attr-defined]
    assert [round(terms[t]["F"], 3) for t in ("supp", "dose", "supp:dose")] == [15.572, 92.0, 4.107]
    typed = run_cli(
        "anova", str(TOOTH), "--factors", "supp,dose", "--response", "len", "-f", "json"
    )
    assert typed.stdout == out.read_text()
    assert run_anova(dataclasses.replace(request, factors="supp,nope", output=None)) == 2


def test_whatif_called_directly_writes_what_the_command_line_writes(tmp_path: Path) -> None:
    spec = SPECS / "pih.yaml"
    args = ["--subplan", "SP1", "--success", "0.99", "-t", "RD-T1", "-f", "json", "-q"]
    typed = run_cli("whatif", str(spec), *args)
    assert typed.returncode == 0, typed.stderr
    out = tmp_path / "whatif.json"
    request = WhatifRequest(
        spec=spec,
        subplan="SP1",
        success=0.99,
        task_plan="RD-T1",
        output_format=TextOrJson.json,
        output=out,
        quiet=True,
    )
    assert run_whatif(request) == 0
    assert out.read_text() == typed.stdout
    assert run_whatif(dataclasses.replace(request, subplan="SP99", output=None)) == 2
    assert run_whatif(dataclasses.replace(request, where=("SA=on",), output=None)) == 2


def test_trials_called_directly_writes_what_the_command_line_writes(tmp_path: Path) -> None:
    from tests.test_trials import SPEC, _episodes

    (tmp_path / "spec.yaml").write_text(SPEC)
    runs = tmp_path / "runs.csv"
    runs.write_text(
        "experiment,replicate,action,time,success\n"
        + _episodes("e1", [1] * 9 + [0])
        + _episodes("e2", [1] * 7 + [0] * 3)
    )
    out = tmp_path / "plan.json"
    request = TrialsRequest(
        spec=tmp_path / "spec.yaml",
        data=runs,
        simulations=20,
        draws=100,
        seed=3,
        output_format=TextOrJson.json,
        output=out,
    )
    assert run_trials(request) == 0
    typed = run_cli(
        "trials",
        "spec.yaml",
        "--data",
        "runs.csv",
        "--simulations",
        "20",
        "--draws",
        "100",
        "--seed",
        "3",
        "-f",
        "json",
        cwd=tmp_path,
    )
    assert typed.returncode == 0 and out.read_text() == typed.stdout
    assert run_trials(dataclasses.replace(request, level=2.0, output=None)) == 2


def test_report_called_directly_writes_the_folder_the_command_line_writes(tmp_path: Path) -> None:
    spec = SPECS / "rrc-external.yaml"
    direct, typed = tmp_path / "direct", tmp_path / "typed"
    assert run_report(ReportRequest(spec=spec, output=direct, no_plots=True, quiet=True)) == 0
    result = run_cli("report", str(spec), "--out", str(typed), "--no-plots", "-q")
    assert result.returncode == 0, result.stderr
    names = sorted(p.relative_to(direct) for p in direct.rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(typed) for p in typed.rglob("*") if p.is_file())
    for name in names:
        assert (direct / name).read_bytes() == (typed / name).read_bytes(), name
    # --ttest needs --data: refused before the folder is made.
    again = ReportRequest(spec=spec, output=tmp_path / "no", ttest=("SP1:1:2",))
    assert run_report(again) == 2 and not (tmp_path / "no").exists()


def test_the_model_flags_are_declared_once_for_every_command_that_builds_a_chain() -> None:
    """--semantics, --cv, --max-states (and --method, --precision) live in cli.options only."""
    from collabassess.cli.evaluate_cmd import EvaluateRequest
    from collabassess.cli.export_cmd import ExportRequest
    from collabassess.cli.options import ChainFlags, ModelFlags
    from collabassess.cli.report_cmd import ReportRequest
    from collabassess.cli.whatif_cmd import WhatifRequest

    shared = set(ModelFlags.__annotations__) | set(ChainFlags.__annotations__)
    for request in (EvaluateRequest, WhatifRequest, ReportRequest, ExportRequest):
        assert issubclass(request, ChainFlags)
        assert not shared & set(request.__annotations__), request.__name__
    assert issubclass(WhatifRequest, ModelFlags) and issubclass(ReportRequest, ModelFlags)
    options = WhatifRequest(spec=SPECS / "pih.yaml", semantics=Semantics.concurrent).options()
    assert (options.semantics, options.method, options.max_states) == ("concurrent", "auto", 10**6)
