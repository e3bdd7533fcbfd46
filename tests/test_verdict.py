"""The verdict: best and margin against an independent ranking, payback, how sure, warnings.

Every figure of the verdict is recomputed here from the per-variant results
(or the bootstrap draws), not from the ranking the verdict reads.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from collabassess.analysis.study import assess_study
from collabassess.data.experiments import measure_experiments
from collabassess.engine.check import load_spec, load_spec_data
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.engine.evaluate import Evaluation, evaluate_spec
from collabassess.engine.materialise import evaluation_results
from collabassess.engine.verdict import THESIS_FORM_CODES, decide, relative_change
from collabassess.report.study import DIAGRAMS_FILE, write_study
from collabassess.report.verdict import (
    FINDING_LINES,
    NO_UNCERTAINTY,
    verdict_dict,
    verdict_lines,
    verdict_text,
)
from collabassess.results import VariantResult
from collabassess.simulate.episodes import rows_to_csv, simulate_episodes
from collabassess.taskspec.spec import Spec
from tests.conftest import ROOT, SPECS, run_cli

FAST_SPECS = ("pih", "kitting", "hrc-direct", "hrc-indirect", "rrc-external", "masking")
#: specs/rrc-internal.yaml (thesis Figure 3.4): detection-absorbed, semantics-gap, cv-assumed.
FIG34 = yaml.safe_load((SPECS / "rrc-internal.yaml").read_text())


@functools.cache
def _spec(name: str) -> Spec:
    return load_spec(SPECS / f"{name}.yaml")


def _key(rank_by: str, v: VariantResult) -> float:
    """Lower is better; a missing value (NaN) last."""
    e = v.economics or {}
    value = {
        "apr": -v.apr,
        "npv": -e.get("net_present_value", math.nan),
        "cost-per-part": e.get("cost_per_part", math.nan),
        "payback": e.get("discounted_payback_periods", math.nan),
    }[rank_by]
    return math.inf if math.isnan(value) else value


def _ranked(evaluation: Evaluation) -> list[VariantResult]:
    results = list(evaluation_results(evaluation, explicit=False))
    return sorted(results, key=lambda v: _key(evaluation.rank_by, v))  # stable: spec order


@pytest.mark.parametrize(
    ("name", "rank_by"),
    [(s, "apr") for s in FAST_SPECS]
    + [("kitting", k) for k in ("npv", "cost-per-part", "payback")]
    + [("pih", k) for k in ("npv", "cost-per-part", "payback")],
)
def test_best_and_margin_are_the_independent_ranking(name: str, rank_by: str) -> None:
    evaluation = evaluate_spec(_spec(name))
    evaluation.rank_by = rank_by
    verdict = decide(evaluation)
    expected = _ranked(evaluation)
    best = expected[0]
    assert (verdict.best.task_plan, verdict.best.variant) == (best.task_plan, best.variant)
    assert verdict.best.apr == best.apr and verdict.ranked == len(expected)
    if len(expected) == 1:
        assert verdict.runner_up is None and verdict.margin is None
        return
    runner = expected[1]
    assert verdict.runner_up is not None and verdict.margin is not None
    assert (verdict.runner_up.task_plan, verdict.runner_up.variant) == (
        runner.task_plan,
        runner.variant,
    )
    assert verdict.margin.apr == pytest.approx(best.apr - runner.apr, rel=1e-12, abs=1e-18)
    assert verdict.margin.apr_percent == pytest.approx(
        100 * (best.apr - runner.apr) / runner.apr, rel=1e-9, abs=1e-12
    )
    if best.economics is not None and runner.economics is not None:
        npv_best = best.economics["net_present_value"]
        npv_runner = runner.economics["net_present_value"]
        assert verdict.margin.npv == pytest.approx(npv_best - npv_runner, rel=1e-12)
        assert verdict.margin.npv_percent == pytest.approx(
            100 * (npv_best - npv_runner) / abs(npv_runner), rel=1e-9
        )
    assert verdict.certainty == "exact" and verdict.level is None
    assert NO_UNCERTAINTY in "\n".join(verdict_lines(verdict))


def _payback_by_hand(flow_per_period: float, rate: float, periods: int, investment: float) -> float:
    """Discounted cash flows at t = 0..N, summed until they repay the investment (interpolated)."""
    total = 0.0
    for t in range(periods + 1):
        step = flow_per_period / (1 + rate) ** t
        if total + step >= investment:
            return max(t - 1 + (investment - total) / step, 0.0)
        total += step
    return math.nan


def test_the_extra_investment_of_the_camera_pays_back_as_by_hand() -> None:
    spec = _spec("kitting")
    verdict = decide(evaluate_spec(spec))
    assert verdict.best.label == "kitting[CAM2]" and verdict.runner_up is not None
    camera = spec.model.strategies["CAM2"]
    assert verdict.extra_investment == pytest.approx(camera.investment)
    econ = spec.model.economics
    assert econ is not None
    results = {v.label: v for v in evaluation_results(evaluate_spec(spec))}
    flows = [
        results[k].economics["cash_flow_per_second"] for k in ("kitting[CAM2]", "kitting[none]")
    ]  # type: ignore[index]
    by_hand = _payback_by_hand(
        (flows[0] - flows[1]) * econ.seconds_per_period,
        econ.interest_rate,
        econ.periods,
        camera.investment,
    )
    assert verdict.extra_payback_periods == pytest.approx(by_hand, rel=1e-9)
    assert "extra investment of 8,000 EUR" in "\n".join(verdict_lines(verdict))


def _fig34_with_rivals() -> dict[str, Any]:
    """Figure 3.4 (warned) and two single-arm plans that beat it, an unused action and strategy."""
    data = copy.deepcopy(FIG34)
    data["agents"]["R1"] = {"type": "robot", "cost_per_second": 0.004, "investment": 90000}
    data["actions"]["Z"] = {"time": 1.0}
    data["strategies"] = {"NOOP": {"effects": [{"change": "Z", "time": 2.0}]}}
    for name, time in (("FAST1", 0.5), ("FAST2", 0.6)):
        data["actions"][f"{name}_work"] = {"time": time}
        data["task_plans"][name] = {
            "agent": "R1",
            "pattern": "non-collaboration",
            "sequence": [f"{name}_work"],
        }
    return data


def test_only_the_warnings_about_the_two_variants_are_in_the_verdict() -> None:
    spec = load_spec_data(_fig34_with_rivals())
    codes = {w.code for w in spec.warnings}
    assert {"detection-absorbed", "semantics-gap", "unused-action", "unused-strategy"} <= codes
    verdict = decide(evaluate_spec(spec))
    assert [verdict.best.task_plan, verdict.runner_up and verdict.runner_up.task_plan] == [
        "FAST1",
        "FAST2",
    ]
    assert verdict.warnings == ()
    # Figure 3.4 alone: its plan's findings are the verdict's, the unused ones are not.
    alone = decide(evaluate_spec(spec, task_plans=["R2"]))
    assert {w.code for w in alone.warnings} == {"detection-absorbed", "semantics-gap", "cv-assumed"}
    text = "\n".join(verdict_lines(alone))
    assert "warning[semantics-gap] task_plans.R2" in text and "unused" not in text


def test_a_concurrent_verdict_leaves_out_the_thesis_form_findings() -> None:
    spec = load_spec_data(copy.deepcopy(FIG34))
    thesis = decide(evaluate_spec(spec))
    concurrent = decide(evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent")))
    assert {w.code for w in thesis.warnings} & THESIS_FORM_CODES
    assert {w.code for w in concurrent.warnings} == {"cv-assumed"}
    assert concurrent.semantics == "concurrent"


def test_a_monte_carlo_answer_gives_its_intervals() -> None:
    data = copy.deepcopy(FIG34)
    data["strategies"] = {"SLOW": {"effects": [{"change": "A2", "time": 4.0}]}}
    data["task_plans"]["R2"]["factors"] = ["SLOW"]
    spec = load_spec_data(data)
    options = EvaluationOptions(semantics="concurrent", method="monte-carlo", precision=0.01)
    evaluation = evaluate_spec(spec, options=options)
    verdict = decide(evaluation)
    assert verdict.certainty == "monte-carlo" and verdict.level == 0.95
    assert verdict.runner_up is not None
    intervals = {v.label: v.apr_ci for v in evaluation_results(evaluation) if v.apr_ci is not None}
    assert verdict.best.apr_interval == intervals[verdict.best.label]
    assert verdict.runner_up.apr_interval == intervals[verdict.runner_up.label]
    low_best, high_best = intervals[verdict.best.label]
    low_runner, high_runner = intervals[verdict.runner_up.label]
    assert verdict.separated == (low_best > high_runner or high_best < low_runner)
    assert "Monte Carlo interval" in verdict_dict(verdict)["how_sure"]


def _study_csv(tmp: Path) -> Path:
    spec = _spec("pih")
    rng = np.random.default_rng(11)
    rows, meta = [], {}
    for i, (sa, sb) in enumerate(np.ndindex(2, 2)):
        variant = {"SA": bool(sa), "SB": bool(sb), "SC": False}
        name = f"RD-T1-{i}"
        rows += simulate_episodes(spec, "RD-T1", variant, 30, rng, name)
        meta[name] = {"task_plan": "RD-T1", **{k: str(int(v)) for k, v in variant.items()}}
    path = tmp / "runs.csv"
    path.write_text(rows_to_csv(rows, meta))
    return path


def test_measured_verdict_p_best_is_the_share_of_draws_won(tmp_path: Path) -> None:
    spec = _spec("pih")
    study = measure_experiments(spec, _study_csv(tmp_path))
    verdict = decide(study, spec)
    by_apr = sorted(study.experiments, key=lambda e: -e.apr)
    assert verdict.best.experiment == by_apr[0].experiment
    assert verdict.runner_up is not None and verdict.runner_up.experiment == by_apr[1].experiment
    draws = np.vstack([np.asarray(e.apr_draws) for e in study.experiments])
    won = np.bincount(draws.argmax(axis=0), minlength=len(study.experiments)) / draws.shape[1]
    names = [e.experiment for e in study.experiments]
    assert verdict.best.p_best == pytest.approx(won[names.index(by_apr[0].experiment)], abs=1e-12)
    assert verdict.best.apr_interval == by_apr[0].apr_ci
    assert verdict.certainty == "bootstrap" and verdict.level == 0.95
    assert verdict.margin is not None
    assert verdict.margin.apr == pytest.approx(by_apr[0].apr - by_apr[1].apr, rel=1e-12)


def test_the_verdict_names_the_best_variants_top_lever() -> None:
    from collabassess.engine.sensitivity import Lever, levers
    from collabassess.engine.verdict import locate_variant

    evaluation = evaluate_spec(_spec("kitting"))
    verdict = decide(evaluation)
    plan, row = locate_variant(evaluation, verdict.best.task_plan, verdict.best.variant)
    expected = levers(evaluation, plan, row)[0]
    assert verdict.top_lever == expected
    (line,) = [x for x in verdict_lines(verdict) if "top lever" in x]
    assert f"{expected.action} {expected.parameter}" in line
    assert f"{expected.gain:+.3g} % APR" in line
    assert verdict_dict(verdict)["top_lever"]["gain"] == expected.gain
    given = Lever("Inspect", "time", 3.0, 0.001, -0.2, 0.2, 1234.0, 1234.0)
    (line,) = [x for x in verdict_lines(decide(evaluation, top_lever=given)) if "top lever" in x]
    assert "Inspect time (now 3 s): 1 % less time gives +0.2 % APR, NPV +1,234 EUR" in line
    assert verdict_dict(decide(evaluation, top_lever=given))["top_lever"] == {
        "action": "Inspect",
        "parameter": "time",
        "value": 3.0,
        "d_apr": 0.001,
        "elasticity": -0.2,
        "gain": 0.2,
        "d_npv": 1234.0,
        "npv_gain": 1234.0,
    }


def test_a_monte_carlo_answer_has_no_lever() -> None:
    from collabassess.engine.concurrent import EvaluationOptions

    options = EvaluationOptions(semantics="concurrent", method="monte-carlo", precision=0.05)
    verdict = decide(evaluate_spec(_spec("rrc-internal"), options=options))
    assert verdict.top_lever is None
    assert not any("top lever" in line for line in verdict_lines(verdict))


def test_report_opens_with_the_verdict_and_keeps_diagrams_in_the_appendix(
    tmp_path: Path,
) -> None:
    spec = load_spec_data(copy.deepcopy(FIG34), "fig34.yaml")
    study = assess_study(spec)
    written = {p.name for p in write_study(study, tmp_path / "out", plots=False)}
    assert {"report.md", DIAGRAMS_FILE} <= written
    report = (tmp_path / "out" / "report.md").read_text()
    headings = [line for line in report.splitlines() if line.startswith("#")]
    assert headings[:3] == [
        "# Assessment of figure-3.4-dual-arm",
        "## Verdict",
        "## Warnings and assumptions",
    ]
    first = report.index("## Verdict")
    assert "|" not in report[:first]  # no table before the summary
    assert "```mermaid" not in report
    warnings_part = report.split("## Warnings and assumptions")[1].split("\n## ")[0]
    for finding in spec.warnings:
        assert f"**{finding.severity.value}[{finding.code}]**" in warnings_part
    diagrams = (tmp_path / "out" / DIAGRAMS_FILE).read_text()
    assert diagrams.count("```mermaid") == 2 * len(spec.model.task_plans)
    for plan in spec.model.task_plans:
        anchor = plan.lower()
        assert f"({DIAGRAMS_FILE}#{anchor})" in report and f"\n## {plan}\n" in diagrams
    assert "## Where the time goes" in report and "Who is busy" in report
    document = json.loads((tmp_path / "out" / "results.json").read_text())
    assert document["evaluation"]["verdict"]["best"]["label"] == "R2"


def test_report_with_data_gives_p_best_and_intervals(tmp_path: Path) -> None:
    spec = _spec("pih")
    study = assess_study(spec, _study_csv(tmp_path))
    write_study(study, tmp_path / "out", plots=False)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "### From the measured experiments" in report
    assert report.index("### From the measured experiments") < report.index("## Warnings")
    assert study.measured is not None
    assert math.isclose(sum(study.probability_best.values()), 1.0, rel_tol=1e-12)
    for e in study.measured.experiments:
        assert e.apr_ci is not None
        assert (
            f"[{e.apr_ci[0]:.4f}, {e.apr_ci[1]:.4f}] | {study.probability_best[e.experiment]:.3f}"
            in report
        )


def test_evaluate_ends_with_the_verdict_and_json_carries_it() -> None:
    text = run_cli("evaluate", str(SPECS / "kitting.yaml"))
    assert text.returncode == 0, text.stderr
    tail = text.stdout.rstrip().split("\n\n")[-1]
    assert tail.startswith("Verdict: the best of 2 variants by APR")
    assert "extra investment of 8,000 EUR" in tail
    doc = json.loads(run_cli("evaluate", str(SPECS / "kitting.yaml"), "-f", "json").stdout)
    assert doc["verdict"]["best"]["label"] == "kitting[CAM2]"
    documented = (ROOT / "docs" / "model.md").read_text().split("## The verdict")[1]
    for key in doc["verdict"]:
        assert f"`{key}`" in documented, key
    for key in doc["verdict"]["best"]:
        assert f"`{key}`" in documented, key


def test_ignored_findings_leave_the_verdict() -> None:
    spec = str(SPECS / "hrc-direct.yaml")
    kept = json.loads(run_cli("evaluate", spec, "-f", "json", "-q").stdout)["verdict"]
    assert {w["code"] for w in kept["warnings"]} == {"semantics-gap", "cv-assumed"}
    dropped = run_cli("evaluate", spec, "-f", "json", "-q", "--ignore", "semantics-gap")
    codes = {w["code"] for w in json.loads(dropped.stdout)["verdict"]["warnings"]}
    assert codes == {"cv-assumed"}


def test_decision_tables_fit_110_columns() -> None:
    result = run_cli(
        "evaluate", str(SPECS / "kitting.yaml"), "--horizon", "1h", "--target", "230", "--shares"
    )
    assert result.returncode == 0, result.stderr
    after = result.stdout[result.stdout.index("Parts in 1 h") :]
    assert max(len(line.rstrip()) for line in after.splitlines()) <= 110
    assert "Who is busy" in after and after.rstrip().split("\n\n")[-1].startswith("Verdict:")


def test_docs_worked_example_is_current() -> None:
    block = (ROOT / "docs" / "model.md").read_text().split("<!-- verdict-example -->")[1]
    shown = block.split("```text\n")[1].split("```")[0]
    result = run_cli("evaluate", str(SPECS / "kitting.yaml"), "-q")
    assert result.returncode == 0, result.stderr
    assert result.stdout.endswith(shown)


@given(
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(-1e6, 1e6, allow_nan=False).filter(lambda b: abs(b) > 1e-6),
)
def test_relative_change_gives_back_the_new_value(new: float, base: float) -> None:
    change = relative_change(new, base)
    assert base + change * abs(base) / 100 == pytest.approx(new, rel=1e-9, abs=1e-9)
    assert (change > 0) == (new > base)


def test_evaluate_data_json_carries_the_measured_verdict(tmp_path: Path) -> None:
    data = _study_csv(tmp_path)
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "--data", str(data), "-f", "json", "-q")
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    verdict = document["verdict"]
    best = max(document["results"], key=lambda r: r["apr"])
    assert verdict["source"] == "measured" and verdict["certainty"] == "bootstrap"
    assert verdict["best"]["experiment"] == best["experiment"]
    assert verdict["best"]["apr_interval"] == best["apr_ci"]
    assert 0 < verdict["best"]["p_best"] <= 1


def test_the_text_verdict_cuts_each_kind_of_finding_short() -> None:
    data = copy.deepcopy(FIG34)
    data["actions"]["A5"] = {**data["actions"]["A5"], "success": 0.9}
    data["actions"]["A7"] = {"time": 1.3, "success": 0.9, "detection": True}
    spec = load_spec_data(data)
    verdict = decide(evaluate_spec(spec))
    text = verdict_text(verdict, width=100)
    lines = text.splitlines()
    assert max(map(len, lines)) <= 100
    kinds = {w.code for w in verdict.warnings}
    starts = [line for line in lines if re.match(r"    (warning|info)\[", line)]
    assert sorted(re.findall(r"\[([a-z-]+)\]", "\n".join(starts))) == sorted(kinds)
    findings = lines[lines.index(starts[0]) :]
    assert len(findings) <= len(kinds) * (FINDING_LINES + 1)
    assert "      and 1 more detection-absorbed: task_plans.R2.lanes.left[5]" in lines


def test_a_spec_with_ranges_says_the_answer_is_at_their_values() -> None:
    from collabassess.engine.inputs import ranged_inputs
    from collabassess.report.verdict import how_sure

    spec = _spec("kitting-ranges")
    verdict = decide(evaluate_spec(spec))
    assert verdict.ranged_inputs == len(ranged_inputs(spec.model)) > 0
    assert f"the {verdict.ranged_inputs} input(s) given as ranges" in how_sure(verdict)
    assert "--input-draws" in how_sure(verdict)
    assert decide(evaluate_spec(_spec("kitting"))).ranged_inputs == 0


def test_an_extra_investment_the_first_period_repays_says_so() -> None:
    """A camera of 100 EUR is repaid by the first period's extra cash flow (counted at
    t = 0): 0 periods, and the verdict says why instead of a bare "in 0 periods"."""
    data = yaml.safe_load((SPECS / "kitting.yaml").read_text())
    data["strategies"]["CAM2"]["investment"] = 100.0
    verdict = decide(evaluate_spec(load_spec_data(data)))
    assert verdict.extra_payback_periods == 0
    text = "\n".join(verdict_lines(verdict))
    assert "pays back in 0 periods (the cash flow of the first period repays it)" in text


def test_a_report_says_whether_the_measurements_pick_the_models_best(tmp_path: Path) -> None:
    """The model ranks the jig first (+6.3 %); 30 episodes each measure E1 (no jig) above E2
    by 7 %, with intervals that overlap: the report says the two disagree, and that the
    data cannot tell yet (P(best) 0.71, not a contradiction)."""
    from tests.conftest import FIXTURES, run_cli

    spec = FIXTURES / "specs" / "arm-and-person.yaml"
    runs = FIXTURES / "trials" / "arm-and-person-runs.csv"
    study = assess_study(load_spec(spec), runs)
    assert study.verdict is not None and study.measured_verdict is not None
    assert study.verdict.best.variant == {"JIG": True}
    assert study.measured_verdict.best.experiment == "E1"
    assert study.measured_verdict.separated is False
    out = tmp_path / "report"
    done = run_cli("report", str(spec), "--data", str(runs), "-o", str(out), "-q", "--no-plots")
    assert done.returncode == 0, done.stderr
    markdown = (out / "report.md").read_text()
    assert (
        "- **against the model**: the model ranks cell[JIG] first, the measurements E1 "
        "(cell[none]); their intervals overlap, so the data do not contradict the model yet"
    ) in markdown
    assert "## Strategy on vs off in the measured experiments (mean APR, % change)" in markdown
    assert "| E1 | cell | none | 30 |" in markdown


def test_a_report_gives_the_best_variants_parts_in_a_horizon(tmp_path: Path) -> None:
    """report --horizon 8h --target 1700: the table is evaluate --horizon's figures, variant
    by variant; a lonely --target, the concurrent semantics and a bad duration are refused
    before anything is written."""
    from tests.conftest import FIXTURES, run_cli

    spec = str(FIXTURES / "specs" / "arm-and-person.yaml")
    out = tmp_path / "report"
    flags = ("--horizon", "8h", "--target", "1700")
    done = run_cli("report", spec, "-o", str(out), "-q", "--no-plots", "--html", *flags)
    assert done.returncode == 0, done.stderr
    markdown = (out / "report.md").read_text()
    evaluated = json.loads(run_cli("evaluate", spec, "-f", "json", "-q", *flags).stdout)
    for result in evaluated["results"]:
        h = result["horizon"]
        label = "cell[JIG]" if result["variant"]["JIG"] else "cell[none]"
        row = (
            f"| {label} | {h['expected']:.2f} | {h['sd']:.2f} | {h['p_at_least']['p']:.4f} | "
            f"{h['first_product_time']:.4g} |"
        )
        assert row in markdown, row
    assert "### Parts in 8 h from cold" in markdown
    assert "<caption>Parts in 8 h from cold</caption>" in (out / "report.html").read_text()
    for bad, says in (
        (("--target", "5"), "--target needs --horizon"),
        (("--horizon", "8h", "--semantics", "concurrent"), "computed under the thesis semantics"),
        (("--horizon", "8x"), "'8x' is not a duration"),
    ):
        refused = run_cli("report", spec, "-o", str(tmp_path / "no"), "-q", *bad)
        assert refused.returncode == 2 and says in refused.stderr
        assert not (tmp_path / "no").exists()


def test_how_sure_sends_a_thesis_answer_with_a_semantics_gap_to_the_concurrent_semantics() -> None:
    """An exact thesis answer beside its own semantics-gap warning is not "exact" alone.

    Under the concurrent semantics that warning does not apply (it is about the
    thesis form) and the line is the plain one.
    """
    from tests.conftest import FIXTURES

    spec = load_spec(FIXTURES / "specs" / "arm-and-person.yaml")
    thesis = decide(evaluate_spec(spec))
    assert "semantics-gap" in [d.code for d in thesis.warnings]
    said = " ".join(verdict_lines(thesis))
    assert "exact answer of the thesis model" in said
    assert "check the order with --semantics concurrent" in said and NO_UNCERTAINTY not in said
    concurrent = decide(evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent")))
    assert NO_UNCERTAINTY in " ".join(verdict_lines(concurrent))
    # One variant has no order to check: "check it".
    alone = decide(evaluate_spec(load_spec(SPECS / "hrc-direct.yaml")))
    assert alone.runner_up is None and "semantics-gap" in [d.code for d in alone.warnings]
    assert "check it with --semantics concurrent" in " ".join(verdict_lines(alone))


def test_top_1_says_it_left_the_runner_up_out_and_counts_every_variant() -> None:
    """``--top 1`` on kitting's two variants: "the best of 2", the runner-up not kept.

    It said "the only variant ... only one variant was evaluated" though two were.
    """
    import json

    spec = str(SPECS / "kitting.yaml")
    text = run_cli("evaluate", spec, "--top", "1", "-q").stdout
    assert "Verdict: the best of 2 variants by APR" in text
    assert "not kept: the sweep keeps each plan's best 1 (top 1)" in text
    assert "only one variant was evaluated" not in text
    kept = json.loads(run_cli("evaluate", spec, "--top", "1", "-q", "-f", "json").stdout)
    assert kept["verdict"]["ranked"] == 2 and kept["verdict"]["kept_top"] == 1
    assert kept["verdict"]["runner_up"] is None
    both = json.loads(run_cli("evaluate", spec, "--top", "2", "-q", "-f", "json").stdout)
    assert both["verdict"]["kept_top"] is None and both["verdict"]["runner_up"] is not None
    assert both["verdict"]["best"] == kept["verdict"]["best"]
    # Two plans of one variant each: the ranking's top 1 cuts the other plan's best.
    two_plans = " ".join(
        run_cli("evaluate", str(SPECS / "masking.yaml"), "--top", "1", "-q").stdout.split()
    )
    assert "not kept: the sweep keeps each plan's best 1 (top 1)" in two_plans
    assert "only one variant was evaluated" not in two_plans


def test_a_payback_that_never_comes_reads_as_words(tmp_path: Path) -> None:
    """It read "payback never periods" and "pays back its investment in never"."""
    import re

    text = (SPECS / "kitting.yaml").read_text()
    spec = tmp_path / "loss.yaml"
    spec.write_text(re.sub(r"profit_per_product: [0-9.]+", "profit_per_product: 0.0001", text))
    shown = " ".join(run_cli("evaluate", str(spec), "-q").stdout.split())  # lines wrap
    assert "payback never (within the horizon);" in shown and "never periods" not in shown
    assert "the best never pays back its investment, within the horizon" in shown
    assert "in never" not in shown


def test_a_margin_over_a_runner_up_that_makes_nothing_says_so(tmp_path: Path) -> None:
    """Without the jig the check never passes (APR 0): the margin's percent is undefined."""
    spec = tmp_path / "zero.yaml"
    spec.write_text(
        "version: 1\ntask: {name: zero}\n"
        "agents: {R1: {type: robot, manipulators: [arm]}}\n"
        "actions:\n  S: {kind: setup, time: 1.0}\n  T: {kind: troubleshooting, time: 5.0}\n"
        "  A: {time: 1.0}\n  C: {time: 0.5, success: 0.0, detection: true}\n  B: {time: 2.0}\n"
        "strategies:\n  JIG: {effects: [{change: C, success: 0.9}]}\n"
        "task_plans:\n  P: {agent: R1, pattern: non-collaboration, sequence: [A, C, B],"
        " factors: [JIG]}\n"
    )
    done = run_cli("evaluate", str(spec), "-q")
    assert done.returncode == 0, done.stderr
    shown = " ".join(done.stdout.split())
    assert "(the runner-up makes no good product)" in shown and "inf %" not in shown
