"""The decision, not just the rate: parts in a horizon and where the time goes, per variant.

For each evaluated variant this asks :mod:`collabassess.markov.transient` for
the products in a horizon and :mod:`collabassess.markov.shares` for the time
shares, the OEE split and the busy share of every lane executor and of every
person that robot actions are bonded to: under the thesis semantics from the
chain parameters on the evaluation, under the concurrent one from the
variant's concurrent chain (its generator, with the product transitions marked).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.concurrent import solve_variant, variant_seed
from collabassess.engine.evaluate import Evaluation, PlanEvaluation, variant_network
from collabassess.exception import AnalysisError, ChainError, StateSpaceTooLarge
from collabassess.levels import variant_label
from collabassess.markov.chain import ChainParameters
from collabassess.markov.concurrent import ConcurrentChain
from collabassess.markov.montecarlo import DEFAULT_SHIFTS, TimedNetwork, simulate_shifts
from collabassess.markov.phasetype import fit_two_moments
from collabassess.markov.shares import (
    busy_shares,
    concurrent_busy_shares,
    concurrent_oee_split,
    concurrent_time_shares,
    oee_split,
    time_shares,
)
from collabassess.markov.transient import (
    DEFAULT_TRUNCATION,
    CountingChain,
    Start,
    chain_parts_in_horizon,
    check_horizon_request,
    concurrent_counting_chain,
    parts_in_horizon,
    with_phase_type,
)
from collabassess.results import (
    AgentShare,
    ExperimentResult,
    OeeSplit,
    PartsInHorizon,
    TimeShares,
    VariantDecision,
)
from collabassess.taskspec.models import SpecModel

__all__ = [
    "DecisionRequest",
    "agent_shares",
    "evaluation_decisions",
    "experiment_decision",
    "variant_decision",
]


@dataclass(frozen=True)
class DecisionRequest:
    """What to compute: a horizon (s) with its start and target, and/or the time shares."""

    horizon: float | None = None
    start: Start = "cold"
    target: int | None = None
    shares: bool = False
    truncation: float = DEFAULT_TRUNCATION


def _params(plan: PlanEvaluation, row: int) -> ChainParameters:
    group, k = plan.group_of(row)
    return ChainParameters.of(
        group.tau[k], group.r[k], float(group.setup_time[k]), float(group.troubleshooting_time[k])
    )


def _executor_name(plan: PlanEvaluation, lane: str) -> str:
    executor = plan.resolved.executors.get(lane)
    if executor is None:
        return lane
    return f"{executor.agent}.{executor.manipulator}" if executor.manipulator else executor.agent


def _owners(model: SpecModel, plan: PlanEvaluation, row: int) -> dict[str, list[str]]:
    """The actions of each lane executor and of each person robot actions are bonded to."""
    group, _ = plan.group_of(row)
    owners: dict[str, list[str]] = {}
    for lane, sequence in group.reduction.structure.lanes:
        owners.setdefault(_executor_name(plan, lane), []).extend(sequence)
    for segment in group.reduction.segments:
        for action in segment.actions:
            bonded = model.actions[action].bonded_to
            if bonded:
                owners.setdefault(bonded, []).append(action)
    return owners


def agent_shares(model: SpecModel, plan: PlanEvaluation, row: int) -> dict[str, AgentShare]:
    """Busy and idle share of each lane executor and each bonded person of variant ``row``.

    A lane's time in sub-plan j is the sum of its actions' mean times there (a
    joint action counts in each of its lanes); a person's, the sum of the robot
    actions bonded to them.  Setup and troubleshooting are nobody's.
    """
    group, k = plan.group_of(row)
    where = {a: j for j, seg in enumerate(group.reduction.segments) for a in seg.actions}
    owners = _owners(model, plan, row)
    times = np.zeros((len(owners), group.subplan_count))
    for i, owned in enumerate(owners.values()):
        for action in owned:
            if action in where:
                times[i, where[action]] += float(group.action_times[action][k])
    shares = busy_shares(_params(plan, row), times)
    return dict(zip(owners, shares, strict=True))


def _simulated_horizon(
    net: TimedNetwork, plan: PlanEvaluation, row: int, request: DecisionRequest, why: str
) -> PartsInHorizon:
    """N(T) from a cold start by simulated shifts, for a chain that cannot be solved (``why``).

    The mean, sd and P(N(T) >= n) are those of :data:`DEFAULT_SHIFTS` shifts; the time
    to the first product is E[setup] + mu and the renewal limits T / mu + (s^2 + mu^2) /
    (2 mu^2) - E[X1] / mu and sqrt(T s^2 / mu^3) (X1 = setup + cycle, the first interval
    of the delayed renewal process), with mu and s^2 the mean and variance of the
    simulated product cycles.
    """
    assert request.horizon is not None
    seconds, options = request.horizon, plan.options
    check_horizon_request(seconds, request.start, request.target)
    rng = np.random.default_rng(variant_seed(options.seed, plan.plan_id, plan.variant_dict(row)))
    counts, cycles = simulate_shifts(net, seconds, DEFAULT_SHIFTS, rng, options.distribution)
    mu, var = float(cycles.mean()), float(cycles.var(ddof=1)) if cycles.size > 1 else 0.0
    first, sd = net.setup_time + mu, float(counts.std(ddof=1))
    return PartsInHorizon(
        seconds=seconds,
        start="cold",
        expected=float(counts.mean()),
        sd=sd,
        target=request.target,
        p_at_least=None if request.target is None else float(np.mean(counts >= request.target)),
        first_product_time=first,
        method=(
            f"Monte Carlo: {DEFAULT_SHIFTS:,} simulated shifts (seed {options.seed}; {why}), "
            f"standard error of the mean {sd / math.sqrt(DEFAULT_SHIFTS):.3g}"
        ),
        steps=0,
        neglected=math.nan,
        renewal_expected=seconds / mu + (var + mu**2) / (2 * mu**2) - first / mu,
        renewal_sd=math.sqrt(seconds * var / mu**3),
    )


@dataclass(frozen=True)
class _ChainUnavailable:
    """Why a variant's exact chain is not at hand: for the refusal, and for the method."""

    problem: str  # "the variant's exact chain, which <problem>"
    why: str  # "Monte Carlo: ... simulated shifts (seed s; <why>)"
    error: type[ChainError]
    parameter: str


def _without_chain(
    net: TimedNetwork,
    plan: PlanEvaluation,
    row: int,
    request: DecisionRequest,
    unavailable: _ChainUnavailable,
) -> PartsInHorizon:
    """The shift simulated from a cold start; time shares or a steady start refused."""
    if request.shares or request.start == "steady":
        asked = "time shares" if request.shares else "a horizon from a steady start"
        label = variant_label(plan.plan_id, plan.variant_dict(row))
        raise unavailable.error(
            f"{label}: {asked} under the concurrent semantics come from the variant's exact "
            f"chain, which {unavailable.problem}, or use semantics='thesis' for these figures"
            + ("" if request.shares else " (from a cold start it is simulated)"),
            parameter=unavailable.parameter,
        )
    return _simulated_horizon(net, plan, row, request, unavailable.why)


def _no_phase_type_chain(net: TimedNetwork, distribution: str) -> _ChainUnavailable | None:
    """Why no phase-type chain holds the times the APR used (None: one does).

    A deterministic time has no phase-type fit (the APR is exact by parts); gamma,
    lognormal or deterministic times of a Monte Carlo are other times than the
    chain's.  Either way the figures that need the chain itself are simulated (a
    horizon) or refused.
    """
    timed = zip(net.actions, net.cv, net.time, strict=True)
    fixed = next((a for a, cv, t in timed if cv <= 0 < t), None)
    if fixed is not None:
        return _ChainUnavailable(
            f"cannot hold the cv 0 (a deterministic time) of {fixed!r}; give the actions a "
            "cv > 0 (a small one, such as 0.05, is close to fixed times)",
            f"{fixed!r} has a deterministic time, which the chain cannot hold",
            ChainError,
            "cv",
        )
    if distribution != "phase-type":
        return _ChainUnavailable(
            f"holds phase-type times, not the {distribution} ones the APR used; use "
            "distribution='phase-type'",
            f"{distribution} times, which the chain cannot hold",
            ChainError,
            "distribution",
        )
    return None


def _with_setup_and_troubleshooting_laws(
    net: TimedNetwork, chain: ConcurrentChain, pi: NDArray[np.float64], max_states: int
) -> tuple[CountingChain, NDArray[np.float64]] | None:
    """The counting chain with setup and troubleshooting at their own cv (None: not holdable).

    The concurrent chain holds each of them in one exponential state: right for
    the APR and the shares, which depend on their means only, but the count in
    a horizon depends on their spread too.  Each one whose cv is not 1 gets its
    two-moment Coxian fit in place of its state (``with_phase_type``).  A cv of 0
    has no fit, and one so small that its fit needs more phases than
    ``max_states`` is not built: None, and the horizon is simulated.
    """
    counting = concurrent_counting_chain(chain)
    for state, mean, cv in (
        (chain.setup_state, net.setup_time, net.setup_cv),
        (chain.troubleshooting_state, net.troubleshooting_time, net.troubleshooting_cv),
    ):
        if mean <= 0 or cv == 1.0:
            continue
        if cv <= 0:
            return None
        try:
            law = fit_two_moments(mean, cv, max_phases=max_states)
        except StateSpaceTooLarge:  # a cv so small its fit has more phases than states allowed
            return None
        counting, pi = with_phase_type(counting, pi, state, law)
    return counting, pi


def _concurrent_decision(
    model: SpecModel, plan: PlanEvaluation, row: int, request: DecisionRequest
) -> tuple[PartsInHorizon | None, TimeShares | None, OeeSplit | None, dict[str, AgentShare] | None]:
    """The figures of variant ``row`` from its concurrent chain (built again here)."""
    group, k = plan.group_of(row)
    net = variant_network(plan, group, k, model)
    unavailable = _no_phase_type_chain(net, plan.options.distribution)
    solved = None
    if unavailable is None:
        try:
            solved = solve_variant(net, plan.options.max_states)
        except StateSpaceTooLarge:
            states = f"{plan.options.max_states:,}"
            unavailable = _ChainUnavailable(
                f"has more than {states} states; raise max_states, give the actions larger "
                "cvs (fewer phases)",
                f"the chain has more than {states} states",
                StateSpaceTooLarge,
                "max_states",
            )
    if unavailable is not None:  # outside the handler: a refusal is not "during" that error
        return _without_chain(net, plan, row, request, unavailable), None, None, None
    assert solved is not None
    pi = solved.solution.stationary
    horizon = shares = oee = agents = None
    if request.horizon is not None:
        timed = _with_setup_and_troubleshooting_laws(net, solved.chain, pi, plan.options.max_states)
        if timed is None:
            why = "a setup or troubleshooting time too narrow for the chain (cv 0, or many phases)"
            horizon = _simulated_horizon(net, plan, row, request, why)
        else:
            horizon = chain_parts_in_horizon(
                timed[0], timed[1], request.horizon, request.start, request.target,
                eps=request.truncation,
            )  # fmt: skip
    if request.shares:
        shares = concurrent_time_shares(solved.chain, pi)
        oee = concurrent_oee_split(solved.solution.apr, shares)
        owners = _owners(model, plan, row)
        index = {a: i for i, a in enumerate(net.actions)}
        owned = [[index[a] for a in actions if a in index] for actions in owners.values()]
        agents = dict(zip(owners, concurrent_busy_shares(solved.chain, pi, owned), strict=True))
    return horizon, shares, oee, agents


def variant_decision(
    model: SpecModel, plan: PlanEvaluation, row: int, request: DecisionRequest
) -> VariantDecision:
    """The horizon and/or the shares of variant ``row`` of an evaluated plan.

    Under the thesis semantics from the chain of sub-plans (closed forms); under the
    concurrent one from the variant's concurrent chain, built again (exact for
    phase-type times: its states must stay within ``max_states``).

    Raises
    ------
    ChainError
        A bad horizon, start or target; under the concurrent semantics a chain
        with more states than ``max_states`` or an action with cv 0.
    """
    variant = plan.variant_dict(row)
    label = variant_label(plan.plan_id, variant)
    if plan.options.semantics != "thesis":
        figures = _concurrent_decision(model, plan, row, request)
        return VariantDecision(plan.plan_id, variant, label, *figures)
    params = _params(plan, row)
    horizon = None
    if request.horizon is not None:
        horizon = parts_in_horizon(
            params, request.horizon, request.start, request.target, eps=request.truncation
        )
    shares = oee = agents = None
    if request.shares:
        shares = time_shares(params)
        oee = oee_split(params, shares)
        agents = agent_shares(model, plan, row)
    return VariantDecision(plan.plan_id, variant, label, horizon, shares, oee, agents)


def evaluation_decisions(
    evaluation: Evaluation, request: DecisionRequest
) -> Iterator[VariantDecision]:
    """Every variant of every plan, in the order of the evaluation's results."""
    for plan in evaluation.plans:
        for row in range(len(plan.variants)):
            yield variant_decision(evaluation.spec.model, plan, row, request)


def experiment_decision(experiment: ExperimentResult, request: DecisionRequest) -> VariantDecision:
    """The horizon and/or the shares of a measured experiment, from its measured information.

    The thesis chain of the experiment's equivalent sub-plans, with their
    measured times tau_j and success rates r_j and the measured setup and
    troubleshooting times: the same chain as its APR, so E[N(T)] / T tends to
    that APR.  The figures are point estimates (the bootstrap interval is the
    APR's only); no agent shares (``agents`` is None): the data give each
    action's mean time, not who waited for whom.

    Raises
    ------
    AnalysisError
        The experiment was measured under the concurrent semantics (its
        sub-plan columns are the thesis structure's, not its chain).
    ChainError
        A bad horizon, start or target.

    Examples
    --------
    >>> from collabassess.api import load
    >>> from collabassess.data.experiments import measure_experiments
    >>> spec = load("tests/fixtures/trials/one-check.yaml")
    >>> study = measure_experiments(spec, "tests/fixtures/trials/runs.csv")
    >>> decision = experiment_decision(study.experiments[0], DecisionRequest(shares=True))
    >>> s = decision.time_shares
    >>> round(s.setup + s.troubleshooting + s.productive + s.wasted, 12), decision.agents
    (1.0, None)
    """
    if experiment.semantics != "thesis":
        raise AnalysisError(
            f"experiment {experiment.experiment!r} was measured under the "
            f"{experiment.semantics} semantics: parts in a horizon and time shares of measured "
            "experiments come from the thesis chain of their measured information; use "
            "semantics='thesis' for these figures",
            parameter="semantics",
        )
    params = ChainParameters.of(
        np.array([sp.time for sp in experiment.subplans]),
        np.array([sp.success for sp in experiment.subplans]),
        experiment.setup_time,
        experiment.troubleshooting_time,
    )
    horizon = None
    if request.horizon is not None:
        horizon = parts_in_horizon(
            params, request.horizon, request.start, request.target, eps=request.truncation
        )
    shares = oee = None
    if request.shares:
        shares = time_shares(params)
        oee = oee_split(params, shares)
    label = f"{experiment.experiment} ({variant_label(experiment.task_plan, experiment.variant)})"
    return VariantDecision(
        experiment.task_plan, experiment.variant, label, horizon, shares, oee, None
    )
