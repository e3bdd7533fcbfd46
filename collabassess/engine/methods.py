"""One answer per variant under the concurrent semantics, chosen by method.

``method`` is one of

``auto`` (the default)
    exact where an exact method applies and fits, Monte Carlo otherwise;
``exact``
    exact or refused (the refusal names the limit and the route that works);
``monte-carlo``
    simulated attempts until the 95 % interval's relative half-width is at
    most ``precision`` (or a budget is spent).

The exact methods, in the order they are tried:

1. every time deterministic (``distribution="deterministic"``, or every
   action with a time has cv 0): the event order is fixed, so the APR is a
   finite sum over the checks in the order they complete
   (:func:`collabassess.markov.deterministic.solve_deterministic`);
2. phase-type times (each action's two-moment fit,
   :mod:`collabassess.markov.phasetype`): the product chain itself when it
   has at most ``LISTED_STATES`` states (its states and pi are listed), else
   the chain cut at its synchronisation points, each part solved on its own
   (:func:`collabassess.markov.segmented.solve_segmented`).

Gamma or lognormal times, and plans that mix deterministic and random
times, have no exact method here: ``auto`` simulates them.  Whatever the
method, the answer carries the APR, the failure flow of every check (what
the economics charges), the method in words and, for Monte Carlo, the
interval: that one number is what the ranking, dominance, economics,
warnings and what-ifs use.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from collabassess.engine.concurrent import (
    EvaluationOptions,
    action_network,
    most_phases,
    phase_network,
)
from collabassess.exception import ExactUnavailable, StateSpaceTooLarge
from collabassess.markov.concurrent import (
    build_chain,
    count_states,
    renewal_aprs,
    solve_chain,
)
from collabassess.markov.montecarlo import TimedNetwork

__all__ = [
    "GAP_PRECISION",
    "LISTED_STATES",
    "MAX_EXACT_PHASES",
    "ConcurrentAnswer",
    "answer_variant",
    "gap_solver",
    "network_seed",
    "time_model",
    "variant_apr",
    "variant_aprs",
]

#: Product chains up to this many states are solved whole, and list their states and pi.
LISTED_STATES = 2_000
#: The most phases one action's fit may have in an exact answer (cv about 0.003): beyond it
#: the fit alone is slow, and any block of parallel lanes is above the segmented solver's work
#: limit; such a variant is simulated (``method="auto"``) or refused (``"exact"``).
MAX_EXACT_PHASES = 100_000
#: A Monte Carlo that only decides a 2 % gap warning needs no more precision than this.
GAP_PRECISION = 0.005


@dataclass(frozen=True)
class ConcurrentAnswer:
    """A variant's APR (1/s) under the concurrent semantics, and how it was found.

    ``method`` is "exact" or "monte-carlo"; ``solver`` names the algorithm
    ("deterministic", "product-chain", "segmented", "monte-carlo") and
    ``detail`` says it in words.  ``failure_flows[d]`` is the rate (1/s) at
    which check ``detection_actions[d]`` aborts an attempt.  ``apr_ci`` is the
    95 % interval of a Monte Carlo answer (None for exact ones); ``states``
    and ``stationary`` are given for product chains small enough to list.
    """

    apr: float
    method: str
    solver: str
    detail: str
    detection_actions: tuple[str, ...]
    detection_success: NDArray[np.float64]
    failure_flows: NDArray[np.float64]
    apr_ci: tuple[float, float] | None = None
    state_count: int | None = None
    states: Sequence[str] | None = None
    stationary: NDArray[np.float64] | None = None
    phase_notes: tuple[str, ...] = ()
    episodes: int | None = None
    precision_reached: float | None = None
    stopped_by: str | None = None
    seed: int | None = None
    extra: dict[str, float] = field(default_factory=dict)


def time_model(net: TimedNetwork, distribution: str) -> str:
    """What the times are: "deterministic", "phase-type", "mixed", "gamma" or "lognormal".

    Actions with no time never matter; "mixed" is some deterministic (cv 0)
    and some random times, which no exact method here holds.
    """
    timed = net.time > 0
    if distribution == "deterministic" or not np.any(net.cv[timed] > 0):
        return "deterministic"
    if np.any(net.cv[timed] <= 0):
        return "mixed"
    return distribution


def network_seed(seed: int, net: TimedNetwork) -> np.random.SeedSequence:
    """The Monte Carlo stream of a network: from the seed and everything that defines it.

    Two variants (or two specs) get the same stream only when they are the
    same process; the stream does not depend on what else is evaluated.
    """
    digest = hashlib.sha256()
    for part in (net.time, net.cv, net.success, net.detection.astype(np.float64)):
        digest.update(np.ascontiguousarray(part, dtype=np.float64).tobytes())
    digest.update(repr((net.predecessors, net.setup_time, net.troubleshooting_time)).encode())
    digest.update(repr((net.setup_cv, net.troubleshooting_cv)).encode())
    words = np.frombuffer(digest.digest()[:16], dtype=np.uint32)
    return np.random.SeedSequence(seed, spawn_key=tuple(int(w) for w in words))


def _detections(net: TimedNetwork) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    index = np.flatnonzero(net.detection)
    return tuple(net.actions[i] for i in index), net.success[index].astype(np.float64)


def _deterministic(net: TimedNetwork) -> ConcurrentAnswer:
    from collabassess.markov.deterministic import solve_deterministic

    # distribution="deterministic" fixes every time at its mean, whatever its cv.
    solved = solve_deterministic(net, ignore_cv=True)
    names, success = _detections(net)
    return ConcurrentAnswer(
        solved.apr, "exact", "deterministic", solved.method, names, success,
        np.asarray(solved.failure_flows, dtype=np.float64),
    )  # fmt: skip


def _check_phases(net: TimedNetwork) -> None:
    """Refuse, before any fit is built, an action whose cv needs more than MAX_EXACT_PHASES."""
    found = most_phases(net, MAX_EXACT_PHASES)
    if found is not None:
        action, cv, k = found
        raise StateSpaceTooLarge(
            f"{action!r}: cv {cv:g} needs {k:,} phases (ceil(1 / cv^2)), more than the "
            f"{MAX_EXACT_PHASES:,} an exact answer allows",
            "give the action a larger cv, or estimate the APR by Monte Carlo",
            parameter="method",
        )


def variant_apr(
    net: TimedNetwork,
    options: EvaluationOptions,
    *,
    where: str = "",
    seed: np.random.SeedSequence | None = None,
) -> float:
    """The APR (1/s) that :func:`answer_variant` gives, computed for the APR alone.

    See :func:`variant_aprs`; ``where`` and ``seed`` go to :func:`answer_variant`.
    """
    return float(variant_aprs([net], options, where=where, seed=seed)[0])


def variant_aprs(
    nets: Sequence[TimedNetwork],
    options: EvaluationOptions,
    *,
    where: str = "",
    seed: np.random.SeedSequence | None = None,
) -> NDArray[np.float64]:
    """The APR (1/s) of each network as :func:`answer_variant` gives it, for the APR alone.

    A whole product chain (phase-type times, at most ``LISTED_STATES``
    states) is not assembled: its renewal-reward APR comes straight from the
    enumerated transitions, and networks of one structure (a bootstrap's
    draws, a what-if's changes) are enumerated once, together
    (:func:`collabassess.markov.concurrent.renewal_aprs`; the same APR as
    the answer to about 1e-12, which a property test holds).  Every other
    case, and every network once one of them has too many states, is
    :func:`answer_variant`'s (``where`` and ``seed`` go to it).  For the
    many solves of a bootstrap or a what-if search, where neither states, pi
    nor failure flows are read.
    """
    out = np.empty(len(nets))
    whole = [
        k
        for k, net in enumerate(nets)
        if options.method != "monte-carlo" and time_model(net, options.distribution) == "phase-type"
    ]
    rest: Sequence[int] = sorted(set(range(len(nets))) - set(whole))
    try:
        for k in whole:
            _check_phases(nets[k])
        networks = [action_network(nets[k]) for k in whole]  # no notes: only the APR is read
        out[whole] = renewal_aprs(networks, min(LISTED_STATES, options.max_states))
    except StateSpaceTooLarge:  # solved by parts (or refused), as the answer is
        rest = range(len(nets))
    for k in rest:
        out[k] = answer_variant(nets[k], options, where=where, seed=seed).apr
    return out


def _phase_type(net: TimedNetwork, options: EvaluationOptions) -> ConcurrentAnswer:
    """Exact under phase-type times: the whole chain when small, else by parts."""
    _check_phases(net)
    network, notes = phase_network(net)
    names, success = _detections(net)
    # An action of more phases than the listed chain's states rules that chain out uncounted
    # (counting would first copy every phase's rates).
    fits = max(network.phases, default=0) + 2 <= LISTED_STATES
    count = count_states(network, LISTED_STATES) if fits else LISTED_STATES + 1
    if count <= min(LISTED_STATES, options.max_states):
        chain = build_chain(network, LISTED_STATES)
        solution = solve_chain(chain)
        return ConcurrentAnswer(
            solution.apr, "exact", "product-chain",
            f"exact: the product chain of {chain.state_count:,} states, solved by "
            "renewal-reward over its attempt graph",
            names, success, np.asarray(solution.failure_flows, dtype=np.float64),
            state_count=chain.state_count, states=chain.states,
            stationary=solution.stationary, phase_notes=tuple(notes),
        )  # fmt: skip
    from collabassess.markov.segmented import solve_segmented

    parts = solve_segmented(network, options.max_states)
    return ConcurrentAnswer(
        parts.apr, "exact", "segmented", parts.method, names, success,
        np.asarray(parts.failure_flows, dtype=np.float64), phase_notes=tuple(notes),
        extra={
            "size": float(parts.size),
            "neglected_time": parts.neglected_time,
            "neglected_probability": parts.neglected_probability,
        },
    )  # fmt: skip


def _monte_carlo(
    net: TimedNetwork,
    options: EvaluationOptions,
    seed: np.random.SeedSequence,
    distribution: str,
    progress: Callable[[int, float], None] | None,
) -> ConcurrentAnswer:
    from collabassess.markov.sequential import simulate_to_precision

    result = simulate_to_precision(
        net,
        options.precision,
        seed,
        distribution,
        max_episodes=options.max_episodes,
        time_budget=options.time_budget,
        progress=progress,
    )
    names, success = _detections(net)
    reached = result.precision_reached
    return ConcurrentAnswer(
        result.apr, "monte-carlo", "monte-carlo",
        f"Monte Carlo of {result.episodes:,} attempts ({distribution} times): 95 % interval "
        f"+-{100 * reached:.3g} % of the APR (target {100 * options.precision:.3g} %, "
        f"stopped by {result.stopped_by.replace('_', ' ')})",
        names, success, np.asarray(result.failure_flows, dtype=np.float64),
        apr_ci=(result.ci_low, result.ci_high), episodes=result.episodes,
        precision_reached=reached, stopped_by=result.stopped_by, seed=options.seed,
    )  # fmt: skip


def answer_variant(
    net: TimedNetwork,
    options: EvaluationOptions,
    *,
    where: str = "",
    progress: Callable[[int, float], None] | None = None,
    seed: np.random.SeedSequence | None = None,
) -> ConcurrentAnswer:
    """The variant's APR under the concurrent semantics by ``options.method``.

    ``where`` (e.g. "task plan 'RD', variant SA on") names the variant in a
    refusal.  A Monte Carlo draws from ``seed`` when given (a what-if passes
    one stream for every change it tries: common random numbers), else from
    :func:`network_seed`.

    Raises
    ------
    ExactUnavailable
        ``method="exact"`` where no exact method applies, or where the chain
        of one part has more than ``max_states`` states.
    """
    model = time_model(net, options.distribution)
    seed = seed if seed is not None else network_seed(options.seed, net)
    if options.method == "monte-carlo":
        return _monte_carlo(net, options, seed, _sampled(model, options), progress)
    if model == "deterministic":
        return _deterministic(net)
    if model != "phase-type":
        if options.method == "exact":
            raise ExactUnavailable(
                where,
                f"its times are {model} ("
                + (
                    "some actions deterministic, others random"
                    if model == "mixed"
                    else f"distribution={model!r}"
                )
                + "), which no exact method holds",
            )
        return _monte_carlo(net, options, seed, _sampled(model, options), progress)
    try:
        return _phase_type(net, options)
    except StateSpaceTooLarge as exc:
        if options.method == "exact":
            # The chain's own advice names library parameters; the refusal gives its own.
            limit = options.max_states if exc.parameter == "max_states" else None
            raise ExactUnavailable(where, exc.reason, limit=limit) from None
        return _monte_carlo(net, options, seed, "phase-type", progress)


def _sampled(model: str, options: EvaluationOptions) -> str:
    """The distribution a Monte Carlo draws for a time model (cv 0 stays deterministic)."""
    return "phase-type" if model in ("mixed", "phase-type") else options.distribution


def gap_solver(options: EvaluationOptions) -> Callable[[TimedNetwork], tuple[float, float, str]]:
    """The concurrent APR of a gap check made as the run makes it: (APR, half-width, how).

    The run's method, distribution and seed; a Monte Carlo only to
    GAP_PRECISION (or the run's precision, if coarser), which is enough to tell
    a gap of more than 2 %.
    """
    import dataclasses

    # A run that refuses inexact answers refuses them itself, with the variant named;
    # its warnings still need an answer.
    checking = dataclasses.replace(
        options,
        precision=max(options.precision, GAP_PRECISION),
        method="auto" if options.method == "exact" else options.method,
    )

    def solve(net: TimedNetwork) -> tuple[float, float, str]:
        answer = answer_variant(net, checking)
        if answer.apr_ci is None:
            return answer.apr, 0.0, f"the concurrent semantics ({answer.solver})"
        low, high = answer.apr_ci
        return answer.apr, (high - low) / 2, "a Monte Carlo of the concurrent semantics"

    return solve
