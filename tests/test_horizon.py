"""Parts in a horizon and where the time goes: Storm, Monte Carlo, closed forms, limits, CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from collabassess.engine.check import load_spec
from collabassess.engine.decision import DecisionRequest, evaluation_decisions
from collabassess.engine.evaluate import evaluate_spec
from collabassess.export.prism import prism_model
from collabassess.markov.chain import ChainParameters, apr_closed_form, stationary_closed_form
from collabassess.markov.shares import busy_shares, oee_split, time_shares
from collabassess.markov.transient import (
    Start,
    count_distribution,
    first_passage_moments,
    first_product_time,
    parts_in_horizon,
    renewal_moments,
)
from collabassess.resources import bundled_specs
from collabassess.units import parse_duration
from tests.conftest import ROOT, SPECS, run_cli

HOUR = 3600.0


def random_params(rng: np.random.Generator, m_max: int = 8) -> ChainParameters:
    m = int(rng.integers(1, m_max + 1))
    r = rng.uniform(0.5, 1.0, m)
    if rng.random() < 0.3:
        r[-1] = 1.0
    return ChainParameters.of(rng.uniform(0.5, 15, m), r, rng.uniform(0.2, 3), rng.uniform(1, 10))


# ---------------------------------------------------------------- Storm oracles


def _storm_check(text: str, query: str, tmp: Path) -> float:
    pytest.importorskip("stormpy", reason="stormpy is part of the test extras")
    import stormpy
    import stormpy.environments

    path = tmp / "model.prism"
    path.write_text(text)
    program = stormpy.parse_prism_program(str(path), prism_compatibility=True)
    properties = stormpy.parse_properties(query, program)
    model = stormpy.build_model(program, properties)
    env = stormpy.environments.Environment()
    env.solver().native().precision = stormpy.Rational("1/1000000000000")
    result = stormpy.model_checking(model, properties[0], environment=env)
    return float(result.get_value(model.initial_states[0]))


def storm_expected_products(p: ChainParameters, seconds: float, tmp: Path) -> float:
    """R{"products"}=? [C<=T] on the exported model: the state reward r_m / tau_m in Sm."""
    text = prism_model(p.tau, p.r, p.setup_time, p.troubleshooting_time)
    return _storm_check(text, f'R{{"products"}}=? [ C<={seconds!r} ]', tmp)


def first_product_model(p: ChainParameters) -> str:
    """The exported chain with the good completion of Sm sent to an absorbing state."""
    m = len(p.tau)
    text = prism_model(p.tau, p.r, p.setup_time, p.troubleshooting_time)
    rate, good = float(1 / p.tau[-1]), float(p.r[-1])
    branches = [f"{good * rate!r} : (s'={m + 2})"]
    if good < 1:
        branches.append(f"{(1 - good) * rate!r} : (s'=1)")
    text = text.replace(
        f"  [] s={m} -> {rate!r} : (s'=1);", f"  [] s={m} -> {' + '.join(branches)};"
    )
    text = text.replace(f"s : [0..{m + 1}]", f"s : [0..{m + 2}]")
    return text.replace('label "setup"', f'label "product" = s={m + 2};\nlabel "setup"')


@pytest.mark.parametrize("path", bundled_specs(), ids=lambda p: p.name)
def test_expected_products_equal_storm_on_bundled_variants(path: Path, tmp_path: Path) -> None:
    spec = load_spec(path)
    for plan in evaluate_spec(spec).plans:
        for row in range(0, len(plan.variants), 3):
            group, k = plan.group_of(row)
            p = ChainParameters.of(
                group.tau[k], group.r[k], group.setup_time[k], group.troubleshooting_time[k]
            )
            for seconds in (60.0, 8 * HOUR):
                ours = parts_in_horizon(p, seconds).expected
                storm = storm_expected_products(p, seconds, tmp_path)
                assert ours == pytest.approx(storm, rel=1e-6), (plan.plan_id, row, seconds)


def test_expected_products_equal_storm_on_random_chains(tmp_path: Path) -> None:
    rng = np.random.default_rng(1217)
    for _ in range(25):
        p = random_params(rng)
        seconds = float(10 ** rng.uniform(0.5, 4))
        ours = parts_in_horizon(p, seconds).expected
        assert ours == pytest.approx(storm_expected_products(p, seconds, tmp_path), rel=1e-6)


def test_first_product_time_equals_storm_expected_time(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    for _ in range(15):
        p = random_params(rng)
        storm = _storm_check(first_product_model(p), 'T=? [ F "product" ]', tmp_path)
        assert first_product_time(p, "cold") == pytest.approx(storm, rel=1e-9)


# ---------------------------------------------------------------- closed forms and limits


def test_first_product_time_closed_form_for_one_subplan() -> None:
    # m = 1: setup t0, then attempts of mean tau, each good with r: t0 + tau / r.
    for tau, r, t0 in ((4.0, 0.8, 0.5), (1.0, 1.0, 2.0), (10.0, 0.05, 0.1)):
        p = ChainParameters.of([tau], [r], t0, 7.0)
        assert first_product_time(p, "cold") == pytest.approx(t0 + tau / r, rel=1e-13)
        moments = renewal_moments(p)
        assert moments.mean == pytest.approx(tau / r, rel=1e-13)
        # X is geometric(r) many Exp(tau): exponential with mean tau / r, so sigma = mu.
        assert moments.variance == pytest.approx((tau / r) ** 2, rel=1e-12)


def test_renewal_moments_closed_form_equal_first_passage_solve() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        p = random_params(rng, 12)
        moments = renewal_moments(p)
        h, second = first_passage_moments(p)
        apr = float(apr_closed_form(p.tau, p.r, p.setup_time, p.troubleshooting_time))
        assert moments.mean == pytest.approx(1 / apr, rel=1e-12)
        assert moments.mean == pytest.approx(h[1], rel=1e-10)  # a product leaves into S1
        assert moments.variance + moments.mean**2 == pytest.approx(second[1], rel=1e-10)
        # From steady state the wait is the forward recurrence time E[X^2] / (2 mu).
        steady = float(stationary_closed_form(p) @ h)
        assert moments.first_steady == pytest.approx(steady, rel=1e-10)


def test_steady_start_expects_exactly_apr_times_t() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = random_params(rng)
        apr = float(apr_closed_form(p.tau, p.r, p.setup_time, p.troubleshooting_time))
        seconds = float(10 ** rng.uniform(0, 4))
        assert parts_in_horizon(p, seconds, "steady").expected == pytest.approx(
            apr * seconds, rel=1e-10
        )


def test_exact_values_approach_the_renewal_limits() -> None:
    p = ChainParameters.of([3.1, 10.25, 8.21, 1.8], [0.995, 1.0, 0.99, 1.0], 0.5, 5.0)
    gaps = []
    for seconds in (1e3, 1e4, 1e5):
        h = parts_in_horizon(p, seconds, method="exact")
        gaps.append(
            (abs(h.expected - h.renewal_expected) / h.expected, abs(h.sd - h.renewal_sd) / h.sd)
        )
    # E[N]: the renewal constant makes the gap vanish (exponentially, for a phase-type X).
    assert gaps[-1][0] < 1e-9
    # sd: Var is off by O(1), so the relative gap shrinks like 1/T: x10 in T, about /10.
    assert gaps[1][1] < gaps[0][1] / 5 and gaps[2][1] < gaps[1][1] / 5
    assert gaps[2][1] < 1e-3


def test_switch_to_renewal_limit_beyond_the_step_limit() -> None:
    p = ChainParameters.of([0.01, 0.02], [0.99, 1.0], 0.01, 1.0)
    h = parts_in_horizon(p, 30 * 24 * HOUR, target=10)
    assert h.method.startswith("renewal limit") and h.steps == 0
    assert h.expected == pytest.approx(h.renewal_expected) and h.p_at_least == 1.0


def test_distribution_sums_to_one_and_neglects_at_most_the_bound() -> None:
    rng = np.random.default_rng(8)
    for _ in range(20):
        p = random_params(rng)
        seconds = float(10 ** rng.uniform(0, 4.5))
        dist = count_distribution(p, seconds, "cold")
        assert dist.poisson_neglected <= 1e-12 and dist.count_neglected <= 1e-12
        assert dist.probabilities.sum() == pytest.approx(1.0, abs=1e-11)
        assert np.all(dist.probabilities >= 0)


def test_no_product_ever() -> None:
    p = ChainParameters.of([2.0, 3.0], [0.0, 1.0], 1.0, 1.0)
    h = parts_in_horizon(p, HOUR, target=1)
    assert h.expected == 0.0 and h.sd == 0.0 and h.p_at_least == 0.0
    assert h.first_product_time == math.inf


# ---------------------------------------------------------------- Monte Carlo


def simulate_counts(
    p: ChainParameters,
    seconds: float,
    runs: int,
    start: str,
    seed: int,
    *,
    first_only: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """N(T) and the first product time (inf if none) of ``runs`` simulated paths of the chain."""
    rng = np.random.default_rng(seed)
    m = len(p.tau)
    s = m + 2
    rates = np.concatenate([[1 / p.setup_time], 1 / p.tau, [1 / p.troubleshooting_time]])
    jumps = np.zeros((s, s + 1))  # column s: a good product, then S1
    jumps[0, 1] = 1.0
    for j in range(1, m):
        jumps[j, j + 1], jumps[j, s - 1] = p.r[j - 1], 1 - p.r[j - 1]
    jumps[m, 1] += 1 - p.r[-1]
    jumps[m, s] = p.r[-1]
    jumps[s - 1, 0] = 1.0
    cumulative = np.cumsum(jumps, axis=1)
    if start == "cold":
        state = np.zeros(runs, dtype=int)
    else:
        state = rng.choice(s, size=runs, p=stationary_closed_form(p))
    clock, count = np.zeros(runs), np.zeros(runs, dtype=int)
    first = np.full(runs, np.inf)
    alive = np.ones(runs, dtype=bool)
    while alive.any():
        idx = np.flatnonzero(alive)
        clock[idx] += rng.exponential(1 / rates[state[idx]])
        done = clock[idx] > seconds
        alive[idx[done]] = False
        idx = idx[~done]
        u = rng.random(len(idx))
        nxt = (u[:, None] > cumulative[state[idx]]).sum(axis=1)
        nxt = np.minimum(nxt, s)
        good = nxt == s
        count[idx[good]] += 1
        first[idx[good]] = np.minimum(first[idx[good]], clock[idx[good]])
        if first_only:
            alive[idx[good]] = False
        state[idx] = np.where(good, 1, nxt)
    return count, first


@pytest.mark.parametrize("start", ["cold", "steady"])
def test_monte_carlo_contains_mean_sd_and_tail(start: str) -> None:
    p = ChainParameters.of([2.0, 5.0, 3.0], [0.9, 0.8, 0.95], 1.5, 6.0)
    seconds, runs = 400.0, 20_000
    counts, _ = simulate_counts(p, seconds, runs, start, seed=2026)
    start_at: Start = "cold" if start == "cold" else "steady"
    h = parts_in_horizon(p, seconds, start_at, target=round(float(counts.mean())))
    z = 4.0
    assert abs(counts.mean() - h.expected) < z * counts.std() / math.sqrt(runs)
    # sd: the sample variance's standard error from the fourth central moment.
    c = counts - counts.mean()
    var_se = math.sqrt((np.mean(c**4) - np.mean(c**2) ** 2) / runs)
    assert abs(counts.var() - h.sd**2) < z * var_se
    assert h.target is not None and h.p_at_least is not None
    share = float(np.mean(counts >= h.target))
    assert abs(share - h.p_at_least) < z * math.sqrt(h.p_at_least * (1 - h.p_at_least) / runs)


def test_monte_carlo_first_product_time() -> None:
    p = ChainParameters.of([2.0, 5.0, 3.0], [0.9, 0.8, 0.95], 1.5, 6.0)
    _, first = simulate_counts(p, 1e6, 20_000, "cold", seed=7, first_only=True)
    assert np.isfinite(first).all()
    expected = first_product_time(p, "cold")
    assert abs(first.mean() - expected) < 4 * first.std() / math.sqrt(len(first))


# ---------------------------------------------------------------- time shares, OEE, agents


def simulate_attempts(
    p: ChainParameters, lane_times: np.ndarray, attempts: int, seed: int
) -> dict[str, float]:
    """Shares of time from simulated attempts (exponential times; lanes busy for their mean)."""
    rng = np.random.default_rng(seed)
    m = len(p.tau)
    durations = rng.exponential(p.tau, size=(attempts, m))
    passed = rng.random((attempts, m)) < p.r
    reached = np.ones((attempts, m), dtype=bool)
    reached[:, 1:] = np.cumprod(passed[:, :-1], axis=1).astype(bool)
    failed_early = ~passed[:, :-1].all(axis=1) if m > 1 else np.zeros(attempts, dtype=bool)
    good = passed.all(axis=1)
    work = (durations * reached).sum(axis=1)
    setup = np.where(failed_early, rng.exponential(p.setup_time, attempts), 0.0)
    trouble = np.where(failed_early, rng.exponential(p.troubleshooting_time, attempts), 0.0)
    total = work.sum() + setup.sum() + trouble.sum()
    lanes = (reached.astype(float) @ lane_times.T).sum(axis=0) / total
    return {
        "setup": setup.sum() / total,
        "troubleshooting": trouble.sum() / total,
        "productive": work[good].sum() / total,
        "wasted": work[~good].sum() / total,
        **{f"lane{i}": float(v) for i, v in enumerate(lanes)},
    }


def test_time_shares_sum_to_one_and_match_monte_carlo() -> None:
    p = ChainParameters.of([2.0, 5.0, 3.0], [0.9, 0.8, 0.95], 1.5, 6.0)
    lanes = np.array([[2.0, 1.0, 3.0], [0.5, 5.0, 0.0]])
    shares = time_shares(p)
    total = shares.setup + shares.troubleshooting + shares.productive + shares.wasted
    assert total == pytest.approx(1.0, abs=1e-15)
    mc = simulate_attempts(p, lanes, 400_000, seed=99)
    for key in ("setup", "troubleshooting", "productive", "wasted"):
        assert getattr(shares, key) == pytest.approx(mc[key], abs=3e-3), key
    busy = busy_shares(p, lanes)
    for i, agent in enumerate(busy):
        assert agent.busy == pytest.approx(mc[f"lane{i}"], abs=3e-3)
        assert agent.busy + agent.idle == 1.0


def test_oee_split_multiplies_to_apr_over_ideal_rate() -> None:
    rng = np.random.default_rng(17)
    for _ in range(200):
        p = random_params(rng, 12)
        o = oee_split(p)
        apr = float(apr_closed_form(p.tau, p.r, p.setup_time, p.troubleshooting_time))
        assert o.availability * o.performance * o.quality == pytest.approx(
            apr / o.ideal_rate, rel=1e-12
        )
        assert o.oee == pytest.approx(apr * p.tau.sum(), rel=1e-14)
        # Good attempts run at the nominal times: the thesis chain has no speed loss.
        assert o.performance == pytest.approx(1.0, rel=1e-12)


def test_wasted_share_keeps_precision_near_certainty() -> None:
    p = ChainParameters.of([1.0, 1.0], [1 - 1e-12, 1.0], 1.0, 1.0)
    shares = time_shares(p)
    # pi_1 ~ 1/2 belongs to attempts that fail with 1e-12: wasted ~ 0.5e-12, not 0 or noise.
    assert shares.wasted == pytest.approx(0.5e-12, rel=1e-6)


def test_person_idle_share_in_the_hrc_plan() -> None:
    spec = load_spec(SPECS / "hrc-direct.yaml")
    evaluation = evaluate_spec(spec)
    (decision,) = evaluation_decisions(evaluation, DecisionRequest(shares=True))
    assert decision.agents is not None and set(decision.agents) == {"R1.arm", "H1"}
    plan = evaluation.plans[0]
    group, _ = plan.group_of(0)
    p = ChainParameters.of(
        group.tau[0], group.r[0], group.setup_time[0], group.troubleshooting_time[0]
    )
    reach = np.concatenate([[1.0], np.cumprod(p.r[:-1])])
    person = {"H_1": 0, "H_4": 0, "H_5": 1, "H_8": 1, "H_9": 1}  # sub-plan of each action
    times = {"H_1": 1.8, "H_4": 1.5, "H_5": 3.0, "H_8": 1.2, "H_9": 0.9}
    from collabassess.markov.chain import attempt_time

    busy = sum(reach[j] * times[a] for a, j in person.items()) / float(
        attempt_time(p.tau, p.r, p.setup_time, p.troubleshooting_time)
    )
    assert decision.agents["H1"].busy == pytest.approx(busy, rel=1e-12)
    assert 0 < decision.agents["H1"].idle < 1


# ---------------------------------------------------------------- CLI and docs


def test_parse_duration() -> None:
    assert parse_duration("8h") == 28800.0 and parse_duration("90min") == 5400.0
    assert parse_duration("45s") == 45.0 and parse_duration("3600") == 3600.0
    for bad in ("0", "-1h", "8 days", "inf", "", "1e400s"):
        with pytest.raises(ValueError):
            parse_duration(bad)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--horizon", "0h"], "finite and > 0"),
        (["--horizon", "8d"], "not a duration"),
        (["--target", "3"], "--target needs --horizon"),
        (["--from", "steady"], "--from needs --horizon"),
        (["--horizon", "1h", "--target", "-1"], "--target must be"),
        (["--shares", "-f", "parquet", "-o", "x.parquet"], "use -f csv"),
    ],
)
def test_cli_refuses_bad_decision_flags(args: list[str], message: str, tmp_path: Path) -> None:
    result = run_cli("evaluate", str(SPECS / "hrc-direct.yaml"), "-q", *args, cwd=tmp_path)
    assert result.returncode == 2 and message in result.stderr


def test_cli_json_csv_and_text() -> None:
    spec = str(SPECS / "pih.yaml")
    args = ["-t", "RD-T1", "--variant", "SA=on", "--horizon", "8h", "--target", "1200"]
    result = run_cli("evaluate", spec, "-q", "-f", "json", *args, "--shares")
    assert result.returncode == 0, result.stderr
    (item,) = json.loads(result.stdout)["results"]
    h = item["horizon"]
    assert h["seconds"] == 28800.0 and h["from"] == "cold" and h["p_at_least"]["n"] == 1200
    assert h["method"].startswith("uniformisation (") and "truncation 1e-12" in h["method"]
    assert h["expected"] == pytest.approx(28800 * item["apr"], rel=1e-3)
    assert sum(item["time_shares"].values()) == pytest.approx(1.0, abs=1e-14)
    assert set(item["oee"]) == {"availability", "performance", "quality", "oee", "ideal_rate"}
    assert set(item["agents"]) == {"NEXTAGE.left", "NEXTAGE.right"}
    csv = run_cli("evaluate", spec, "-q", "-f", "csv", *args, "--shares")
    header, row = csv.stdout.splitlines()
    columns = dict(zip(header.split(","), row.split(","), strict=True))
    assert float(columns["horizon_expected"]) == h["expected"]
    assert float(columns["busy_NEXTAGE.left"]) == item["agents"]["NEXTAGE.left"]["busy"]
    text = run_cli("evaluate", spec, "-q", *args)
    assert "Parts in 8 h from cold" in text.stdout and "P(N >= 1200)" in text.stdout


def test_docs_worked_example_is_current() -> None:
    """docs/model.md's worked example: the command and the JSON it shows."""
    doc = (ROOT / "docs" / "model.md").read_text()
    block = doc.split("<!-- horizon-example -->")[1]
    command = block.split("```sh\n")[1].split("\n```")[0].split()
    shown = json.loads(block.split("```json\n")[1].split("\n```")[0])
    assert command[:2] == ["collabassess", "evaluate"]
    result = run_cli(*command[1:], cwd=ROOT)
    assert result.returncode == 0, result.stderr
    (item,) = json.loads(result.stdout)["results"]
    for key, value in shown.items():
        assert _rounded(item[key]) == value, key


def _rounded(value: object) -> object:
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    return value


def test_a_horizon_of_centuries_takes_the_renewal_limit_instead_of_failing() -> None:
    """1e8 h: scipy's Poisson quantile is NaN that far out, which was exit 3; E[N] / T is the APR.

    From a cold start E[N(T)] = T / mu + O(1), so at T = 3.6e11 s the ratio matches the APR
    to about 1e-10 (the O(1) terms over 1e10 products).
    """
    from collabassess.api import load
    from collabassess.engine.decision import DecisionRequest, variant_decision
    from collabassess.engine.evaluate import evaluate_spec

    evaluation = evaluate_spec(load(str(SPECS / "hrc-direct.yaml")))
    plan = evaluation.plans[0]
    seconds = 1e8 * 3600
    decision = variant_decision(evaluation.spec.model, plan, 0, DecisionRequest(horizon=seconds))
    assert decision.horizon is not None
    assert decision.horizon.method.startswith("renewal limit")
    assert decision.horizon.expected / seconds == pytest.approx(float(plan.apr[0]), rel=1e-9)
    done = run_cli("evaluate", str(SPECS / "hrc-direct.yaml"), "--horizon", "1e8h", "-q")
    assert done.returncode == 0, done.stderr


def test_a_horizon_without_a_unit_is_refused_at_the_command_line() -> None:
    """``--horizon 8`` gave 8 s (under one part) to a user who meant 8 h; the unit is asked for.

    The library's ``parse_duration`` still reads a bare number as seconds.
    """
    for bare in ("8", "8.5", "1e4"):
        done = run_cli("evaluate", str(SPECS / "kitting.yaml"), "--horizon", bare)
        assert done.returncode == 2
        assert f"--horizon {bare}: give the unit, e.g. {bare}h for hours" in done.stderr
    assert run_cli("evaluate", str(SPECS / "kitting.yaml"), "--horizon", "8h", "-q").returncode == 0
