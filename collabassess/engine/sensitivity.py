"""What to improve: the exact sensitivities of each variant's APR and NPV, as ranked levers.

Every action that takes time gives a *time* lever (setup and troubleshooting
included); every detection action a *success* lever.  For each, at the
variant's own information (after its strategies' effects):

* ``d_apr`` = dAPR/dt (1/s per s) or dAPR/dr (1/s);
* ``elasticity`` = d ln APR / d ln x (x = t or r): the % change of the APR
  for a 1 % larger x;
* ``gain`` = the % APR gain for a 1 % *improvement*: 1 % less time
  (-elasticity), or 1 % fewer failures, 1 - r down by 1 %
  ((1 - r) dAPR/dr / APR); a check that never fails has nothing to gain;
* ``d_npv`` = dNPV/dx and ``npv_gain`` the NPV gain (currency) of that 1 %
  improvement, with the spec's economics.

Levers are ranked by ``gain`` (``rank_by="npv"``: by ``npv_gain``), best
first.  How the derivatives are found:

* thesis semantics: the closed form, by the chain rule action -> sub-plan ->
  APR (:func:`collabassess.markov.sensitivity.closed_form_derivatives`): a
  time moves its sub-plan's critical path by 1 s per s when the action lies
  on every critical path of it (else by 0: the derivative for shortening
  it), a success rate moves r_j = prod r_k by the product of the others;
* concurrent semantics, a variant answered by its product chain: the adjoint
  of the chain (:func:`collabassess.markov.sensitivity.concurrent_derivatives`),
  the cv of every action held fixed;
* concurrent, answered exactly otherwise (by parts, deterministic times):
  central finite differences of that exact answer (relative step 1e-4); where
  the two one-sided slopes of a time disagree (a kink: parallel lanes of
  deterministic times that tie, so shortening one of them moves the answer
  less than lengthening it), the one-sided slope for shortening, as the
  closed form decides ties;
* concurrent, answered by Monte Carlo: none (the reason is given).

NPV: F = APR M - (C_r + sum (1 - r) C) - sum phi c, so
dF = M dAPR + C_d dr_d - sum_j c_j d phi_j, and dNPV = T A dF (the present
value is linear in F; investments and strategy costs do not move).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.economics.cashflow import EconomicInputs, present_value
from collabassess.engine.concurrent import (
    action_network,
    concurrent_economics,
    phase_network,
    timed_network,
)
from collabassess.engine.evaluate import Evaluation, PlanEvaluation, StructureGroup
from collabassess.engine.methods import LISTED_STATES, answer_variant
from collabassess.engine.rework import check_costs, first_failure_derivative
from collabassess.exception import ChainError
from collabassess.levels import variant_label
from collabassess.markov.chain import ChainParameters, attempt_time
from collabassess.markov.montecarlo import TimedNetwork
from collabassess.markov.sensitivity import (
    ChainParameter,
    closed_form_derivatives,
    concurrent_derivatives,
)
from collabassess.plan.reduce import Segment
from collabassess.taskspec.models import SpecModel

__all__ = [
    "FD_STEP",
    "Lever",
    "VariantSensitivity",
    "best_sensitivities",
    "critical_share",
    "evaluation_sensitivities",
    "levers",
    "variant_sensitivity",
]

#: Relative step of the central finite differences (concurrent answers found by parts).
FD_STEP = 1e-4


@dataclass(frozen=True)
class Lever:
    """One improvement lever of a variant (see the module docstring for each field)."""

    action: str
    parameter: str  # "time" | "success"
    value: float
    d_apr: float
    elasticity: float
    gain: float
    d_npv: float | None = None
    npv_gain: float | None = None


@dataclass(frozen=True)
class VariantSensitivity:
    """The levers of one variant, best first, and how they were found.

    ``method`` is "closed-form", "adjoint", "finite-differences" or
    "unavailable" (then ``levers`` is empty and ``detail`` says why).
    """

    task_plan: str
    variant: dict[str, bool]
    label: str
    apr: float
    method: str
    detail: str
    levers: tuple[Lever, ...]
    rank_by: str = "apr"


# --- thesis: action -> sub-plan -> APR ---------------------------------------------------


def critical_share(segment: Segment, times: NDArray[np.float64]) -> NDArray[np.float64]:
    """The derivative d tau / d t_k of a segment: 1 if k is on every critical path, else 0.

    ``times`` has shape (len(segment.actions),).  Ties (paths equal to 1e-12
    relative) are decided for shortening: an action shortens the sub-plan
    only if every critical path runs through it (counted along tight edges).
    """
    n = len(segment.actions)
    if segment.is_chain:
        return np.ones(n)
    finish = np.zeros(n)
    for k, preds in enumerate(segment.predecessors):
        finish[k] = times[k] + max((finish[p] for p in preds), default=0.0)
    tau = max(finish[p] for p in segment.closing_predecessors)
    tol = 1e-12 * max(tau, 1.0)
    ahead = np.zeros(n)  # tight paths from the start to the end of k
    for k, preds in enumerate(segment.predecessors):
        start = finish[k] - times[k]
        tight = [p for p in preds if abs(finish[p] - start) <= tol]
        ahead[k] = sum(ahead[p] for p in tight) if preds else 1.0
    behind = np.zeros(n)  # tight paths from the start of k to the checkpoint
    for k in range(n - 1, -1, -1):
        if k in segment.closing_predecessors and abs(finish[k] - tau) <= tol:
            behind[k] += 1.0
        for s in range(k + 1, n):
            if k in segment.predecessors[s] and abs(finish[s] - times[s] - finish[k]) <= tol:
                behind[k] += behind[s]
    paths = sum(ahead[p] for p in segment.closing_predecessors if abs(finish[p] - tau) <= tol)
    return np.asarray((ahead * behind == paths) & (paths > 0), dtype=float)


def _thesis_tangents(
    group: StructureGroup, k: int, setup: str, trouble: str, detection: Callable[[str], bool]
) -> tuple[list[tuple[str, str]], tuple[NDArray[np.float64], ...]]:
    """The parameters (action, "time"|"success") and their tangents (d tau, d r, d t0, d tR)."""
    m = group.subplan_count
    keys: list[tuple[str, str]] = []
    rows_tau, rows_r, rows_t0, rows_tr = [], [], [], []

    def add(key: tuple[str, str], d_tau: NDArray[np.float64], d_r: NDArray[np.float64]) -> None:
        keys.append(key)
        rows_tau.append(d_tau)
        rows_r.append(d_r)
        rows_t0.append(float(key == (setup, "time")))
        rows_tr.append(float(key == (trouble, "time")))

    for j, segment in enumerate(group.reduction.segments):
        times = np.array([group.action_times[a][k] for a in segment.actions])
        rates = np.array([group.action_success[a][k] for a in segment.actions])
        critical = critical_share(segment, times)
        for local, action in enumerate(segment.actions):
            if times[local] > 0:
                add((action, "time"), _unit(m, j, critical[local]), np.zeros(m))
            if detection(action):
                others = float(np.prod(np.delete(rates, local)))
                add((action, "success"), np.zeros(m), _unit(m, j, others))
    for action in (setup, trouble):
        add((action, "time"), np.zeros(m), np.zeros(m))
    return keys, tuple(np.array(v, dtype=float) for v in (rows_tau, rows_r, rows_t0, rows_tr))


def _unit(m: int, j: int, value: float) -> NDArray[np.float64]:
    out = np.zeros(m)
    out[j] = value
    return out


def _thesis(evaluation: Evaluation, plan: PlanEvaluation, row: int) -> _Derivatives:
    group, k = plan.group_of(row)
    model = evaluation.spec.model
    keys, (d_tau, d_r, d_t0, d_tr) = _thesis_tangents(
        group,
        k,
        plan.resolved.setup,
        plan.resolved.troubleshooting,
        lambda a: bool(model.actions[a].detection),
    )
    params = ChainParameters.of(
        group.tau[k], group.r[k], float(group.setup_time[k]), float(group.troubleshooting_time[k])
    )
    out = closed_form_derivatives(params, d_tau, d_r, d_t0, d_tr)
    d_flow = None
    inputs = plan.economic_inputs
    if inputs is not None:
        d_flow = (
            inputs.profit_per_product * out.d_apr
            + d_r @ group.rework_per_second[k]
            - out.d_failure_flows @ group.rework_per_failure[k]
            - _several_checks_term(model, group, k, keys, d_r, params)
        )
    return _Derivatives(keys, out.apr, out.d_apr, d_flow, "closed-form", _THESIS_DETAIL)


def _several_checks_term(
    model: SpecModel,
    group: StructureGroup,
    k: int,
    keys: list[tuple[str, str]],
    d_r: NDArray[np.float64],
    params: ChainParameters,
) -> NDArray[np.float64]:
    """What a sub-plan of several priced checks adds to dF beyond its costs held fixed.

    There the cost of one failure, c_j = e_j / (1 - r_j), moves with the
    checks' rates (:mod:`collabassess.engine.rework`).  With
    e_j = sum_k P_k c_k the rework of the cash flow is sum_j e_j^sec +
    sum_j rho_j e_j^fail, rho_j = (prod_{i<j} r_i) / E the rate at which
    attempts reach sub-plan j (phi_j = rho_j (1 - r_j)).  Against the terms
    that hold c_j fixed (d_r C_j and d phi_j c_j), a success rate r_a of
    sub-plan j adds

        de_j^sec + dr_j C_j + rho_j (de_j^fail + dr_j c_j),   de_j = sum_k c_k dP_k / dr_a,

    which is 0 for a sub-plan with one check.  Returned per key (0 for times).
    """
    out = np.zeros(len(keys))
    row = {key: i for i, key in enumerate(keys)}
    reach = np.concatenate(([1.0], np.cumprod(params.r[:-1])))
    attempts = reach / float(
        attempt_time(params.tau, params.r, params.setup_time, params.troubleshooting_time)
    )
    for j, segment in enumerate(group.reduction.segments):
        checks, per_second = check_costs(model, segment, "rework_cost_per_second")
        per_failure = check_costs(model, segment, "rework_cost_per_failure")[1]
        if len(checks) <= 1 or not (per_second.any() or per_failure.any()):
            continue
        rates = np.array([group.action_success[a][k] for a in checks], dtype=float)
        for local, action in enumerate(checks):
            i = row[(action, "success")]
            chances = first_failure_derivative(rates, local)
            dr = d_r[i, j]
            out[i] = (
                chances @ per_second
                + dr * group.rework_per_second[k, j]
                + attempts[j] * (chances @ per_failure + dr * group.rework_per_failure[k, j])
            )
    return out


_THESIS_DETAIL = "closed form, chain rule action -> sub-plan -> APR"


@dataclass(frozen=True)
class _Derivatives:
    keys: list[tuple[str, str]]
    apr: float
    d_apr: NDArray[np.float64]
    d_flow: NDArray[np.float64] | None
    method: str
    detail: str


# --- concurrent: adjoint of the chain, or finite differences of the exact answer ------------


def _network(evaluation: Evaluation, plan: PlanEvaluation, row: int) -> TimedNetwork:
    group, k = plan.group_of(row)
    return timed_network(
        evaluation.spec.model,
        group.reduction,
        {a: float(v[k]) for a, v in group.action_times.items()},
        {a: float(v[k]) for a, v in group.action_success.items()},
        plan.resolved.setup,
        plan.resolved.troubleshooting,
        plan.options.cv,
    )


def _network_parameters(
    net: TimedNetwork, setup: str, trouble: str
) -> tuple[list[tuple[str, str]], list[ChainParameter]]:
    keys: list[tuple[str, str]] = []
    parameters: list[ChainParameter] = []
    for i, action in enumerate(net.actions):
        if net.time[i] > 0:
            keys.append((action, "time"))
            parameters.append(ChainParameter("time", i))
        if net.detection[i]:
            keys.append((action, "success"))
            parameters.append(ChainParameter("success", i))
    keys += [(setup, "time"), (trouble, "time")]
    parameters += [ChainParameter("setup_time"), ChainParameter("troubleshooting_time")]
    return keys, parameters


def _check_costs(
    evaluation: Evaluation, net: TimedNetwork
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per detection action (network order): rework cost per second C_d and per failure c_d."""
    actions = evaluation.spec.model.actions
    checks = net.detection_actions
    return (
        np.array([actions[d].rework_cost_per_second for d in checks], dtype=float),
        np.array([actions[d].rework_cost_per_failure for d in checks], dtype=float),
    )


def _adjoint(
    evaluation: Evaluation, plan: PlanEvaluation, net: TimedNetwork, keys: list[tuple[str, str]]
) -> _Derivatives:
    network, _ = phase_network(net)
    _, parameters = _network_parameters(net, plan.resolved.setup, plan.resolved.troubleshooting)
    out = concurrent_derivatives(network, parameters, LISTED_STATES)
    d_flow = None
    inputs = plan.economic_inputs
    if inputs is not None:
        per_second, per_failure = _check_costs(evaluation, net)
        check_index = {a: d for d, a in enumerate(net.detection_actions)}
        direct = np.array(
            [per_second[check_index[a]] if kind == "success" else 0.0 for a, kind in keys]
        )
        d_flow = inputs.profit_per_product * out.d_apr + direct - out.d_failure_flows @ per_failure
    detail = "adjoint of the product chain (exact; cv of every action held fixed)"
    return _Derivatives(keys, out.apr, out.d_apr, d_flow, "adjoint", detail)


def _moved_network(
    net: TimedNetwork, key: tuple[str, str], value: float, setup: str, trouble: str
) -> TimedNetwork:
    action, kind = key
    if kind == "time" and action == setup and action not in net.actions:
        return dataclasses.replace(net, setup_time=value)
    if kind == "time" and action == trouble and action not in net.actions:
        return dataclasses.replace(net, troubleshooting_time=value)
    i = net.actions.index(action)
    field = "time" if kind == "time" else "success"
    array = getattr(net, field).copy()
    array[i] = value
    return dataclasses.replace(net, **{field: array})


def _finite_differences(
    evaluation: Evaluation, plan: PlanEvaluation, net: TimedNetwork, keys: list[tuple[str, str]]
) -> _Derivatives:
    """Central differences of the exact answer (one-sided, second order, at r = 1 and r = 0)."""
    options = dataclasses.replace(plan.options, method="exact")
    inputs = plan.economic_inputs
    setup, trouble = plan.resolved.setup, plan.resolved.troubleshooting

    def solve(moved: TimedNetwork) -> tuple[float, float]:
        answer = answer_variant(moved, options)
        flow = (
            concurrent_economics(evaluation.spec.model, answer, inputs)
            if inputs is not None
            else 0.0
        )
        return answer.apr, flow

    base = solve(net)
    d_apr, d_flow = np.zeros(len(keys)), np.zeros(len(keys))
    kinks = 0
    for p, key in enumerate(keys):
        x = _value_of(net, key, setup, trouble)
        step = FD_STEP * (x if key[1] == "time" else 1.0)
        points: tuple[float, ...]
        weights: tuple[float, ...]
        if key[1] == "success" and x + step > 1.0:
            points, weights = (x, x - step, x - 2 * step), (1.5, -2.0, 0.5)
        elif key[1] == "success" and x - step < 0.0:
            points, weights = (x, x + step, x + 2 * step), (-1.5, 2.0, -0.5)
        else:
            points, weights = (x + step, x - step), (0.5, -0.5)
        values = [
            base if z == x else solve(_moved_network(net, key, z, setup, trouble)) for z in points
        ]
        if key[1] == "time" and _kinked(base[0], values[0][0], values[1][0]):
            # Deterministic lanes that tie: the APR's slope differs on the two sides of the
            # time, and the lever is about shortening it, so take the side below.
            kinks += 1
            moved = _MovedSolve(solve, net, key, setup, trouble)
            d_apr[p], d_flow[p] = _slope_below(moved, x, step, base)
            continue
        d_apr[p] = sum(w * v[0] for w, v in zip(weights, values, strict=True)) / step
        d_flow[p] = sum(w * v[1] for w, v in zip(weights, values, strict=True)) / step
    detail = f"central finite differences of the exact answer (relative step {FD_STEP:g})"
    if kinks:
        detail += (
            f"; one-sided, for shortening, at {kinks} time(s) where the answer has a kink "
            "(lanes of deterministic times that tie)"
        )
    return _Derivatives(
        keys, base[0], d_apr, d_flow if inputs is not None else None, "finite-differences", detail
    )


@dataclass(frozen=True)
class _MovedSolve:
    """The exact answer (APR, cash flow) with one parameter of ``net`` set to a value."""

    solve: Callable[[TimedNetwork], tuple[float, float]]
    net: TimedNetwork
    key: tuple[str, str]
    setup: str
    trouble: str

    def __call__(self, value: float) -> tuple[float, float]:
        return self.solve(_moved_network(self.net, self.key, value, self.setup, self.trouble))


#: The backward step is shrunk tenfold at most this many times (to 1e-9 relative).
KINK_REFINEMENTS = 5


def _slope_below(
    solve: Callable[[float], tuple[float, float]],
    x: float,
    step: float,
    base: tuple[float, float],
) -> tuple[float, float]:
    """The backward slopes (APR, cash flow) at x, the step shrunk until two agree.

    A tie just below x (closer than one step) would be straddled by the first
    step and give part of the slope on each side; shrinking the step tenfold
    until two successive slopes agree to 1e-3 leaves it out.
    """

    def slope(h: float) -> tuple[float, float]:
        lower = solve(x - h)
        return (base[0] - lower[0]) / h, (base[1] - lower[1]) / h

    coarse = slope(step)
    for k in range(1, KINK_REFINEMENTS + 1):
        fine = slope(step / 10**k)
        if abs(fine[0] - coarse[0]) <= 1e-3 * max(abs(fine[0]), abs(coarse[0]), 1e-300):
            return fine
        coarse = fine
    return coarse


#: Two one-sided slopes further apart than this (relative) mark a kink, not curvature: a
#: smooth answer's differ by about the relative step (1e-4) times its curvature.
KINK_TOLERANCE = 1e-2


def _kinked(at: float, above: float, below: float) -> bool:
    """Whether the forward and backward slopes through (x, ``at``) disagree: a kink at x."""
    forward, backward = above - at, at - below
    scale = max(abs(forward), abs(backward))
    return scale > 0 and abs(forward - backward) > KINK_TOLERANCE * scale


def _value_of(net: TimedNetwork, key: tuple[str, str], setup: str, trouble: str) -> float:
    action, kind = key
    if kind == "time" and action not in net.actions:
        return float(net.setup_time if action == setup else net.troubleshooting_time)
    i = net.actions.index(action)
    return float(net.time[i] if kind == "time" else net.success[i])


def _concurrent(evaluation: Evaluation, plan: PlanEvaluation, row: int) -> _Derivatives:
    assert plan.concurrent is not None
    answer = plan.concurrent[row]
    net = _network(evaluation, plan, row)
    keys, _ = _network_parameters(net, plan.resolved.setup, plan.resolved.troubleshooting)
    if answer.method != "exact":
        reason = (
            "none: the APR is a Monte Carlo estimate, whose derivatives would be noise; "
            "give the actions a larger cv, or allow more states, for an exact answer"
        )
        return _Derivatives([], answer.apr, np.zeros(0), None, "unavailable", reason)
    if answer.solver == "product-chain":
        try:
            return _adjoint(evaluation, plan, net, keys)
        except ChainError:  # a zero success rate: the chain beyond it is not built
            pass
    too_much = _differences_over_budget(net, len(keys)) if answer.solver == "segmented" else None
    if too_much is not None:
        return _Derivatives([], answer.apr, np.zeros(0), None, "unavailable", too_much)
    return _finite_differences(evaluation, plan, net, keys)


#: The finite differences of an answer by parts may take this many answers' work limit.
LEVER_SOLVES = 2


def _differences_over_budget(net: TimedNetwork, keys: int) -> str | None:
    """Why finite differences of a solve by parts would take too long, or None.

    Each of the 2 solves per parameter costs what the answer cost (estimated
    as :func:`~collabassess.markov.segmented.chains_work` does before any
    step); together they get LEVER_SOLVES answers' work limit.
    """
    from collabassess.markov.segmented import CHAINS, MAX_WORK, chains_work, segment_blocks

    budget = LEVER_SOLVES * MAX_WORK
    network = action_network(net)  # the fits alone: the phase notes are not read here
    per_solve = sum(
        chains_work(network, block.branches)
        for block in segment_blocks(network)
        if block.kind == CHAINS
    )
    solves = 2 * keys
    if per_solve * solves <= budget:
        return None
    return (
        f"none: the exact answer is solved by parts, about {per_solve:.2g} array operations "
        f"each time, and its derivatives need {solves} more solves ({per_solve * solves:.2g} "
        f"operations, over the limit of {budget:.0e}); give the actions larger cvs, or "
        "compute what one change of an action gives with its what-if"
    )


# --- levers --------------------------------------------------------------------------------


def _levers(
    derivatives: _Derivatives, values: dict[tuple[str, str], float], inputs: EconomicInputs | None
) -> list[Lever]:
    apr = derivatives.apr
    d_npv = (
        present_value(derivatives.d_flow, inputs)
        if derivatives.d_flow is not None and inputs is not None
        else None
    )
    out = []
    for p, key in enumerate(derivatives.keys):
        x = values[key]
        d = float(derivatives.d_apr[p])
        elasticity = x * d / apr if apr > 0 else math.nan
        room = x if key[1] == "time" else -(1.0 - x)  # what a 1 % improvement removes
        # + 0.0: a lever with nothing to gain reads 0, not -0 (IEEE: -0.0 + 0.0 is +0.0).
        gain = -room * d / apr + 0.0 if apr > 0 else math.nan
        dn = float(d_npv[p]) if d_npv is not None else None
        npv_gain = -room * dn / 100.0 + 0.0 if dn is not None else None
        out.append(Lever(key[0], key[1], x, d, elasticity, gain, dn, npv_gain))
    return out


def _ranked(found: list[Lever], rank_by: str) -> list[Lever]:
    def score(lever: Lever) -> float:
        value = lever.npv_gain if rank_by == "npv" and lever.npv_gain is not None else lever.gain
        return -value if value is not None and math.isfinite(value) else math.inf

    return sorted(found, key=score)


def _lever_key(evaluation: Evaluation, rank_by: str | None) -> str:
    chosen = rank_by if rank_by is not None else evaluation.rank_by
    money = evaluation.spec.model.economics is not None
    return "npv" if chosen != "apr" and money else "apr"


def variant_sensitivity(
    evaluation: Evaluation, plan: PlanEvaluation, row: int, *, rank_by: str | None = None
) -> VariantSensitivity:
    """The ranked levers of variant ``row`` of ``plan`` (an evaluated plan of ``evaluation``).

    ``rank_by`` "apr" ranks by the APR gain, any money key ("npv",
    "cost-per-part", "payback") by the NPV gain where the spec has economics;
    by default the evaluation's own ``rank_by``.
    """
    by = _lever_key(evaluation, rank_by)
    group, k = plan.group_of(row)
    if plan.options.semantics == "concurrent":
        derivatives = _concurrent(evaluation, plan, row)
    else:
        derivatives = _thesis(evaluation, plan, row)
    values = {
        (a, kind): float((group.action_times if kind == "time" else group.action_success)[a][k])
        for a, kind in derivatives.keys
    }
    found = _ranked(_levers(derivatives, values, plan.economic_inputs), by)
    variant = plan.variant_dict(row)
    return VariantSensitivity(
        plan.plan_id,
        variant,
        variant_label(plan.plan_id, variant),
        derivatives.apr,
        derivatives.method,
        derivatives.detail,
        tuple(found),
        by,
    )


def levers(
    evaluation: Evaluation,
    plan: PlanEvaluation | str,
    row: int = 0,
    *,
    rank_by: str | None = None,
) -> list[Lever]:
    """The improvement levers of one variant, best lever first (empty when unavailable).

    ``plan`` is an evaluated plan of ``evaluation`` or its id; ``row`` the
    variant's index in it.  See :func:`variant_sensitivity` for ``rank_by``.

    Examples
    --------
    >>> from collabassess.engine.check import load_spec
    >>> from collabassess.engine.evaluate import evaluate_spec
    >>> from collabassess.resources import bundled_spec_path
    >>> evaluation = evaluate_spec(load_spec(bundled_spec_path("hrc-direct.yaml")))
    >>> top = levers(evaluation, evaluation.plans[0])[0]
    >>> top.parameter in ("time", "success") and top.gain > 0
    True
    """
    if isinstance(plan, str):
        matching = [p for p in evaluation.plans if p.plan_id == plan]
        if not matching:
            raise ChainError(f"task plan {plan!r} is not in this evaluation")
        plan = matching[0]
    return list(variant_sensitivity(evaluation, plan, row, rank_by=rank_by).levers)


def evaluation_sensitivities(
    evaluation: Evaluation, *, rank_by: str | None = None
) -> Iterator[VariantSensitivity]:
    """The levers of every variant of every plan, in the order of the evaluation's results."""
    for plan in evaluation.plans:
        for row in range(len(plan.variants)):
            yield variant_sensitivity(evaluation, plan, row, rank_by=rank_by)


def best_sensitivities(
    evaluation: Evaluation, best: Mapping[str, Mapping[str, bool]]
) -> list[VariantSensitivity]:
    """The levers of each plan's variant named in ``best`` (plan id -> factor levels).

    A study passes each configuration's best variant (its dominance); plans
    not named are left out.
    """
    found = []
    for plan in evaluation.plans:
        wanted = best.get(plan.plan_id)
        if wanted is None:
            continue
        rows = [r for r in range(len(plan.variants)) if plan.variant_dict(r) == dict(wanted)]
        if rows:
            found.append(variant_sensitivity(evaluation, plan, rows[0]))
    return found
