"""One answer per variant under the concurrent semantics, by method (engine/methods.py).

Oracles: the whole product chain (small plans), the deterministic schedule by
hand, the Monte Carlo's interval around an exact answer, and the ranking,
dominance and economics recomputed from the answers themselves.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from collabassess.engine.check import load_spec, load_spec_text
from collabassess.engine.concurrent import EvaluationOptions, concurrent_economics, solve_variant
from collabassess.engine.evaluate import evaluate_spec
from collabassess.engine.methods import answer_variant, network_seed
from collabassess.engine.select import select_variant
from collabassess.engine.sweep import sweep_spec
from collabassess.exception import ExactUnavailable
from tests.conftest import SPECS, run_cli

CONCURRENT = EvaluationOptions(semantics="concurrent")

#: Lanes A and B meet at a product while C runs through: the part before the joint
#: action ``fin`` is not a set of independent chains, so it needs its own product chain.
INNER_BARRIER = """
version: 1
task: {name: inner-barrier}
agents: {R: {type: robot, manipulators: [a, b, c]}}
defaults: {cv: 0.3}
actions:
  setup: {kind: setup, time: 1}
  fix: {kind: troubleshooting, time: 8}
  a1: {time: 1.0}
  a2: {time: 2.0}
  b1: {time: 1.5}
  b2: {time: 1.0, success: 0.9, detection: true}
  c1: {time: 2.0}
  c2: {time: 1.5}
  fin: {time: 0.5}
task_plans:
  P:
    agent: R
    lanes: {a: [a1, a2, fin], b: [b1, b2, fin], c: [c1, c2, fin]}
    coordination: [[a1, b1]]
"""


def _inner(tmp_path: Path) -> Path:
    path = tmp_path / "inner.yaml"
    path.write_text(INNER_BARRIER)
    return path


def test_small_plans_are_solved_as_their_whole_product_chain() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    plan = evaluate_spec(spec, options=CONCURRENT).plans[0]
    answer = plan.concurrent[0]
    chosen = select_variant(spec, "R2", {})
    whole = solve_variant(chosen.timed_network(None))
    assert answer.method == "exact" and answer.solver == "product-chain"
    assert answer.apr == whole.solution.apr
    assert answer.state_count == whole.chain.state_count
    assert list(answer.states) == list(whole.chain.states)


def test_pih_at_its_own_cv_is_answered_exactly_by_parts_and_ranked_by_that_answer() -> None:
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "--semantics", "concurrent", "-f",
                     "json", "--all", "-q")  # fmt: skip
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    results = document["results"]
    assert len(results) == 24
    assert {r["method"] for r in results} == {"exact"}
    assert all(r["apr_ci"] is None for r in results)
    assert all("synchronisation points" in r["method_detail"] for r in results)
    ranked = [r["apr"] for r in document["ranking"]]
    assert ranked == sorted((r["apr"] for r in results), reverse=True)[: len(ranked)]
    assert len(ranked) == 20  # the ranking's default length


def test_parts_equal_the_whole_chain_where_the_whole_chain_fits() -> None:
    # At cv 0.3 the pih chains fit in memory: by parts and whole must agree.
    spec = load_spec(SPECS / "pih.yaml")
    options = EvaluationOptions(semantics="concurrent", cv=0.3)
    for plan in evaluate_spec(spec, ["RD-T2", "RS-T1"], options=options).plans:
        for row, answer in enumerate(plan.concurrent):
            chosen = select_variant(spec, plan.plan_id, plan.variant_dict(row))
            whole = solve_variant(chosen.timed_network(0.3))
            assert answer.apr == pytest.approx(whole.solution.apr, rel=1e-10)
            assert np.allclose(answer.failure_flows, whole.solution.failure_flows, rtol=1e-9)


def test_monte_carlo_contains_the_exact_answer_and_reaches_its_precision() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    exact = evaluate_spec(spec, ["dual-arm"], {"RG": False}, CONCURRENT).plans[0]
    simulated_options = EvaluationOptions(semantics="concurrent", method="monte-carlo",
                                          precision=2e-3)  # fmt: skip
    simulated = evaluate_spec(spec, ["dual-arm"], {"RG": False}, simulated_options).plans[0]
    answer = simulated.concurrent[0]
    low, high = answer.apr_ci
    assert answer.method == "monte-carlo" and answer.stopped_by == "precision"
    assert answer.precision_reached <= 2e-3
    assert (high - low) / 2 <= 2e-3 * answer.apr * (1 + 1e-12)
    assert low <= float(exact.apr[0]) <= high
    assert float(simulated.apr[0]) == answer.apr


def test_the_ranking_dominance_and_money_use_the_monte_carlo_answer() -> None:
    spec = load_spec(SPECS / "hrc-screwing.yaml")
    options = EvaluationOptions(semantics="concurrent", method="monte-carlo", precision=5e-3)
    evaluation = evaluate_spec(spec, options=options)
    from collabassess.engine.materialise import dominance, ranking

    answers = {
        (plan.plan_id, row): answer
        for plan in evaluation.plans
        for row, answer in enumerate(plan.concurrent)
    }
    best = max(answers.items(), key=lambda item: item[1].apr)
    top = ranking(evaluation)[0]
    assert (top.task_plan, top.apr) == (best[0][0], best[1].apr)
    assert dominance(evaluation).leader == best[0][0]
    for plan in evaluation.plans:
        for row, answer in enumerate(plan.concurrent):
            flow = concurrent_economics(spec.model, answer, plan.economic_inputs)
            assert plan.economics["cash_flow_per_second"][row] == flow
            assert answer.apr == plan.apr[row]


def test_deterministic_times_are_answered_exactly_by_hand() -> None:
    # tail-after-barrier with fixed times: 3 s to the product, the check at 4 s (r 0.8),
    # 1 s more; a failure costs 10 s + 1 s: APR = 0.8 / (4 + 0.8 * 1 + 0.2 * 11) = 0.8 / 7.
    text = """
version: 1
task: {name: tail-after-barrier}
agents: {R: {type: robot, manipulators: [a, b]}}
actions:
  setup: {kind: setup, time: 1}
  fix: {kind: troubleshooting, time: 10}
  a1: {time: 2}
  b1: {time: 3}
  b2: {time: 1, success: 0.8, detection: true}
  b3: {time: 1}
task_plans:
  P: {agent: R, lanes: {a: [a1], b: [b1, b2, b3]}, coordination: [[a1, b1]]}
"""
    spec = load_spec_text(text)
    options = EvaluationOptions(semantics="concurrent", distribution="deterministic")
    plan = evaluate_spec(spec, options=options).plans[0]
    assert plan.concurrent[0].solver == "deterministic"
    assert float(plan.apr[0]) == pytest.approx(0.8 / 7, rel=1e-14)
    assert plan.concurrent[0].failure_flows[0] == pytest.approx(0.2 / 7, rel=1e-14)


def test_an_exact_refusal_names_the_option_the_plan_and_the_route(tmp_path: Path) -> None:
    result = run_cli("evaluate", str(_inner(tmp_path)), "--semantics", "concurrent", "--method",
                     "exact", "--max-states", "500")  # fmt: skip
    assert result.returncode == 2
    message = result.stderr
    assert "no exact answer for task plan 'P'" in message
    assert "--max-states" in message and "--method monte-carlo" in message
    assert "states" in message and "Traceback" not in message


def test_auto_falls_back_to_monte_carlo_and_agrees_with_the_exact_chain(tmp_path: Path) -> None:
    spec = load_spec(_inner(tmp_path))
    small = EvaluationOptions(semantics="concurrent", max_states=500, precision=2e-3)
    answer = evaluate_spec(spec, options=small).plans[0].concurrent[0]
    exact = evaluate_spec(spec, options=CONCURRENT).plans[0].concurrent[0]
    assert answer.method == "monte-carlo" and exact.method == "exact"
    assert exact.solver == "segmented"  # its inner part is a product chain of its own
    low, high = answer.apr_ci
    assert low <= exact.apr <= high
    with pytest.raises(ExactUnavailable, match="max_states"):
        evaluate_spec(spec, options=EvaluationOptions(semantics="concurrent", max_states=500,
                                                      method="exact"))  # fmt: skip


def test_gamma_and_mixed_times_are_answered_by_monte_carlo_only() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    chosen = select_variant(spec, "R2", {})
    net = chosen.timed_network(0.5)
    gamma = EvaluationOptions(semantics="concurrent", distribution="gamma", precision=5e-3)
    assert answer_variant(net, gamma).method == "monte-carlo"
    with pytest.raises(ExactUnavailable, match="gamma"):
        answer_variant(net, EvaluationOptions(semantics="concurrent", distribution="gamma",
                                              method="exact"))  # fmt: skip
    mixed_cv = net.cv.copy()
    mixed_cv[0] = 0.0
    mixed = type(net)(**{**net.__dict__, "cv": mixed_cv})
    answer = answer_variant(mixed, EvaluationOptions(semantics="concurrent", precision=5e-3))
    assert answer.method == "monte-carlo" and "phase-type" in answer.detail


def test_streams_depend_on_the_process_not_on_its_name() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    net = select_variant(spec, "R2", {}).timed_network(0.5)
    other = type(net)(**{**net.__dict__, "time": net.time * 1.01})
    assert (
        network_seed(7, net).generate_state(4).tolist()
        == network_seed(7, type(net)(**net.__dict__)).generate_state(4).tolist()
    )
    assert (
        network_seed(7, net).generate_state(4).tolist()
        != network_seed(7, other).generate_state(4).tolist()
    )


def test_a_sweep_answers_each_variant_once(monkeypatch: pytest.MonkeyPatch) -> None:
    import collabassess.engine.methods as engine  # the evaluation looks it up there per run

    calls: list[int] = []
    real = engine.answer_variant

    def counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(engine, "answer_variant", counted)
    spec = load_spec(SPECS / "pih.yaml")
    evaluation = sweep_spec(spec, ["RD-T1"], options=CONCURRENT, top=3, chunk=4)
    assert len(calls) == 8  # eight variants, each answered once (the three shown reused)
    assert len(evaluation.plans[0].concurrent) == 3
    assert all(a.solver == "segmented" for a in evaluation.plans[0].concurrent)


def test_the_text_output_says_which_number_is_the_answer() -> None:
    result = run_cli("evaluate", str(SPECS / "rrc-internal.yaml"), "--semantics", "concurrent",
                     "--method", "monte-carlo", "--precision", "0.005", "--monte-carlo", "5000",
                     "-q")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "the APR above is this Monte Carlo estimate" in result.stdout
    assert "cross-check, Monte Carlo beside the answer" in result.stdout
    assert math.isfinite(float(result.stdout.split("APR = ")[1].split()[0]))


def test_a_thesis_answer_s_monte_carlo_says_it_simulates_the_concurrent_semantics() -> None:
    """Beside the thesis APR, the cross-check is of the other semantics: it says so."""
    spec = str(SPECS / "rrc-internal.yaml")
    text = run_cli("evaluate", spec, "--monte-carlo", "2000", "-q").stdout
    assert "cross-check, Monte Carlo of the concurrent semantics (lanes at once" in text
    markdown = run_cli("evaluate", spec, "--monte-carlo", "2000", "-q", "-f", "markdown").stdout
    assert "Cross-check, Monte Carlo of the concurrent semantics (lanes at once" in markdown


@pytest.mark.parametrize("cv", [0.3, 0.81, 1.0, 2.0])
def test_the_phase_type_sampler_draws_the_fit_the_exact_methods_solve(cv: float) -> None:
    from scipy.linalg import expm
    from scipy.stats import kstest, poisson

    from collabassess.markov.montecarlo import draw_times
    from collabassess.markov.phasetype import fit_two_moments

    fit = fit_two_moments(2.0, cv)
    generator = fit.subgenerator()
    start = np.zeros(fit.phase_count)
    start[0] = 1.0
    sample = draw_times(np.random.default_rng(11), 2.0, cv, 4000, "phase-type")
    # The fit's CDF by uniformization: P(T > t) = sum_k Poisson(k; rate t) start P^k 1, with
    # P = I + G / rate, truncated where the Poisson tail is below 1e-20 (4000 matrix
    # exponentials, one a point, took a minute).
    rate = float(np.max(-np.diag(generator)))
    jump = np.eye(fit.phase_count) + generator / rate
    reach = rate * float(sample.max())
    steps = int(np.ceil(reach + 10 * np.sqrt(reach) + 20))
    survival = np.empty(steps)
    state = start.copy()
    for i in range(steps):
        survival[i] = state.sum()
        state = state @ jump

    def cdf(t: np.ndarray) -> np.ndarray:
        weights = poisson.pmf(np.arange(steps)[None, :], rate * np.atleast_1d(t)[:, None])
        return np.asarray(1.0 - weights @ survival)

    # The same CDF by the matrix exponential, at a few points.
    for x in np.quantile(sample, [0.01, 0.25, 0.5, 0.9, 0.999]):
        exact = 1.0 - start @ expm(generator * x) @ np.ones(fit.phase_count)
        assert cdf(np.array([x]))[0] == pytest.approx(exact, rel=1e-10, abs=1e-14)
    assert kstest(sample, cdf).pvalue > 0.001
