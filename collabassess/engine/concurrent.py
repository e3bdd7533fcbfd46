"""Variants under the concurrent semantics: the plan's DAG as a CTMC, and its Monte Carlo.

The thesis semantics reduces a variant to a chain of equivalent sub-plans;
the concurrent one keeps every action (see :mod:`collabassess.markov.concurrent`).
This module turns a variant (its reduction and information) into the action
network both need, with each action's coefficient of variation:

    cv = the action's cv, else time_sd / time, else the spec's defaults.cv, else 1

(``cv_override`` replaces all of them, setup and troubleshooting included;
:func:`timed_network` also takes per-action cvs, such as ones measured in an
experiment, that replace the spec's for the actions they name).
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from collabassess.economics.cashflow import EconomicInputs, cash_flow_per_second
from collabassess.engine.options import METHODS, SEMANTICS, EvaluationOptions, option_problem
from collabassess.exception import ChainError
from collabassess.markov.concurrent import (
    DEFAULT_MAX_STATES,
    ActionNetwork,
    ChainSolution,
    ConcurrentChain,
    StateSpaceTooLarge,
    build_chain,
    count_dag_states,
    passable_actions,
    renewal_apr,
    renewal_aprs,
    solve_chain,
)
from collabassess.markov.montecarlo import MonteCarloResult, TimedNetwork, simulate_attempts
from collabassess.markov.phasetype import Coxian, fit_many, phases_needed
from collabassess.plan.reduce import Reduction, action_order
from collabassess.taskspec.models import SpecModel

__all__ = [
    "MAX_EXPORT_PHASES",
    "METHODS",
    "SEMANTICS",
    "AnsweredVariant",
    "ConcurrentVariant",
    "EvaluationOptions",
    "action_cv",
    "action_network",
    "concurrent_economics",
    "exact_concurrent_apr",
    "exact_concurrent_aprs",
    "monte_carlo_variant",
    "most_phases",
    "option_problem",
    "phase_network",
    "solve_variant",
    "timed_network",
]


def action_cv(model: SpecModel, action: str, cv_override: float | None = None) -> float:
    """The coefficient of variation of an action's time (see the module docstring)."""
    if cv_override is not None:
        return float(cv_override)
    info = model.actions[action]
    if info.cv is not None:
        return float(info.cv)
    if info.time_sd is not None and info.time > 0:
        return float(info.time_sd / info.time)
    return float(model.defaults.cv) if model.defaults is not None else 1.0


def timed_network(
    model: SpecModel,
    reduction: Reduction,
    times: dict[str, float],
    successes: dict[str, float],
    setup: str,
    troubleshooting: str,
    cv_override: float | None = None,
    *,
    cvs: Mapping[str, float] | None = None,
) -> TimedNetwork:
    """The variant's actions in topological order with their information and cvs.

    An action named in ``cvs`` takes that cv; every other one :func:`action_cv`.
    """

    def cv(action: str) -> float:
        if cvs is not None and action in cvs:
            return float(cvs[action])
        return action_cv(model, action, cv_override)

    actions, preds = action_order(reduction)
    return TimedNetwork(
        actions,
        preds,
        np.array([times[a] for a in actions]),
        np.array([cv(a) for a in actions]),
        np.array([successes[a] for a in actions]),
        np.array([model.actions[a].detection for a in actions], dtype=bool),
        times[setup],
        times[troubleshooting],
        cv(setup),
        cv(troubleshooting),
    )


@dataclass(frozen=True)
class ConcurrentVariant:
    """One variant's concurrent chain, its solution, and notes on the phase-type fits."""

    network: ActionNetwork
    chain: ConcurrentChain
    solution: ChainSolution
    phase_notes: list[str]


def _phase_notes(net: TimedNetwork, fits: tuple[Coxian, ...]) -> list[str]:
    """One note per fit that is not plain Erlang (exact mean and cv), naming its actions."""
    actions_of: dict[str, list[str]] = {}
    for action, cv, fit, t in zip(net.actions, net.cv, fits, net.time, strict=True):
        k = fit.phase_count
        if t <= 0 or abs(1.0 / np.sqrt(k) - cv) <= 1e-9 * cv:
            continue
        shape = (
            "a Coxian of 2 phases (balanced-means hyperexponential)"
            if cv > 1
            else f"{k} phases (a mixture of Erlang {k - 1} and Erlang {k})"
        )
        actions_of.setdefault(f"cv {cv:g} -> {shape}, with the same mean and cv", []).append(action)
    notes = []
    for note, actions in actions_of.items():
        shown = ", ".join(actions[:4]) + (
            f" and {len(actions) - 4} more" if len(actions) > 4 else ""
        )
        notes.append(f"{shown}: {note}")
    return notes


#: The most phases an exported fit may have (cv about 3e-4); the chain's own bound is max_states.
MAX_EXPORT_PHASES = 10_000_000


def action_network(net: TimedNetwork, max_phases: int = MAX_EXPORT_PHASES) -> ActionNetwork:
    """The variant's actions with their exact two-moment phase-type fits (no chain built).

    Raises
    ------
    ChainError
        An action that takes time with cv 0 (deterministic: not phase-type), or
        one whose fit needs more than ``max_phases`` phases (ceil(1 / cv^2)).
    """
    zero = [a for a, cv, t in zip(net.actions, net.cv, net.time, strict=True) if cv <= 0 and t > 0]
    if zero:
        raise ChainError(
            f"{zero[0]!r} has cv 0 (a deterministic time), which a CTMC cannot "
            "hold: give it a cv > 0, or estimate the APR by Monte Carlo with "
            "the deterministic distribution"
        )
    positive = np.where(net.cv > 0, net.cv, 1.0)
    return ActionNetwork(
        net.actions,
        net.predecessors,
        net.time,
        net.success,
        net.detection,
        fit_many(np.where(net.time > 0, net.time, 0.0), positive, max_phases=max_phases),
        net.setup_time,
        net.troubleshooting_time,
    )


def phase_network(net: TimedNetwork) -> tuple[ActionNetwork, list[str]]:
    """:func:`action_network` and the notes on how each cv became phases."""
    network = action_network(net)
    return network, _phase_notes(net, network.phase_types)


def most_phases(net: TimedNetwork, limit: int) -> tuple[str, float, int] | None:
    """The first action that takes time whose cv needs more than ``limit`` phases.

    Returned as (action, cv, phases), found without building any fit; None
    when every action's fit stays within ``limit``.
    """
    for action, cv, t in zip(net.actions, net.cv, net.time, strict=True):
        if t > 0 and cv > 0 and (k := phases_needed(float(cv))) > limit:
            return action, float(cv), k
    return None


def solve_variant(net: TimedNetwork, max_states: int = DEFAULT_MAX_STATES) -> ConcurrentVariant:
    """Build and solve the concurrent chain of one variant.

    Raises
    ------
    ChainError
        An action with cv 0 (deterministic: not phase-type), or more states than
        ``max_states`` (:class:`~collabassess.markov.concurrent.StateSpaceTooLarge`).
    """
    network = _bounded_network(net, max_states)
    chain = build_chain(network, max_states)
    return ConcurrentVariant(
        network, chain, solve_chain(chain), _phase_notes(net, network.phase_types)
    )


def exact_concurrent_apr(net: TimedNetwork, max_states: int = DEFAULT_MAX_STATES) -> float:
    """The APR of :func:`solve_variant`, without building the chain's matrices.

    :func:`~collabassess.markov.concurrent.renewal_apr` on the same network:
    for a caller that needs the APR alone (it does not load scipy).

    Raises
    ------
    ChainError
        As :func:`solve_variant`.
    """
    return renewal_apr(_bounded_network(net, max_states), max_states)


def exact_concurrent_aprs(
    nets: list[TimedNetwork], max_states: int = DEFAULT_MAX_STATES
) -> list[float | None]:
    """:func:`exact_concurrent_apr` of each network; None where that refuses it.

    The networks of one structure (the same plan with other times or success
    rates) are enumerated once (:func:`~collabassess.markov.concurrent.renewal_aprs`);
    a network whose chain is refused (too many states, a deterministic time)
    is None, before any fit of it is made where it has too many states.
    """
    bounded: list[tuple[int, ActionNetwork]] = []
    for k, net in enumerate(nets):
        try:
            bounded.append((k, _bounded_network(net, max_states)))
        except ChainError:
            continue
    out: list[float | None] = [None] * len(nets)
    aprs = renewal_aprs([network for _, network in bounded], max_states)
    for (k, _), apr in zip(bounded, aprs.tolist(), strict=True):
        out[k] = apr
    return out


def _bounded_network(net: TimedNetwork, max_states: int) -> ActionNetwork:
    """:func:`action_network`, refused before any fit if the chain would be too large.

    The states are counted from the DAG and each cv's phase count
    (:func:`phases_needed`, what the fit will have), so two thousand-phase
    actions side by side are refused without fitting either; the message
    names the action that alone needs too many phases, if one does.
    """
    timed = net.time > 0
    if (timed & (net.cv <= 0)).any():  # a deterministic time: action_network says so
        return action_network(net)
    phases = [phases_needed(float(cv)) if t else 1 for cv, t in zip(net.cv, timed, strict=True)]
    passable = passable_actions(net.detection, net.success)
    if count_dag_states(net.predecessors, net.time, phases, passable, max_states) <= max_states:
        return action_network(net)
    advice = (
        "raise max_states, give a larger cv, or estimate the APR by Monte Carlo, "
        "which has no state limit"
    )
    found = most_phases(net, max_states - 2)
    if found is None:
        raise StateSpaceTooLarge(
            f"the concurrent chain would have more than {max_states:,} states", advice
        )
    action, cv, k = found
    raise StateSpaceTooLarge(
        f"{action!r}: cv {cv:g} needs {k:,} phases, so the "
        f"concurrent chain would have more than {max_states:,} states",
        advice,
    )


def variant_seed(seed: int, task_plan: str, variant: dict[str, bool]) -> np.random.SeedSequence:
    """The seed of one variant's Monte Carlo: the same whatever else is evaluated with it."""
    label = task_plan + "|" + ",".join(f"{f}={int(v)}" for f, v in variant.items())
    return np.random.SeedSequence(seed, spawn_key=(zlib.crc32(label.encode()),))


def monte_carlo_variant(
    net: TimedNetwork, options: EvaluationOptions, task_plan: str, variant: dict[str, bool]
) -> MonteCarloResult:
    """Simulate ``options.monte_carlo`` attempts of one variant."""
    assert options.monte_carlo is not None
    result = simulate_attempts(
        net,
        options.monte_carlo,
        variant_seed(options.seed, task_plan, variant),
        options.distribution,
    )
    return replace(result, seed=options.seed)


class AnsweredVariant(Protocol):
    """What the economics needs of a concurrent answer (an APR and each check's flow)."""

    @property
    def apr(self) -> float: ...  # noqa: D102

    @property
    def detection_actions(self) -> tuple[str, ...]: ...  # noqa: D102

    @property
    def detection_success(self) -> NDArray[np.float64]: ...  # noqa: D102

    @property
    def failure_flows(self) -> NDArray[np.float64]: ...  # noqa: D102


def concurrent_economics(
    model: SpecModel, answer: AnsweredVariant, inputs: EconomicInputs
) -> float:
    """F = APR M - (C_r + sum_d (1 - r_d) C_d) - sum_d phi_d c_d, per detection action d.

    C_d is d's rework cost per second, c_d its rework cost per failure and
    phi_d its failure flow under the concurrent semantics (1/s), whatever
    method found it.
    """
    checks = answer.detection_actions
    per_second = np.array([model.actions[d].rework_cost_per_second for d in checks])
    per_failure = np.array([model.actions[d].rework_cost_per_failure for d in checks])
    failure_cost = float(np.asarray(answer.failure_flows) @ per_failure) if checks else 0.0
    return float(
        cash_flow_per_second(answer.apr, answer.detection_success, per_second, failure_cost, inputs)
    )
