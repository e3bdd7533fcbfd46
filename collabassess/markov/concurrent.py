"""The concurrent semantics: every action a node of the plan's DAG, run as soon as it can.

States are *setup*, *troubleshooting* and *running* states.  A running state is
the set D of completed actions (closed under predecessors) together with the
phase of every action that has started; an action starts as soon as all its
predecessors are in D, so the started actions are exactly the enabled ones.

An action with mean time t and coefficient of variation cv takes a Coxian
phase-type time with exactly that mean and cv
(:func:`~collabassess.markov.phasetype.fit_two_moments`): in phase j it goes
on to phase j + 1 at rate lambda_j c_j and completes at rate
lambda_j (1 - c_j) (from its last phase at lambda_{n-1}).  A detection action
that completes succeeds with its success rate r; otherwise the episode aborts
at once:

    running --lambda_j (1 - c_j) (1 - r)--> troubleshooting --(1/tR)--> setup --(1/t0)--> D = {}

When the last action completes a good product leaves and the next episode
starts at D = {} without setup.  Actions with zero time complete at the
instant they are enabled (a zero-time detection action still succeeds with
its r).  The APR is the long-run rate of completions,

    APR = sum_s pi_s c_s,   c_s = rate of the transitions out of s that complete a product,

and the failure flow of detection action d is phi_d = sum_s pi_s f_{s,d}.
Setup and troubleshooting run alone, so their distributions do not change
the APR or the time fractions: they are single exponential states.

On a plan with one lane this is the thesis chain, state by state merged; with
several lanes it is exact where the thesis form takes the critical path of
mean times.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, overload

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ChainError, StateSpaceTooLarge
from collabassess.markov.chain import stationary_explicit
from collabassess.markov.limits import DEFAULT_MAX_STATES
from collabassess.markov.phasetype import Coxian, fit_many

if TYPE_CHECKING:  # scipy is imported where a chain is built (0.3 s the thesis path skips)
    from scipy import sparse

__all__ = [
    "BATCH_NETWORKS",
    "DEFAULT_MAX_STATES",
    "ActionNetwork",
    "AttemptStatistics",
    "ConcurrentChain",
    "StateSpaceTooLarge",
    "attempt_statistics",
    "build_chain",
    "count_dag_states",
    "count_states",
    "network_from_lists",
    "passable_actions",
    "renewal_apr",
    "renewal_aprs",
    "running_actions",
    "solve_chain",
    "solve_chain_explicit",
]

#: The explicit oracle solves by GTH (dense) up to this many recurrent states, by sparse LU above.
DENSE_SOLVE_MAX_STATES = 300

#: What to do when the chain is too large.
_ADVICE = (
    "raise max_states, use fewer phases (a larger cv), or estimate the APR by Monte Carlo, "
    "which has no state limit"
)

SETUP = "setup"
TROUBLESHOOTING = "troubleshooting"


@dataclass(frozen=True)
class ActionNetwork:
    """A plan's actions as a DAG with their information.

    ``predecessors[i]`` are the indices of the actions that action i waits
    for (its lane predecessors, and all members of a coordination product
    that a lane predecessor belongs to).  Times in s.  ``phase_types[i]`` is
    the Coxian time of action i: its mean must equal ``time[i]`` (relative
    1e-9), and a zero-time action carries
    :data:`~collabassess.markov.phasetype.INSTANT`.
    """

    actions: tuple[str, ...]
    predecessors: tuple[tuple[int, ...], ...]
    time: NDArray[np.float64]
    success: NDArray[np.float64]
    detection: NDArray[np.bool_]
    phase_types: tuple[Coxian, ...]
    setup_time: float
    troubleshooting_time: float

    @property
    def phases(self) -> NDArray[np.int64]:
        """The phase count of every action, shape (n,)."""
        return np.array([c.phase_count for c in self.phase_types], dtype=np.int64)

    def __post_init__(self) -> None:
        n = len(self.actions)
        if n == 0:
            raise ChainError("a plan needs at least one action")
        for name, values in (
            ("time", self.time),
            ("success", self.success),
            ("detection", self.detection),
        ):
            if np.shape(values) != (n,):
                raise ChainError(f"{name} must have shape ({n},), got {np.shape(values)}")
        for label, listed in (
            ("predecessors", self.predecessors),
            ("phase_types", self.phase_types),
        ):
            if len(listed) != n:
                raise ChainError(f"{label} must list {n} actions, got {len(listed)}")
        if np.any(~np.isfinite(self.time)) or np.any(self.time < 0):
            raise ChainError("every action time must be finite and >= 0 s")
        if not np.any(self.time > 0):
            raise ChainError(
                "at least one action must take time: a plan of zero-time actions "
                "would make products at an infinite rate"
            )
        if not np.all((self.success >= 0) & (self.success <= 1)):  # NaN too
            raise ChainError("every success rate must lie in [0, 1]")
        for label, value in (
            ("setup time t0", self.setup_time),
            ("troubleshooting time tR", self.troubleshooting_time),
        ):
            if not np.isfinite(value) or value <= 0:
                raise ChainError(f"the {label} must be finite and > 0 s, got {value!r}")
        self._check_phase_types()

    def _check_phase_types(self) -> None:
        for name, t, fit in zip(self.actions, self.time, self.phase_types, strict=True):
            if not isinstance(fit, Coxian):
                raise ChainError(f"{name}: phase_types must hold Coxian times")
            mean = fit.mean()
            if abs(mean - t) > 1e-9 * t or (t == 0) != (mean == 0):
                raise ChainError(
                    f"{name}: its phase-type time has mean {mean!r} s but its time is {t!r} s"
                )


@dataclass(frozen=True)
class ConcurrentChain:
    """The reachable CTMC of a plan under the concurrent semantics (rates in 1/s).

    ``completion[s]`` is the rate at which state s completes products;
    ``failures[s, d]`` the rate at which detection action d fails from s
    (``detection_actions[d]`` names it).
    """

    states: Sequence[str]
    generator: sparse.csr_matrix
    completion: NDArray[np.float64]
    failures: sparse.csr_matrix
    detection_actions: tuple[str, ...]
    setup_state: int
    troubleshooting_state: int
    #: Within-attempt transition rates, and what the renewal solve needs.
    forward: sparse.csr_matrix
    exit_rates: NDArray[np.float64]
    start: NDArray[np.float64]
    start_failure: NDArray[np.float64]
    setup_time: float
    troubleshooting_time: float
    #: Per state, the rate at which the attempt running there fails: ``failures``
    #: less the flows that first complete a product, after which the next
    #: attempt fails at its start (a zero-time check): that failure is the next
    #: attempt's, which takes no time.
    attempt_failure: NDArray[np.float64]

    @property
    def state_count(self) -> int:
        """Number of reachable states (setup and troubleshooting included)."""
        return len(self.states)


State = tuple[int, tuple[int, ...]]
#: A resolved event: probability, target (a running state, or None for troubleshooting),
#: products completed on the way, and the failing detection action (or -1).
Outcome = tuple[float, State | None, int, int]


PhaseTable = list[list[float]]


def _phase_tables(net: ActionNetwork) -> tuple[PhaseTable, PhaseTable, PhaseTable]:
    """Per action and phase: the exit rate lambda_j, and its split into going on / completing."""
    fits = net.phase_types
    return (
        [fit.rates.tolist() for fit in fits],
        [fit.advance_rates().tolist() for fit in fits],
        [fit.completion_rates().tolist() for fit in fits],
    )


def _checked_success(net: ActionNetwork) -> list[float]:
    """Each action's success rate as the enumeration reads it: 1 for an action that is no check."""
    return [float(r) if d else 1.0 for r, d in zip(net.success, net.detection, strict=True)]


def _branches(net: ActionNetwork, tables: tuple[PhaseTable, PhaseTable, PhaseTable]) -> Any:
    """What the enumeration branches on, per action (``tables``: :func:`_phase_tables`).

    Which actions take no time, which phase rates of going on and of completing
    are positive, and which actions can fail and which can pass.  Networks that
    agree here (and on the DAG and the checks) have the same states and
    transitions: it is both the builder's and :func:`_structure`'s.
    """
    _, advance, finish = tables
    success = _checked_success(net)
    return (
        tuple(bool(t == 0) for t in net.time),
        tuple(tuple(v > 0 for v in row) for row in advance),
        tuple(tuple(v > 0 for v in row) for row in finish),
        tuple(r < 1 for r in success),
        tuple(r > 0 for r in success),
    )


def _predecessor_masks(net: ActionNetwork) -> list[int]:
    """Per action, the bit set of the actions it waits for."""
    return _masks(net.predecessors)


def _masks(predecessors: Sequence[Sequence[int]]) -> list[int]:
    return [sum(1 << p for p in preds) for preds in predecessors]


def _enabled_after(done: int, pred_mask: list[int]) -> list[int]:
    """The actions not in the done set ``done`` whose predecessors all are (they run)."""
    return [i for i, mask in enumerate(pred_mask) if not done >> i & 1 and mask & done == mask]


class _Builder:
    """Breadth-first enumeration of the reachable running states.

    With ``batch`` (networks of one structure, :func:`_structure`), every rate
    and probability is an array over the batch: the states and transitions
    are found once, their values for every network at once.
    """

    def __init__(
        self, net: ActionNetwork, max_states: int, batch: Sequence[ActionNetwork] = ()
    ) -> None:
        self.net = net
        self.max_states = max_states
        self.n = len(net.actions)
        self.all_done = (1 << self.n) - 1
        self.pred_mask = _predecessor_masks(net)
        tables = _phase_tables(net)
        self.rate: list[list[Any]]
        self.advance: list[list[Any]]
        self.finish: list[list[Any]]
        self.rate, self.advance, self.finish = tables
        self.phase_count = [fit.phase_count for fit in net.phase_types]
        #: What the enumeration branches on (the same for every network of a batch).
        self.instant, self.can_advance, self.can_finish, self.can_fail, self.can_pass = _branches(
            net, tables
        )
        self.detection_index = {
            a: d for d, a in enumerate(i for i in range(self.n) if net.detection[i])
        }
        #: An action's success (1 for an action that is no check); arrays over a batch.
        self.success: list[Any] = _checked_success(net)
        self.setup_rate: Any = 1.0 / net.setup_time
        self.troubleshooting_rate: Any = 1.0 / net.troubleshooting_time
        self.recovery_time: Any = net.troubleshooting_time + net.setup_time
        self.total: Any = math.fsum
        if batch:
            self._take_values(batch)
        self.index: dict[State, int] = {}
        self.order: list[State] = []
        self._closures: dict[tuple[int, tuple[tuple[int, int], ...]], list[Outcome]] = {}
        self._enabled: dict[int, list[int]] = {}

    def _take_values(self, batch: Sequence[ActionNetwork]) -> None:
        """Rates, successes and recovery rates as arrays over the batch (one structure)."""
        tables = [_phase_tables(other) for other in batch]

        def stacked(t: int) -> list[list[NDArray[np.float64]]]:
            """Table t (rate, advance, finish): per action and phase, its values over the batch."""
            first = tables[0][t]
            return [
                [np.array([table[t][i][j] for table in tables]) for j in range(len(first[i]))]
                for i in range(self.n)
            ]

        self.rate, self.advance, self.finish = stacked(0), stacked(1), stacked(2)
        self.success = [
            np.array([float(o.success[i]) for o in batch]) if self.net.detection[i] else 1.0
            for i in range(self.n)
        ]
        setup = np.array([o.setup_time for o in batch])
        troubleshooting = np.array([o.troubleshooting_time for o in batch])
        self.setup_rate, self.troubleshooting_rate = 1.0 / setup, 1.0 / troubleshooting
        self.recovery_time = troubleshooting + setup
        self.total = _array_sum

    def enabled(self, done: int) -> list[int]:
        found = self._enabled.get(done)
        if found is not None:
            return found
        found = self._enabled[done] = _enabled_after(done, self.pred_mask)
        return found

    def state_id(self, state: State) -> int:
        found = self.index.get(state)
        if found is None:
            if len(self.index) + 2 > self.max_states:
                raise StateSpaceTooLarge(
                    f"the concurrent chain has more than {self.max_states:,} states", _ADVICE
                )
            found = self.index[state] = len(self.order)
            self.order.append(state)
        return found

    def close(self, done: int, phases: dict[int, int]) -> list[Outcome]:
        """Complete zero-time actions at once; the outcomes with their probabilities."""
        key = (done, tuple(sorted(phases.items())))
        cached = self._closures.get(key)
        if cached is not None:
            return cached
        zero = next((i for i in phases if self.instant[i]), None)
        if zero is None:
            outcomes: list[Outcome] = [
                (1.0, (done, tuple(phases[i] for i in sorted(phases))), 0, -1)
            ]
        else:
            outcomes = self.complete(done, phases, zero, 1.0)
        self._closures[key] = outcomes
        return outcomes

    def complete(
        self, done: int, phases: dict[int, int], action: int, probability: float
    ) -> list[Outcome]:
        """Action ``action`` finishes (with ``probability``): branch on its success."""
        out: list[Outcome] = []
        r = self.success[action]
        if self.can_fail[action]:
            out.append((probability * (1 - r), None, 0, self.detection_index[action]))
        if self.can_pass[action]:
            after = done | 1 << action
            if after == self.all_done:
                out += [
                    (probability * r * p, target, products + 1, failed)
                    for p, target, products, failed in self.start()
                ]
            else:
                running = {i: ph for i, ph in phases.items() if i != action}
                for i in self.enabled(after):
                    running.setdefault(i, 0)
                out += [
                    (probability * r * p, target, products, failed)
                    for p, target, products, failed in self.close(after, running)
                ]
        return out

    def start(self) -> list[Outcome]:
        return self.close(0, dict.fromkeys(self.enabled(0), 0))

    def transitions(self, state: State) -> list[tuple[float, Outcome]]:
        """(rate, outcome) of every event out of a running state."""
        done, phase_values = state
        running = dict(zip(self.enabled(done), phase_values, strict=True))
        events: list[tuple[float, Outcome]] = []
        for i, phase in running.items():
            if phase + 1 < self.phase_count[i] and self.can_advance[i][phase]:
                advanced = dict(running)
                advanced[i] = phase + 1
                target = (done, tuple(advanced[j] for j in sorted(advanced)))
                events.append((self.advance[i][phase], (1.0, target, 0, -1)))
            if self.can_finish[i][phase]:
                rate = self.finish[i][phase]
                events += [(rate, outcome) for outcome in self.complete(done, running, i, 1.0)]
        return events

    def exit_rate(self, state: State) -> Any:
        """The total rate out of a running state: sum of lambda_j over the running actions."""
        done, phase_values = state
        return self.total(
            self.rate[i][phase] for i, phase in zip(self.enabled(done), phase_values, strict=True)
        )

    def level(self, state: State) -> int:
        """Phases passed: n_i per completed action plus the phase of each running one.

        Every transition inside an attempt raises it (going on by 1, completing
        from phase j by n_i - j), so ordering states by level is topological.
        """
        done, phase_values = state
        return sum(self.phase_count[i] for i in range(self.n) if done >> i & 1) + sum(phase_values)


class _Names(Sequence[str]):
    """The readable names of the states, made when asked for (large chains rarely are)."""

    def __init__(self, net: ActionNetwork, builder: _Builder):
        self.net, self.order, self.builder = net, builder.order, builder

    def __len__(self) -> int:
        return len(self.order) + 2

    def name(self, index: int) -> str:
        if index < 2:
            return (SETUP, TROUBLESHOOTING)[index]
        done, phase_values = self.order[index - 2]
        net, builder = self.net, self.builder
        completed = [net.actions[i] for i in range(builder.n) if done >> i & 1]
        running = []
        for i, phase in zip(builder.enabled(done), phase_values, strict=True):
            k = builder.phase_count[i]
            running.append(net.actions[i] if k == 1 else f"{net.actions[i]} {phase + 1}/{k}")
        return f"done{{{','.join(completed)}}} running{{{', '.join(running)}}}"

    @overload
    def __getitem__(self, index: int) -> str: ...

    @overload
    def __getitem__(self, index: slice) -> list[str]: ...

    def __getitem__(self, index: int | slice) -> str | list[str]:
        if isinstance(index, slice):
            return [self.name(i) for i in range(len(self))[index]]
        if not -len(self) <= index < len(self):
            raise IndexError(index)
        return self.name(index % len(self))


class _Triplets:
    """(row, column, value) entries of a sparse matrix, kept as three lists."""

    def __init__(self) -> None:
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.values: list[float] = []

    def add(self, row: int, col: int, value: float) -> None:
        self.rows.append(row)
        self.cols.append(col)
        self.values.append(value)

    def matrix(
        self,
        shape: tuple[int, int],
        rows: NDArray[np.int64] | None = None,
        cols: NDArray[np.int64] | None = None,
    ) -> sparse.csr_matrix:
        """The matrix, with row i moved to ``rows[i]`` and column j to ``cols[j]`` if given."""
        from scipy import sparse

        row = np.array(self.rows, dtype=np.int64)
        col = np.array(self.cols, dtype=np.int64)
        return sparse.csr_matrix(
            (
                np.array(self.values, dtype=float),
                (row if rows is None else rows[row], col if cols is None else cols[col]),
            ),
            shape=shape,
        )


@dataclass
class _Edges:
    """Transitions as they are found, by kind."""

    generator: _Triplets
    forward: _Triplets  # within an attempt: running -> running
    start: dict[int, float]  # probability of each running state at the start of an attempt
    completion: dict[int, float]
    failures: _Triplets  # (source, detection action, rate)
    start_failure: dict[int, float]  # probability that an attempt fails at its start
    attempt_failure: dict[int, float] = field(default_factory=dict)  # no product first


def _record(edges: _Edges, source: int, rate: float, outcome: Outcome, column: int) -> None:
    probability, target, products, failed = outcome
    flow = rate * probability
    edges.generator.add(source, column, flow)
    if products:
        edges.completion[source] = edges.completion.get(source, 0.0) + flow * products
    elif target is not None:
        edges.forward.add(source, column, flow)
    if failed >= 0:
        edges.failures.add(source, failed, flow)
        if not products:
            edges.attempt_failure[source] = edges.attempt_failure.get(source, 0.0) + flow


def count_states(net: ActionNetwork, limit: int = DEFAULT_MAX_STATES) -> int:
    """The number of states of the concurrent chain, counted without building it.

    :func:`count_dag_states` of the network's DAG and fitted phase counts.
    """
    passable = passable_actions(net.detection, net.success)
    return count_dag_states(net.predecessors, net.time, net.phases, passable, limit)


def passable_actions(
    detection: Sequence[bool] | NDArray[np.bool_], success: Sequence[float] | NDArray[np.float64]
) -> list[bool]:
    """Whether each action can complete and let the attempt go on (a check of success 0 cannot)."""
    return [not d or float(r) > 0 for d, r in zip(detection, success, strict=True)]


def count_dag_states(
    predecessors: Sequence[Sequence[int]],
    time: Sequence[float] | NDArray[np.float64],
    phases: Sequence[int] | NDArray[np.int64],
    passable: Sequence[bool],
    limit: int = DEFAULT_MAX_STATES,
) -> int:
    """The concurrent chain's state count from the plan's DAG and each action's phase count.

    Running states with done set D number the product of the phases of the
    actions D enables (each runs through its phases independently), so the
    count is 2 + sum over the reachable, non-vanishing done sets of that
    product.  A done set is reached through actions that can pass
    (``passable``: a check of success 0 only ever fails).  Counting stops
    once it passes ``limit``.  No phase-type fit is needed, so a caller can
    refuse a chain before fitting thousand-phase times.

    A done set that enables a zero-time action is vanishing: the chain leaves
    it at once, and where it goes does not depend on which enabled zero-time
    action completes first (completing one only enables more, so the
    zero-time closure of a done set is one set).  So only one of them is
    followed, as the builder does; following every order would visit all
    2^n subsets of n parallel zero-time actions, counting none of them.

    Examples
    --------
    Two actions side by side, of 3 and 4 phases, then a third of 2:

    >>> count_dag_states([(), (), (0, 1)], [1.0, 1.0, 1.0], [3, 4, 2], [True] * 3)
    23

    (setup and troubleshooting, 3 x 4 with both running, 4 and 3 with one
    done, 2 for the third: 2 + 12 + 4 + 3 + 2.)
    """
    all_done = (1 << len(predecessors)) - 1
    pred_mask = _masks(predecessors)
    counts = [int(k) for k in phases]
    seen = {0}
    frontier = [0]
    total = 2
    while frontier and total <= limit:
        done = frontier.pop()
        enabled = _enabled_after(done, pred_mask)
        instant = next((i for i in enabled if time[i] == 0), None)
        if instant is None:
            total += math.prod(counts[i] for i in enabled)
        for i in enabled if instant is None else [instant]:
            after = done | 1 << i
            if passable[i] and after != all_done and after not in seen:
                seen.add(after)
                frontier.append(after)
    return total


def build_chain(net: ActionNetwork, max_states: int = DEFAULT_MAX_STATES) -> ConcurrentChain:
    """Enumerate the reachable states of the concurrent semantics and their rates.

    State 0 is setup, state 1 troubleshooting, the others running states in
    order of :meth:`_Builder.level` (phases passed; breadth-first order from
    the start of an episode among equal levels).  Every transition inside an
    attempt raises the level, so that order is topological for the attempt
    graph (used by :func:`solve_chain`).

    Raises
    ------
    StateSpaceTooLarge
        More than ``max_states`` reachable states.
    """
    builder, edges, exit_rates = _enumerate(net, max_states)
    return _assemble(net, builder, edges, exit_rates)


def _enumerate(
    net: ActionNetwork, max_states: int, batch: Sequence[ActionNetwork] = ()
) -> tuple[_Builder, _Edges, NDArray[np.float64]]:
    """Every reachable state and transition, in discovery order, and each state's exit rate.

    With ``batch`` (networks of ``net``'s structure) every value is an array over it.
    """
    expected = count_states(net, max_states)
    if expected > max_states:
        raise StateSpaceTooLarge(
            f"the concurrent chain would have more than {max_states:,} states", _ADVICE
        )
    builder = _Builder(net, max_states, batch)
    offset = 2
    edges = _Edges(_Triplets(), _Triplets(), {}, {}, _Triplets(), {})

    def column(target: State | None) -> int:
        return 1 if target is None else builder.state_id(target) + offset

    for outcome in builder.start():
        probability, target, _, failed = outcome
        _record(edges, 0, builder.setup_rate, outcome, column(target))
        if target is None:
            edges.start_failure[failed] = edges.start_failure.get(failed, 0.0) + probability
        else:
            key = column(target)
            edges.start[key] = edges.start.get(key, 0.0) + probability
    edges.generator.add(1, 0, builder.troubleshooting_rate)
    exit_rates = [builder.setup_rate, builder.troubleshooting_rate]
    k = 0
    while k < len(builder.order):
        state = builder.order[k]
        exit_rates.append(builder.exit_rate(state))
        for rate, outcome in builder.transitions(state):
            _record(edges, k + offset, rate, outcome, column(outcome[1]))
        k += 1
    return builder, edges, np.asarray(exit_rates)


def renewal_apr(net: ActionNetwork, max_states: int = DEFAULT_MAX_STATES) -> float:
    """The APR of :func:`solve_chain`, computed from the transitions without scipy.

    The same renewal-reward argument: the expected visits of an attempt solve
    (I - P^T) v = p0, and APR = S / E with S = sum_s v_s c_s / lambda_s and
    E = sum_s v_s / lambda_s + F (tR + t0) / s0.  Every transition inside an
    attempt raises the level (:meth:`_Builder.level`), so the visits are
    final once every lower level has passed its share on:

        v_t = p0_t + sum over levels below t of v_s P_st,

    one vectorised step per level.  No matrix is assembled, so a caller that
    needs only the APR (the semantics-gap check of ``validate``) does not
    import scipy.sparse, about 0.15 s of CPU.  A test holds it to
    :func:`solve_chain` on random networks.

    Raises
    ------
    StateSpaceTooLarge
        More than ``max_states`` reachable states.
    """
    builder, edges, exit_rates = _enumerate(net, max_states)
    visits = np.zeros(len(builder.order) + 2)
    for state, value in edges.start.items():
        visits[state] += value
    passed = float(visits[2:].sum())
    if passed == 0:  # every start fails: the cell only recovers
        return 0.0
    visits /= passed
    _pass_visits_on(visits, builder, edges.forward, exit_rates)
    dwell = visits / exit_rates
    dwell[:2] = 0.0
    success = math.fsum(dwell[state] * value for state, value in edges.completion.items())
    failed = np.asarray(edges.failures.rows, dtype=np.int64)
    failure = float(dwell[failed] @ np.asarray(edges.failures.values, dtype=float))
    return float(success / _cycle(dwell, failure, passed, builder.recovery_time))


#: Networks whose APRs :func:`renewal_aprs` computes together (bounds its arrays' memory).
BATCH_NETWORKS = 512


def _array_sum(values: Any) -> NDArray[np.float64]:
    """The sum of arrays over a batch (the exit rate of a state in every network)."""
    total: NDArray[np.float64] = np.sum(list(values), axis=0)
    return total


def _structure(net: ActionNetwork) -> tuple[Any, ...]:
    """What the enumeration depends on: networks that agree here have the same states.

    The DAG, which actions are checks (whose successes are read at all), and
    what the builder branches on (:func:`_branches`).
    """
    return (
        net.actions,
        net.predecessors,
        tuple(bool(d) for d in net.detection),
        _branches(net, _phase_tables(net)),
    )


def renewal_aprs(
    nets: Sequence[ActionNetwork], max_states: int = DEFAULT_MAX_STATES
) -> NDArray[np.float64]:
    """:func:`renewal_apr` of many networks, each structure enumerated once.

    Networks of one :func:`_structure` (a bootstrap's draws: the same plan
    with other times and success rates) share their states and transitions;
    only the values differ, so the states are found once and the visits of
    up to BATCH_NETWORKS networks are passed on together, one column each.
    A test holds every APR to :func:`renewal_apr` of its network alone.

    Raises
    ------
    StateSpaceTooLarge
        A network whose chain has more than ``max_states`` states.
    """
    out = np.empty(len(nets))
    groups: dict[tuple[Any, ...], list[int]] = {}
    for k, net in enumerate(nets):
        groups.setdefault(_structure(net), []).append(k)
    for members in groups.values():
        for first in range(0, len(members), BATCH_NETWORKS):
            chunk = members[first : first + BATCH_NETWORKS]
            if len(chunk) == 1:  # alone: the scalar solve, without the arrays' overhead
                out[chunk] = renewal_apr(nets[chunk[0]], max_states)
            else:
                out[chunk] = _batch_apr([nets[k] for k in chunk], max_states)
    return out


def _batch_apr(nets: Sequence[ActionNetwork], max_states: int) -> NDArray[np.float64]:
    """The APR of each network of one structure, from one enumeration (see renewal_apr)."""
    builder, edges, exit_rates = _enumerate(nets[0], max_states, nets)
    visits = np.zeros((len(builder.order) + 2, len(nets)))
    for state, value in edges.start.items():
        visits[state] += value
    passed = visits[2:].sum(axis=0)
    produces = passed > 0  # else every start fails: the cell only recovers
    passed = np.where(produces, passed, 1.0)
    visits /= passed
    _pass_visits_on(visits, builder, edges.forward, exit_rates)
    dwell = visits / exit_rates
    dwell[:2] = 0.0
    success = _array_sum(dwell[state] * value for state, value in edges.completion.items())
    failed = np.asarray(edges.failures.rows, dtype=np.int64)
    flows = np.asarray(edges.failures.values, dtype=float).reshape(len(failed), len(nets))
    failure = (dwell[failed] * flows).sum(axis=0)
    cycle = _cycle(dwell, failure, passed, builder.recovery_time)
    aprs: NDArray[np.float64] = np.zeros(len(nets))
    np.divide(success, cycle, out=aprs, where=produces)
    return aprs


def _pass_visits_on(
    visits: NDArray[np.float64],
    builder: _Builder,
    forward: _Triplets,
    exit_rates: NDArray[np.float64],
) -> None:
    """Add v_s P_st to v_t over every transition s -> t inside an attempt (in place).

    Sources are taken a level at a time, lowest first: a state's visits are
    final once every lower level has passed its share on, as every
    transition inside an attempt raises the level.  Setup and
    troubleshooting (states 0 and 1) are never visited inside an attempt.
    """
    level = np.zeros(len(visits), dtype=np.int64)
    level[2:] = _levels(builder)
    source = np.asarray(forward.rows, dtype=np.int64)
    target = np.asarray(forward.cols, dtype=np.int64)
    exits = exit_rates[source]
    probability = np.asarray(forward.values, dtype=float).reshape(exits.shape) / exits
    by_level = np.argsort(level[source], kind="stable")
    source, target, probability = source[by_level], target[by_level], probability[by_level]
    bounds = np.flatnonzero(np.diff(level[source])) + 1
    for group in np.split(np.arange(len(source)), bounds):
        np.add.at(visits, target[group], visits[source[group]] * probability[group])


def _levels(builder: _Builder) -> NDArray[np.int64]:
    """The level (:meth:`_Builder.level`) of each running state, in ``builder.order``."""
    return np.array([builder.level(state) for state in builder.order], dtype=np.int64)


def _cycle(dwell: NDArray[np.float64], failure: Any, passed: Any, recovery: Any) -> Any:
    """The mean renewal cycle E = sum_s v_s / lambda_s + F (tR + t0) / s0.

    ``dwell`` holds v_s / lambda_s (zero for setup and troubleshooting),
    ``failure`` is F, the chance that an attempt fails, ``passed`` s0 and
    ``recovery`` tR + t0: each failure costs a recovery and 1 / s0 tries of
    the start on average.
    """
    return dwell.sum(axis=0) + failure / passed * recovery  # a column per network of a batch


def _level_order(builder: _Builder) -> NDArray[np.int64]:
    """new[s]: the index of state s once the running states are sorted by level (stable).

    Reorders ``builder.order`` to match; setup (0) and troubleshooting (1) stay.
    """
    order = np.argsort(_levels(builder), kind="stable")
    new = np.arange(len(order) + 2, dtype=np.int64)
    new[order + 2] = np.arange(2, len(order) + 2)
    builder.order[:] = [builder.order[k] for k in order.tolist()]
    return new


def _assemble(
    net: ActionNetwork, builder: _Builder, edges: _Edges, exit_rates: NDArray[np.float64]
) -> ConcurrentChain:
    from scipy import sparse

    n = len(builder.order) + 2
    new = _level_order(builder)
    off = edges.generator.matrix((n, n), new, new)
    off.setdiag(0.0)  # a product that restarts in the same state is a self-loop
    off.eliminate_zeros()
    q = (off - sparse.diags(np.asarray(off.sum(axis=1)).ravel())).tocsr()
    detections = tuple(net.actions[i] for i in range(builder.n) if net.detection[i])
    completion = np.zeros(n)
    for state, value in edges.completion.items():
        completion[new[state]] = value
    start = np.zeros(n)
    for state, value in edges.start.items():
        start[new[state]] = value
    moved_exit_rates = np.empty(n)
    moved_exit_rates[new] = exit_rates
    start_failure = np.zeros(len(detections))
    for d, value in edges.start_failure.items():
        start_failure[d] = value
    attempt_failure = np.zeros(n)
    for state, value in edges.attempt_failure.items():
        attempt_failure[new[state]] = value
    return ConcurrentChain(
        _Names(net, builder),
        q,
        completion,
        edges.failures.matrix((n, len(detections)), new),
        detections,
        0,
        1,
        edges.forward.matrix((n, n), new, new),
        moved_exit_rates,
        start,
        start_failure,
        net.setup_time,
        net.troubleshooting_time,
        attempt_failure,
    )


@dataclass(frozen=True)
class ChainSolution:
    """pi of a concurrent chain, its APR (1/s) and the failure flow of each detection action."""

    stationary: NDArray[np.float64]
    apr: float
    failure_flows: NDArray[np.float64]
    method: str


def solve_chain(chain: ConcurrentChain) -> ChainSolution:
    """Stationary distribution and APR by renewal-reward over the attempt graph.

    An attempt starts once an episode's start (its zero-time checks without
    predecessors, passed with probability s0 = sum of the start distribution)
    has succeeded, in the running states p0 = start / s0, and ends with a
    product or a failure.  Its transitions form a DAG in state order, so the
    expected visits v of the running states solve the lower-triangular system

        (I - P^T) v = p0,   P = embedded within-attempt transition probabilities,

    by forward substitution, which only adds non-negative terms.  With
    lambda_s the exit rate of state s, an attempt spends v_s / lambda_s in
    s, yields a product with probability S = sum_s v_s c_s / lambda_s and
    fails through detection action d with probability F_d (after a product,
    the restart's own checks may fail too: those failures are counted there).
    After each failure the cell recovers (tR + t0) and retries the start
    until it passes, 1 / s0 rounds on average, so a cycle lasts
    E = sum_s v_s / lambda_s + F (tR + t0) / s0 with F = sum_d F_d, and

        APR = S / E,  pi_s = v_s / (lambda_s E),  pi_setup = F t0 / (s0 E),
        pi_trouble = F tR / (s0 E),  phi_d = (F_d + F f_d / s0) / E,

    f_d the probability that start check d fails.  :func:`solve_chain_explicit`
    solves pi Q = 0 instead (the test oracle).
    """
    from scipy import sparse
    from scipy.sparse.linalg import spsolve_triangular

    rate = chain.exit_rates
    running = slice(2, chain.state_count)
    passed = float(chain.start[running].sum())
    method = (
        f"renewal-reward over the attempt graph of {chain.state_count} states "
        "(sparse triangular solve)"
    )
    if passed == 0:  # every start fails: the cell only recovers
        recovery = chain.troubleshooting_time + chain.setup_time
        pi = np.zeros(chain.state_count)
        pi[chain.setup_state] = chain.setup_time / recovery
        pi[chain.troubleshooting_state] = chain.troubleshooting_time / recovery
        return ChainSolution(pi, 0.0, chain.start_failure / recovery, method)
    probabilities = sparse.diags(1.0 / rate) @ chain.forward
    lower = (sparse.eye(chain.state_count) - probabilities.T).tocsr()[running, running]
    visits = np.zeros(chain.state_count)
    visits[running] = spsolve_triangular(lower, chain.start[running] / passed, lower=True)
    dwell = visits / rate
    dwell[:2] = 0.0
    success = float(dwell @ chain.completion)
    fail_by_action = np.asarray(chain.failures.T @ dwell, dtype=float).ravel()
    failure = float(fail_by_action.sum())
    rounds = failure / passed  # recoveries per attempt
    cycle = _cycle(dwell, failure, passed, chain.troubleshooting_time + chain.setup_time)
    pi = dwell / cycle
    pi[chain.setup_state] = rounds * chain.setup_time / cycle
    pi[chain.troubleshooting_state] = rounds * chain.troubleshooting_time / cycle
    flows = (fail_by_action + rounds * chain.start_failure) / cycle
    return ChainSolution(pi, success / cycle, flows, method)


@dataclass(frozen=True)
class AttemptStatistics:
    """One attempt of a concurrent chain, its start included.

    E[duration] (s), P(product) and P(the attempt aborts at each detection
    action), in ``chain.detection_actions`` order.
    """

    attempt_time: float
    success: float
    abort_probabilities: NDArray[np.float64]


def attempt_statistics(chain: ConcurrentChain) -> AttemptStatistics:
    """E[attempt], S and P(abort at d) of one attempt, from the start (troubleshooting excluded).

    With the unnormalised start distribution p0 (mass s0 = sum p0: the start's
    zero-time checks passed), (I - P^T) v = p0 as in :func:`solve_chain`, and

        E[attempt] = sum_s v_s / lambda_s,   S = sum_s v_s c_s / lambda_s,
        P(abort at d) = f_d + sum_s v_s phi_{s,d} / lambda_s - S f_d,

    f_d the chance that start check d fails: the failure rates phi of a state
    that completes a product include the next attempt's start failures
    (S f_d of them), which belong to the next attempt.  With no start check
    that can fail (f = 0) nothing is subtracted.
    """
    from scipy import sparse
    from scipy.sparse.linalg import spsolve_triangular

    rate = chain.exit_rates
    running = slice(2, chain.state_count)
    visits = np.zeros(chain.state_count)
    if float(chain.start[running].sum()) > 0:
        probabilities = sparse.diags(1.0 / rate) @ chain.forward
        lower = (sparse.eye(chain.state_count) - probabilities.T).tocsr()[running, running]
        visits[running] = spsolve_triangular(lower, chain.start[running], lower=True)
    dwell = visits / rate
    dwell[:2] = 0.0
    success = float(dwell @ chain.completion)
    within = np.asarray(chain.failures.T @ dwell, dtype=float).ravel()
    aborts = chain.start_failure + np.maximum(within - success * chain.start_failure, 0.0)
    return AttemptStatistics(float(dwell.sum()), success, aborts)


def solve_chain_explicit(chain: ConcurrentChain) -> ChainSolution:
    """Solve pi Q = 0 from the generator alone, without the renewal argument.

    The recurrent class is the one closed strongly connected component
    (transient states get pi = 0).  GTH up to DENSE_SOLVE_MAX_STATES
    recurrent states; above, a sparse LU solve of Q^T pi = 0 with one
    balance equation replaced by sum(pi) = 1.
    """
    recurrent = _closed_class(chain.generator)
    sub = chain.generator[recurrent][:, recurrent]
    pi = np.zeros(chain.state_count)
    if len(recurrent) <= DENSE_SOLVE_MAX_STATES:
        pi[recurrent] = stationary_explicit(sub.toarray())
        method = f"GTH on the {len(recurrent)} recurrent states"
    else:
        from scipy.sparse.linalg import spsolve

        a = sub.T.tolil()
        a[-1, :] = np.ones(len(recurrent))
        b = np.zeros(len(recurrent))
        b[-1] = 1.0
        solved = np.maximum(np.asarray(spsolve(a.tocsc(), b), dtype=float), 0.0)
        pi[recurrent] = solved / solved.sum()
        method = f"sparse LU on the {len(recurrent)} recurrent states"
    flows = np.asarray(chain.failures.T @ pi, dtype=float).ravel()
    return ChainSolution(pi, float(pi @ chain.completion), flows, method)


def _closed_class(q: sparse.csr_matrix) -> NDArray[np.intp]:
    from scipy.sparse.csgraph import connected_components

    rates = q.copy()
    rates.setdiag(0.0)
    rates.eliminate_zeros()
    count, labels = connected_components(rates, directed=True, connection="strong")
    sources, targets = rates.nonzero()
    leaving = set(labels[sources[labels[sources] != labels[targets]]].tolist())
    closed = [c for c in range(count) if c not in leaving]
    if len(closed) != 1:
        raise ChainError(
            f"the chain has {len(closed)} closed classes; a task-plan chain must be a unichain"
        )
    return np.flatnonzero(labels == closed[0])


def network_from_lists(
    actions: Sequence[str],
    predecessors: Sequence[Sequence[int]],
    time: Sequence[float],
    success: Sequence[float],
    detection: Sequence[bool],
    cv: Sequence[float],
    setup_time: float,
    troubleshooting_time: float,
) -> ActionNetwork:
    """An :class:`ActionNetwork` from plain lists, each time fitted exactly to its mean and cv.

    The fits are :func:`~collabassess.markov.phasetype.fit_many` (mean and cv
    matched exactly; a zero time is instant, whatever its cv).
    """
    time_a = np.asarray(time, dtype=float)
    return ActionNetwork(
        tuple(actions),
        tuple(tuple(p) for p in predecessors),
        time_a,
        np.asarray(success, dtype=float),
        np.asarray(detection, dtype=bool),
        fit_many(np.where(time_a > 0, time_a, 0.0), np.asarray(cv, dtype=float)),
        float(setup_time),
        float(troubleshooting_time),
    )


def running_actions(chain: ConcurrentChain) -> sparse.csr_matrix:
    """Which actions run in each state: a 0/1 matrix (states, actions).

    An action runs in a running state from the moment it is enabled until it
    completes (or the attempt aborts); zero-time actions never run, and nothing
    runs in setup or troubleshooting.
    """
    from scipy import sparse

    names = chain.states
    if not isinstance(names, _Names):
        raise ChainError("the chain does not list its running states")
    rows: list[int] = []
    cols: list[int] = []
    for k, (done, _) in enumerate(names.order):
        running = names.builder.enabled(done)
        rows += [k + 2] * len(running)
        cols += running
    return sparse.csr_matrix(
        (np.ones(len(rows)), (rows, cols)), shape=(chain.state_count, names.builder.n)
    )
