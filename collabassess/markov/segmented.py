"""The concurrent semantics solved exactly, block by block, without the product state space.

The process is the one of :mod:`collabassess.markov.concurrent`: every action
starts when its predecessors have finished, takes an independent phase-type
time, and a failing detection action aborts the attempt at once.  By
renewal-reward only two things about an attempt are needed,

    S = prod_d r_d,   E = E[attempt] + (1 - S)(tR + t0),   APR = S / E,
    phi_d = P(the attempt aborts at d) / E,

and this module computes E[attempt] and P(abort at d) without enumerating
the states of all actions at once.

**Blocks.**  A position k of the topological order is a *cut* when every
action before it is an ancestor of every action after it: at that instant
everything before has finished and nothing after has started (in any
topological order, so the cuts are found from the ancestor sets alone).
Between two consecutive cuts lies a *block*.  Once an attempt reaches a block
nothing runs but the block, and the durations are independent, so the block
runs as if alone:

    E[attempt] = sum_b P(reach b) E_b,   P(reach b+1) = P(reach b) prod_{d in b} r_d,
    P(abort at d) = P(reach the block of d) P_b(d is the block's first failure).

**Parallel chains.**  A block whose actions form independent chains (lanes
that meet only at the block's ends) has, per chain b, a *lane chain*: its
actions' Coxian phases in a row, absorbed in "done" or "failed at d".  With
T_b(t) = P(b still running), F_b(t) = P(b done) and phi_{b,d} the density of
failing at d,

    E_b = int_0^inf [prod_b (T_b + F_b) - prod_b F_b] dt,
    P(abort first at d in b) = int_0^inf phi_{b,d} prod_{b' != b} (T_b' + F_b') dt.

Each lane chain is uniformised at its own rate L_b (its largest phase rate):
with x_b(n) its state after n steps of the DTMC P_b = I + Q_b / L_b, every
branch function is sum_n Pois(n; L_b t) x_b(n).  Two branches A, B combine
exactly, since Pois(n; L_A t) Pois(m; L_B t) = Pois(n + m; L t) Binom(n; n + m, p)
with L = L_A + L_B and p = L_A / L:

    c_AB(N) = sum_n Binom(n; N, p) c_A(n) c_B(N - n),

a sequence of the combination's uniformised steps, which combines with the
next branch in the same way; at the end int_0^inf Pois(N; L t) dt = 1 / L.
The combination carries, per step N, the mass still *running* (T T + T F + F T,
built as T_A (T_B + F_B) + F_A T_B: sums of non-negative products, no
cancellation), *done* (F F), the failure flow of every check (its mass per
step, p phi_A (T_B + F_B) for a check of A) and an upper bound R(N) on the
expected number of steps still to come, R_AB(N) = sum Binom (R_A / p + R_B / q);
for one branch R(n) = x_b(n) m_b exactly, m_b = (I - P_b)^{-1} 1 the expected
remaining steps per state.  Then

    E_b = sum_N run(N) / L,   P(abort at d) = sum_N flow_d(N).

**Truncation, stated.**  A lane chain is stepped, and a combination summed,
until R(N) <= EPS_STEPS; the rest is counted as done.  That moves at most
R(N) of probability and changes E by at most R(N) (1 / L + sum_b E[T_b]) s
(the remaining steps, and the other branches' time should the forced finish
have been a failure).  Binomial weights are summed over the Bernstein band
|n - Np| <= l/3 + sqrt(l^2/9 + 2 l N p q), l = ln(2 / EPS_BAND), outside which
their mass is below EPS_BAND per step.  Each block reports both bounds (s and
probability); with the constants here they are near 1e-15 relative.  A
binomial weight is pmf(mode) (Loader's saddle-point form, a few ulps) times
a cumulative product of the ratios pmf(n +- 1) / pmf(n) taken outward from
the mode: positive factors only, so the weights that matter are good to
~1e-15 relative.  The sums run over one rectangle of n per chunk of N, so
a(n) is shared by the rows and b(N - n) is a Hankel view: nothing is copied.
A lane of one timed action whose phases all run at its rate passes one phase
per step, and is written down in closed form.

**Why this and not the product chain.**  The product chain of a block of B
lanes of k phases has ~k^B states (two arms of 1112 phases: 1.2 M per
block); here the work is the lanes' phases times their steps, plus, per
combination, its steps times the band 2H ~ 20 sd (two such arms: ~1.5 M
multiply-adds, no state space, no linear solve).  Blocks of the same
content (variants of a sweep) are solved once (``_CACHE``).

**Other blocks** (an inner barrier among some of the lanes, N-shaped plans)
are solved by the product chain of :mod:`collabassess.markov.concurrent` on
the block alone, refused (:class:`StateSpaceTooLarge`) above ``max_states``.

**Zero-time actions** complete at the instant they are enabled (a zero-time
check still fails with 1 - r).  Those enabled at a block's start complete in
the order the product chain's builder uses (first enabled first, newly
enabled ones queued last), so per-check abort probabilities equal the full
chain's; after a timed action they run at its completion.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import ChainError
from collabassess.markov.concurrent import (
    DEFAULT_MAX_STATES,
    ActionNetwork,
    StateSpaceTooLarge,
    attempt_statistics,
    build_chain,
    count_states,
)
from collabassess.markov.phasetype import Coxian

__all__ = [
    "EPS_BAND",
    "EPS_STEPS",
    "MAX_WORK",
    "Block",
    "BlockSolution",
    "SegmentedSolution",
    "StateSpaceTooLarge",
    "chains_work",
    "combination_steps",
    "lane_time",
    "segment_blocks",
    "solve_segmented",
]

#: A lane chain or a combination is truncated once the expected steps still to come are below this.
EPS_STEPS = 1e-16
#: Binomial mass left out of the band of each step.
EPS_BAND = 1e-20
#: Elements of one chunk of the binomial band (bounds the memory of a combination).
CHUNK_ELEMENTS = 1 << 17
#: A lane chain that has not finished after this many steps is refused.
MAX_STEPS = 50_000_000
#: Estimated work of a variant's blocks of parallel chains (array elements touched) above which
#: it is refused before any step is taken (benchmarks/bench_concurrent.py prints the time per
#: unit).
MAX_WORK = 5e9
#: The fixed cost of one lane-chain step (a few small numpy calls), in array elements.
STEP_COST = 2_000
#: The cost of one chunk of a combination's rows beyond its array work (calls, small arrays),
#: in array operations: about 0.3 ms on the development machine.
CHUNK_COST = 25_000

SINGLE, CHAINS, PRODUCT = "single", "chains", "product-chain"


def _phase_type(net: ActionNetwork, i: int) -> Coxian:
    """Action i's Coxian time (i takes time)."""
    return net.phase_types[i]


# --- blocks -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """Consecutive actions between two cuts of the DAG (indices into the network).

    ``kind`` is "single" (one action), "chains" (independent chains, listed in
    ``branches`` in order) or "product-chain" (anything else).
    """

    members: tuple[int, ...]
    kind: str
    branches: tuple[tuple[int, ...], ...]


def _ancestors(predecessors: Sequence[Sequence[int]]) -> list[int]:
    """Bit masks of every action's ancestors (topological order)."""
    out: list[int] = []
    for i, preds in enumerate(predecessors):
        mask = 0
        for p in preds:
            if not 0 <= p < i:
                raise ChainError("actions must be listed in topological order")
            mask |= out[p] | 1 << p
        out.append(mask)
    return out


def _cuts(ancestors: Sequence[int]) -> list[int]:
    """Positions k where actions 0..k-1 are ancestors of every action from k on."""
    n = len(ancestors)
    # Leading ancestors of j: the index of the lowest bit not set in its ancestor mask.
    leading = [((a + 1) & ~a).bit_length() - 1 for a in ancestors]
    cuts, smallest = [n], n
    for k in range(n - 1, 0, -1):
        smallest = min(smallest, leading[k])
        if smallest >= k:
            cuts.append(k)
    return [0, *reversed(cuts)]


def _inner_predecessors(
    net: ActionNetwork, members: range, ancestors: Sequence[int]
) -> dict[int, tuple[int, ...]]:
    """Each member's predecessors inside the block, without those implied by another."""
    inner = {}
    for i in members:
        preds = [p for p in net.predecessors[i] if p in members]
        inner[i] = tuple(p for p in preds if not any(ancestors[q] >> p & 1 for q in preds))
    return inner


def _classify(net: ActionNetwork, members: range, ancestors: Sequence[int]) -> Block:
    if len(members) == 1:
        return Block(tuple(members), SINGLE, ((members[0],),))
    inner = _inner_predecessors(net, members, ancestors)
    successors: dict[int, list[int]] = {i: [] for i in members}
    for i, preds in inner.items():
        for p in preds:
            successors[p].append(i)
    if any(len(p) > 1 for p in inner.values()) or any(len(s) > 1 for s in successors.values()):
        return Block(tuple(members), PRODUCT, ())
    branches = []
    for source in (i for i in members if not inner[i]):
        branch = [source]
        while successors[branch[-1]]:
            branch.append(successors[branch[-1]][0])
        branches.append(tuple(branch))
    return Block(tuple(members), CHAINS, tuple(branches))


def segment_blocks(net: ActionNetwork) -> tuple[Block, ...]:
    """The blocks between the cuts of the network's DAG, in order.

    Position k of the topological order is a cut when every action before k
    is an ancestor of every action from k on.

    Raises
    ------
    ChainError
        The actions are not in topological order.
    """
    ancestors = _ancestors(net.predecessors)
    cuts = _cuts(ancestors)
    return tuple(_classify(net, range(a, b), ancestors) for a, b in itertools.pairwise(cuts))


# --- zero-time actions at a block's start --------------------------------------------------


@dataclass(frozen=True)
class _Instant:
    """What happens at a block's first instant: aborts per check, the mass that goes on."""

    aborts: dict[int, float]
    passed: float
    completed: frozenset[int]


def _failure(net: ActionNetwork, i: int) -> float:
    return 1.0 - float(net.success[i]) if net.detection[i] else 0.0


def _instant_start(net: ActionNetwork, members: Sequence[int]) -> _Instant:
    """Complete the zero-time actions enabled at the block's start, as the chain builder does.

    The builder completes the first zero-time action among the running ones
    (those enabled at the start in index order, newly enabled ones appended);
    the order does not depend on the outcomes, as a failure ends the attempt.
    """
    inside = set(members)
    preds = {i: [p for p in net.predecessors[i] if p in inside] for i in members}
    completed: set[int] = set()
    queue = [i for i in members if not preds[i]]
    aborts: dict[int, float] = {}
    passed = 1.0
    while passed > 0:
        zero = next((i for i in queue if net.time[i] == 0), None)
        if zero is None:
            break
        failure = _failure(net, zero)
        if failure > 0:
            aborts[zero] = passed * failure
            passed *= 1.0 - failure
        queue.remove(zero)
        completed.add(zero)
        queue += [
            i
            for i in members
            if i not in completed and i not in queue and all(p in completed for p in preds[i])
        ]
    return _Instant(aborts, passed, frozenset(completed))


# --- lane chains ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Lane:
    """A lane chain, or a combination of them, as sequences over its uniformised steps.

    Arrays cover steps 0..L; after L nothing runs, no check fails, and the
    done mass is ``done[L] + run[L]``.  ``flows[k, n]`` is the mass failing
    at ``checks[k]`` in step n -> n + 1, ``remaining[n]`` a bound on the
    expected steps still to come.  ``residual_time`` (s) and
    ``residual_mass`` add up what truncation and the binomial bands left out;
    ``mean_time`` is the sum of the branches' expected running times (s).
    """

    rate: float
    run: NDArray[np.float64]
    done: NDArray[np.float64]
    flows: NDArray[np.float64]
    checks: tuple[int, ...]
    remaining: NDArray[np.float64]
    residual_time: float
    residual_mass: float
    mean_time: float

    def padded(self) -> NDArray[np.float64]:
        """Rows run, done, alive = run + done, remaining, flows....

        One more column holds each row's value after L.
        """
        rows = np.vstack([self.run, self.done, self.run + self.done, self.remaining, self.flows])
        tail = np.zeros((len(rows), 1))
        tail[1:3] = self.done[-1] + self.run[-1]
        return np.hstack([rows, tail])


@dataclass(frozen=True)
class _LaneChain:
    """A branch's phases in a row, uniformised at ``rate`` (its largest phase rate).

    Per phase: the chance to stay, to move on to the action's next phase
    (``carry``), and to end the action (``end``).  The end of action
    ``leading[j]`` leads to phase ``target[j]`` (the next timed action's first)
    with chance ``go_on[j]``; ``exits`` are the chances per phase to leave
    (column 0 done, column k + 1 failed at ``checks[k]``).
    """

    rate: float
    stay: NDArray[np.float64]
    carry: NDArray[np.float64]
    end: NDArray[np.float64]
    starts: NDArray[np.int64]
    leading: NDArray[np.int64]
    target: NDArray[np.int64]
    go_on: NDArray[np.float64]
    exits: NDArray[np.float64]
    checks: tuple[int, ...]

    def step(
        self, state: NDArray[np.float64], after: NDArray[np.float64], spare: NDArray[np.float64]
    ) -> None:
        """``after`` = the state after one more step of the DTMC P = I + Q / rate."""
        np.multiply(self.stay, state, out=after)
        np.multiply(self.carry[:-1], state[:-1], out=spare[:-1])
        after[1:] += spare[:-1]
        if len(self.leading):
            np.multiply(self.end, state, out=spare)
            ends = np.add.reduceat(spare, self.starts)
            after[self.target] += self.go_on * ends[self.leading]

    def expected_steps(self) -> NDArray[np.float64]:
        """The expected steps to absorption from each phase, m = (I - P)^{-1} 1.

        P is upper triangular (phases only move on): one triangular solve.
        """
        from scipy import sparse
        from scipy.sparse.linalg import spsolve_triangular

        size = len(self.stay)
        bounds = [*self.starts, size]
        rows, cols, values = [], [], []
        for a, t, g in zip(self.leading, self.target, self.go_on, strict=True):
            phases = np.arange(bounds[a], bounds[a + 1])
            rows.append(phases)
            cols.append(np.full(len(phases), t))
            values.append(self.end[phases] * g)
        step = sparse.diags([self.stay, self.carry[:-1]], [0, 1], shape=(size, size), format="csr")
        if rows:
            jumps = (np.concatenate(values), (np.concatenate(rows), np.concatenate(cols)))
            step = step + sparse.csr_matrix(jumps, shape=(size, size))
        system = (sparse.eye(size, format="csr") - step).tocsr()
        return np.asarray(spsolve_triangular(system, np.ones(size), lower=False), dtype=float)


def _after(
    net: ActionNetwork, branch: Sequence[int], k: int
) -> tuple[list[tuple[int, float]], float, int]:
    """What follows the end of branch[k].

    The checks that may fail then (with their chances: branch[k] itself and
    the zero-time actions after it), the chance to go on, and the position of
    the next timed action (len(branch): the branch is done).
    """
    fails, go_on = [], 1.0
    j = k
    while True:
        failure = _failure(net, branch[j])
        if failure > 0:
            fails.append((branch[j], go_on * failure))
            go_on *= 1.0 - failure
        j += 1
        if j == len(branch) or net.time[branch[j]] > 0:
            return fails, go_on, j


def _lane_chain(net: ActionNetwork, branch: Sequence[int]) -> _LaneChain:
    """The lane chain of a branch whose first action takes time."""
    timed = [k for k, a in enumerate(branch) if net.time[a] > 0]
    types = [_phase_type(net, branch[k]) for k in timed]
    rate = max(float(np.max(c.rates)) for c in types)
    share = np.concatenate([np.asarray(c.rates, dtype=float) / rate for c in types])
    onward = np.concatenate([np.append(c.continue_probability, 0.0) for c in types])
    starts = np.cumsum([0] + [len(c.rates) for c in types[:-1]]).astype(np.int64)
    bounds = [*starts, len(share)]
    checks = sorted({a for a in branch if _failure(net, a) > 0})
    exits = np.zeros((len(share), len(checks) + 1))
    leading, target, go_on = [], [], []
    for j, k in enumerate(timed):
        fails, chance, following = _after(net, branch, k)
        phases = slice(bounds[j], bounds[j + 1])
        end = share[phases] * (1.0 - onward[phases])
        if following < len(branch):
            leading.append(j)
            target.append(starts[timed.index(following)])
            go_on.append(chance)
        else:
            exits[phases, 0] = end * chance
        for d, c in fails:
            exits[phases, checks.index(d) + 1] += end * c
    return _LaneChain(
        rate,
        1.0 - share,
        share * onward,
        share * (1.0 - onward),
        starts,
        np.array(leading, dtype=np.int64),
        np.array(target, dtype=np.int64),
        np.array(go_on, dtype=float),
        exits,
        tuple(checks),
    )


def _branch_lane(net: ActionNetwork, branch: Sequence[int]) -> _Lane:
    """Step a branch's lane chain until fewer than EPS_STEPS steps are expected to remain.

    R(n) = x(n) m is exact, so the truncation leaves out R(L) steps and at most
    R(L) of probability.
    """
    chain = _lane_chain(net, branch)
    if not np.any(chain.stay) and not len(chain.leading):
        return _walk_lane(chain)
    remaining = chain.expected_steps()
    size = len(remaining)
    state = np.zeros(size)
    state[0] = 1.0
    runs, outflows, lefts = [], [], []
    chunk, stepped, spare = 32, 0, np.empty(size)
    while stepped < MAX_STEPS:
        chunk = min(2 * chunk, max(64, CHUNK_ELEMENTS // size))
        stepped += chunk
        block = np.empty((chunk + 1, size))
        block[0] = state
        for j in range(chunk):
            chain.step(block[j], block[j + 1], spare)
        state = block[chunk].copy()
        block = block[:chunk]
        runs.append(block.sum(axis=1))
        outflows.append(block @ chain.exits)
        lefts.append(block @ remaining)
        if lefts[-1][-1] <= EPS_STEPS:
            break
    else:
        raise ChainError(f"a lane chain did not finish within {MAX_STEPS:,} steps")
    sequences = (np.concatenate(runs), np.concatenate(outflows), np.concatenate(lefts))
    return _lane_from_sequences(*sequences, chain.rate, chain.checks)


def _walk_lane(chain: _LaneChain) -> _Lane:
    """One timed action whose phases all run at the lane's rate: each step passes one phase.

    After n steps the lane is in phase n with the chance c_0 ... c_{n-1} of
    getting that far, so run(n) is that product, the outflow of step n its
    exits from phase n, and R(n) = sum_{j >= n} run(j) exactly (no truncation).
    """
    reach = np.concatenate([[1.0], np.cumprod(chain.carry[:-1])])
    size = len(reach)
    run = np.append(reach, 0.0)
    outflow = np.vstack([reach[:, None] * chain.exits, np.zeros((1, chain.exits.shape[1]))])
    left = np.cumsum(run[::-1])[::-1]
    return _lane_from_sequences(run, outflow, left, chain.rate, chain.checks, last=size)


def _lane_from_sequences(
    run: NDArray[np.float64],
    outflow: NDArray[np.float64],
    left: NDArray[np.float64],
    rate: float,
    checks: tuple[int, ...],
    last: int | None = None,
) -> _Lane:
    """A lane chain's lane from its running mass, outflows and R per step, cut at R <= EPS_STEPS."""
    last = int(np.argmax(left <= EPS_STEPS)) if last is None else last
    run, outflow, left = run[: last + 1], outflow[: last + 1], left[: last + 1]
    done = np.concatenate([[0.0], np.cumsum(outflow[:-1, 0])])
    return _Lane(
        rate,
        run,
        done,
        np.ascontiguousarray(outflow[:, 1:].T),
        checks,
        left,
        float(left[-1]) / rate,
        float(left[-1]),
        float(left[0]) / rate,
    )


# --- binomial combination ------------------------------------------------------------------


def _stirling_error(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """Stirling's error log n! - log(sqrt(2 pi n) (n / e)^n) for n >= 1 (Loader's stirlerr)."""
    from scipy.special import gammaln

    small = np.minimum(n, 15.0)
    exact = (
        gammaln(small + 1.0) - (small + 0.5) * np.log(small) + small - 0.5 * math.log(2 * math.pi)
    )
    nn = n * n
    series = (1 / 12 - (1 / 360 - (1 / 1260 - (1 / 1680 - 1 / 1188 / nn) / nn) / nn) / nn) / n
    return np.where(n <= 15.0, exact, series)


def _deviance(x: NDArray[np.float64], mean: NDArray[np.float64]) -> NDArray[np.float64]:
    """The deviance x log(x / mean) + mean - x without cancellation (Loader's bd0), x > 0.

    Near mean it is (x - mean) v + 2 x sum_j v^(2j+1) / (2j+1), v = (x - mean) / (x + mean).
    """
    v = (x - mean) / (x + mean)
    total, term, square = (x - mean) * v, 2.0 * x * v, v * v
    for j in range(1, 40):
        term = term * square
        total = total + term / (2 * j + 1)
        if not np.any(np.abs(term) > 1e-17 * np.abs(total)):
            break
    with np.errstate(divide="ignore", invalid="ignore"):
        direct = x * np.log(x / mean) + mean - x
    return np.where(np.abs(x - mean) < 0.1 * (x + mean), total, direct)


def _log_pmf(n: NDArray[np.int64], steps: NDArray[np.int64], p: float) -> NDArray[np.float64]:
    """The log of Binom(n; N, p) to a few ulps by Loader's saddle-point form (C. Loader, 2000).

    log pmf = stirlerr(N) - stirlerr(n) - stirlerr(N - n) - bd0(n, Np) - bd0(N - n, Nq)
    + log(N / (2 pi n (N - n))) / 2 for 0 < n < N; N log q at n = 0, N log p at n = N.
    """
    q = 1.0 - p
    x, big = n.astype(float), steps.astype(float)
    inner = (n > 0) & (n < steps)
    xi, ni = np.where(inner, x, 1.0), np.where(inner, big, 2.0)
    log_pmf = (
        _stirling_error(ni)
        - _stirling_error(xi)
        - _stirling_error(ni - xi)
        - _deviance(xi, ni * p)
        - _deviance(ni - xi, ni * q)
        + 0.5 * np.log(ni / (2 * math.pi * xi * (ni - xi)))
    )
    ends = np.where(n == 0, big * math.log1p(-p), big * math.log(p))
    return np.where(inner, log_pmf, ends)


def _half_width(steps: int, p: float) -> int:
    """H such that Binom(n; N, p) outside |n - mode| <= H has mass below EPS_BAND (N <= steps).

    Bernstein: P(|n - Np| >= t) <= 2 exp(-t^2 / (2 (N p q + t / 3))) = EPS_BAND at
    t = l/3 + sqrt(l^2/9 + 2 l N p q), l = ln(2 / EPS_BAND); the mode is within 1 of Np.
    """
    ell = math.log(2.0 / EPS_BAND)
    return math.ceil(ell / 3.0 + math.sqrt(ell * ell / 9.0 + 2.0 * ell * steps * p * (1.0 - p))) + 1


class _Workspace:
    """Flat buffers reused from chunk to chunk (fresh arrays are what costs most here)."""

    def __init__(self) -> None:
        self.buffers: dict[str, NDArray[Any]] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type = float) -> NDArray[Any]:
        size = math.prod(shape)
        found = self.buffers.get(name)
        if found is None or found.size < size:
            found = self.buffers[name] = np.empty(max(size, 1), dtype=dtype)
        return found[:size].reshape(shape)


def _weights(
    steps: NDArray[np.int64], low: int, width: int, p: float, work: _Workspace
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Binom(low + j; N, p) / pmf(mode) for N in ``steps`` (rows), j < width; pmf(mode) per row.

    The weights are 0 (or -0.0) past n = N.

    pmf(mode) by :func:`_log_pmf`; the rest are cumulative products of the
    ratios pmf(n + 1) / pmf(n) = (N - n) p / ((n + 1) q) right of the mode and
    pmf(n - 1) / pmf(n) = n q / ((N - n + 1) p) left of it, so every weight is
    a product of correctly rounded factors (no subtraction, no log-exp).
    """
    mode = np.minimum(np.floor((steps + 1) * p), steps).astype(np.int64)
    first, last = int(mode[0]) - low, int(mode[-1]) - low  # the modes' columns (non-decreasing)
    n = np.arange(low, low + width, dtype=float)
    big, centre = steps[:, None].astype(float), mode[:, None].astype(float)
    shape = (len(steps), width - first)  # right of the first mode
    mask, right = work.get("mask", shape, bool), work.get("right", shape)
    np.subtract(big, n[first:], out=right)
    right *= p / (1.0 - p) / (n[first:] + 1.0)
    np.copyto(right, 1.0, where=np.less(n[first:], centre, out=mask))
    np.cumprod(right, axis=1, out=right)  # prod of the ratios for mode <= n_i <= n_j
    shape = (len(steps), last + 1)  # left of the last mode
    mask, left = work.get("mask", shape, bool), work.get("left", shape)
    np.subtract(big + 1.0, n[: last + 1], out=left)
    with np.errstate(divide="ignore"):  # at n = N + 1, right of every mode: masked next
        np.divide(n[: last + 1] * ((1.0 - p) / p), left, out=left)
    np.copyto(left, 1.0, where=np.greater(n[: last + 1], centre, out=mask))
    np.cumprod(left[:, ::-1], axis=1, out=left[:, ::-1])  # prod for n_j <= n_i <= mode
    weights = work.get("weights", (len(steps), width))
    weights.fill(1.0)  # weights[j] = right[j - 1] left[j + 1], each 1 where not computed
    weights[:, first + 1 :] = right[:, :-1]
    weights[:, :last] *= left[:, 1:]
    return weights, np.exp(_log_pmf(mode, steps, p))


def _convolve(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    steps: NDArray[np.int64],
    p: float,
    work: _Workspace,
) -> NDArray[np.float64]:
    """The combination's rows at consecutive steps N: sums over n of Binom(n; N, p) a(n) b(N - n).

    ``a`` and ``b`` are :meth:`_Lane.padded` rows.  The sums run over one
    rectangle of n for all the rows, H around each row's mode; a(n) is then
    the same for every row and b(N - n) a Hankel view, so nothing is copied.
    The result's rows are run = run_A alive_B + done_A run_B, done =
    done_A done_B, A's flows p flow_A alive_B, B's flows q alive_A flow_B,
    and R = R_A / p + R_B / q.
    """
    from numpy.lib.stride_tricks import sliding_window_view

    half = _half_width(int(steps[-1]), p)
    mode = np.minimum(np.floor((steps + 1) * p).astype(np.int64), steps)
    low, high = max(0, int(mode[0]) - half), min(int(steps[-1]), int(mode[-1]) + half)
    width, rows = high - low + 1, len(steps)
    weights, scale = _weights(steps, low, width, p, work)
    ga = a[:, np.minimum(np.arange(low, high + 1), a.shape[1] - 1)]
    top = int(steps[0]) - low + rows - 1  # b[N - n] = local[(rows - 1 - r) + j], m = top - i
    local = b[:, np.clip(top - np.arange(rows + width - 1), 0, b.shape[1] - 1)]
    gb = sliding_window_view(local, width, axis=1)[:, ::-1]
    triple = "rn,n,rn->r"
    run = np.einsum(triple, weights, ga[0], gb[2]) + np.einsum(triple, weights, ga[1], gb[0])
    out = np.vstack(
        [
            run,
            np.einsum(triple, weights, ga[1], gb[1]),
            p * np.einsum("rn,kn,rn->kr", weights, ga[4:], gb[2]),
            (1.0 - p) * np.einsum("rn,n,krn->kr", weights, ga[2], gb[4:]),
            weights @ ga[3] / p + np.einsum("rn,rn->r", weights, gb[3]) / (1.0 - p),
        ]
    )
    out *= scale
    return out


def _combine(a: _Lane, b: _Lane) -> _Lane:
    """Two lanes (or combinations) side by side, as one sequence of steps at L_A + L_B.

    Rows are made in chunks (:func:`_chunk_rows`) until R(N) <= EPS_STEPS.
    """
    p = a.rate / (a.rate + b.rate)
    left, right = a.padded(), b.padded()
    work = _Workspace()
    parts: list[NDArray[np.float64]] = []
    start, half = 0, _half_width(64, p)
    while start < MAX_STEPS:
        half = _half_width(start + 4 * half, p)
        count = _chunk_rows(half)
        part = _convolve(left, right, np.arange(start, start + count, dtype=np.int64), p, work)
        parts.append(part)
        start += count
        if part[-1, -1] <= EPS_STEPS:
            break
    else:
        raise ChainError(f"a combination of lane chains did not finish within {MAX_STEPS:,} steps")
    return _combined(a, b, np.concatenate(parts, axis=1))


def _combined(a: _Lane, b: _Lane, rows: NDArray[np.float64]) -> _Lane:
    """The combination's lane from its convolved rows, cut where R <= EPS_STEPS."""
    last = int(np.argmax(rows[-1] <= EPS_STEPS))
    rows = rows[:, : last + 1]
    remaining = rows[-1]
    rate = a.rate + b.rate
    band = (last + 1) * EPS_BAND
    return _Lane(
        rate,
        rows[0],
        rows[1],
        rows[2:-1],
        a.checks + b.checks,
        remaining,
        a.residual_time + b.residual_time + float(remaining[-1]) / rate + 2 * band / rate,
        a.residual_mass + b.residual_mass + float(remaining[-1]) + band,
        a.mean_time + b.mean_time,
    )


# --- blocks solved -------------------------------------------------------------------------


@dataclass(frozen=True)
class BlockSolution:
    """One block, solved given the attempt reached it.

    ``time`` is its expected duration (s, up to its end or an abort),
    ``aborts`` the chance that each of its checks (by action index) is the
    attempt's first failure; ``sizes`` the lane-chain phases per branch (or
    the product chain's state count); ``neglected_time`` (s) and
    ``neglected_probability`` bound what truncation left out.
    """

    members: tuple[int, ...]
    actions: tuple[str, ...]
    kind: str
    sizes: tuple[int, ...]
    time: float
    aborts: dict[int, float]
    neglected_time: float
    neglected_probability: float


@dataclass(frozen=True)
class _Solved:
    """A block's solution with its checks by position in the block (what is cached)."""

    sizes: tuple[int, ...]
    time: float
    aborts: dict[int, float]
    neglected_time: float
    neglected_probability: float


#: Solved blocks by content: variants of a sweep share most of their blocks.
_CACHE: OrderedDict[tuple[Any, ...], _Solved] = OrderedDict()
CACHE_BLOCKS = 256


def _phases(net: ActionNetwork, branch: Sequence[int]) -> int:
    return sum(_phase_type(net, a).phase_count for a in branch if net.time[a] > 0)


def _lane_work(net: ActionNetwork, branch: Sequence[int]) -> tuple[float, float, float]:
    """A branch's lane chain, estimated: (its rate L (1/s), steps to truncation, work).

    The chain is stepped until the mass still running is about EPS_STEPS, so
    about n* times, n* the (1 - EPS_STEPS) quantile of the number N of
    uniformised steps.  The branch's time T (mean m, variance v) is a sum of
    N exponentials of rate L, so E[N] = L m and Var N = L^2 v - L m.  With
    l = ln(1 / EPS_STEPS), n* = E[N] + sqrt(2 l Var N) + l max(Var N / E[N],
    1 / -ln(1 - q)): a gamma's tail (Bernstein), or the geometric tail of the
    slowest phase, which leaves with chance q = mu_min / L per step, when that
    is longer (none when every phase runs at L: then N is the phase count).
    Each step touches the P phases, unless one action whose phases all run at
    L is walked in closed form (P elements).
    """
    types = [_phase_type(net, a) for a in branch if net.time[a] > 0]
    if not types:
        return 0.0, 0.0, 0.0
    rate = max(float(np.max(c.rates)) for c in types)
    slowest = min(float(np.min(c.rates)) for c in types) / rate
    mean = rate * float(sum(net.time[a] for a in branch))
    variance = max(rate * rate * math.fsum(c.variance() for c in types) - mean, 0.0)
    ell = math.log(1.0 / EPS_STEPS)
    geometric = 1.0 / -math.log1p(-slowest) if slowest < 1.0 else 0.0
    steps = mean + math.sqrt(2.0 * ell * variance) + ell * max(variance / mean, geometric)
    phases = sum(c.phase_count for c in types)
    if len(types) == 1 and bool(np.all(types[0].rates == rate)):
        return rate, steps, float(phases)
    return rate, steps, steps * (phases + STEP_COST)


def chains_work(net: ActionNetwork, branches: Sequence[Sequence[int]]) -> float:
    """The estimated work of solving parallel chains: lane chains, then their combinations.

    A combination at rate L = L_A + L_B runs until both parts are done: its
    steps are those of a Poisson count at rate L in the longer part's time
    (:func:`lane_time`, :func:`combination_steps`), about n*_A + n*_B when the two take alike times,
    far more when a long slow lane runs beside a short fast one.  Each step sums a binomial
    band of 2 H terms per row (:func:`_half_width`), and each chunk of rows
    (:func:`_chunk_rows`) costs CHUNK_COST besides; the lanes' own work is
    :func:`_lane_work`.
    """
    timed = [b for b in branches if any(net.time[a] > 0 for a in b)]
    lanes = [_lane_work(net, b) for b in timed]
    if not lanes:
        return 0.0
    work = sum(w for _, _, w in lanes)
    times = [lane_time(net, b) for b in timed]
    rate, duration = lanes[0][0], times[0]
    rows = 4 + sum(1 for branch in branches for a in branch if _failure(net, a) > 0)
    for (other_rate, _, _), other_time in zip(lanes[1:], times[1:], strict=True):
        p = rate / (rate + other_rate)
        rate, duration = rate + other_rate, max(duration, other_time)
        steps = combination_steps(rate, duration)
        half = _half_width(math.ceil(steps), p)
        work += steps * 2 * half * rows + steps / _chunk_rows(half) * CHUNK_COST
    return work


def combination_steps(rate: float, duration: float) -> float:
    """The (1 - EPS_STEPS) quantile of a Poisson count of mean ``rate`` x ``duration``.

    mu + sqrt(2 l mu) + l, mu = rate x duration, l = ln(1 / EPS_STEPS) (Bernstein).

    Parameters
    ----------
    rate : float
        The combination's uniformisation rate L (1/s).
    duration : float
        The time it runs (s): its longer part's.

    Returns
    -------
    float
        The steps it takes, estimated.

    Examples
    --------
    >>> round(combination_steps(2.0, 50.0))
    223
    """
    mean = rate * duration
    ell = math.log(1.0 / EPS_STEPS)
    return mean + math.sqrt(2.0 * ell * mean) + ell


def lane_time(net: ActionNetwork, branch: Sequence[int]) -> float:
    """The (1 - EPS_STEPS) quantile of a branch's running time (s), estimated.

    m + sqrt(2 l v) + l max(v / m, 1 / mu_min): a gamma's tail of the time's
    mean m and variance v (Bernstein), or the exponential tail of the slowest
    phase (rate mu_min) when that is longer; l = ln(1 / EPS_STEPS).

    Parameters
    ----------
    net : ActionNetwork
        The network.
    branch : sequence of int
        The branch's actions (indices), one of them at least taking time.

    Returns
    -------
    float
        The time (s) it runs at most, but for a chance of about EPS_STEPS.

    Examples
    --------
    One exponential action of mean 1 s: 1 + sqrt(2 l) + l with l = 16 ln 10:

    >>> from collabassess.markov.concurrent import network_from_lists
    >>> net = network_from_lists(["A"], [()], [1.0], [1.0], [False], [1.0], 1.0, 1.0)
    >>> round(lane_time(net, [0]), 3)
    46.425
    """
    types = [_phase_type(net, a) for a in branch if net.time[a] > 0]
    mean = float(sum(net.time[a] for a in branch))
    variance = math.fsum(c.variance() for c in types)
    slowest = min(float(np.min(c.rates)) for c in types)
    ell = math.log(1.0 / EPS_STEPS)
    return mean + math.sqrt(2.0 * ell * variance) + ell * max(variance / mean, 1.0 / slowest)


def _chunk_rows(half: int) -> int:
    """Rows per chunk of a combination: about H, at most CHUNK_ELEMENTS elements.

    Over ``count`` rows the binomial modes move by ``count p``, so about H
    rows keep the rectangle of n within 1 + p/2 of the band.
    """
    return max(16, min(half, CHUNK_ELEMENTS // (3 * half)))


def _chains_after_start(
    net: ActionNetwork, branches: Sequence[Sequence[int]]
) -> tuple[float, dict[int, float], float, float]:
    """Parallel chains that all start with a timed action: E, aborts, neglected time and mass."""
    lanes = [_branch_lane(net, br) for br in branches]
    combined = lanes[0]
    for lane in lanes[1:]:
        combined = _combine(combined, lane)
    aborts = {
        d: float(np.sum(flow)) for d, flow in zip(combined.checks, combined.flows, strict=True)
    }
    time = float(np.sum(combined.run)) / combined.rate
    neglected = combined.residual_time + combined.residual_mass * combined.mean_time
    return time, aborts, neglected, combined.residual_mass


def _sub_network(net: ActionNetwork, members: Sequence[int]) -> ActionNetwork:
    """The given actions alone: every per-action field cut down, predecessors renumbered."""
    n, where = len(net.actions), {a: k for k, a in enumerate(members)}
    changes: dict[str, Any] = {}
    for field in dataclasses.fields(net):
        value = getattr(net, field.name)
        if field.name == "predecessors":
            changes[field.name] = tuple(
                tuple(where[p] for p in value[a] if p in where) for a in members
            )
        elif isinstance(value, np.ndarray) and value.shape[:1] == (n,):
            changes[field.name] = value[list(members)]
        elif isinstance(value, tuple) and len(value) == n:
            changes[field.name] = tuple(value[a] for a in members)
    return dataclasses.replace(net, **changes)


def _product_after_start(
    net: ActionNetwork, members: Sequence[int], max_states: int
) -> tuple[float, dict[int, float], int]:
    """The product chain of the actions left after the block's first instant: E, aborts, states.

    Raises
    ------
    StateSpaceTooLarge
        More than ``max_states`` states.
    """
    names = ", ".join(net.actions[i] for i in members)
    sub = _sub_network(net, members)
    states = count_states(sub, max_states)
    if states > max_states:
        raise StateSpaceTooLarge(
            f"the block of actions {names} has more than {max_states:,} states (counted "
            f"{states:,} before stopping)",
            "raise max_states, or estimate the APR by Monte Carlo, which has no state limit",
        )
    chain = build_chain(sub, max_states)
    stats = attempt_statistics(chain)
    detections = [i for i in members if net.detection[i]]
    aborts = dict(zip(detections, stats.abort_probabilities.tolist(), strict=True))
    return stats.attempt_time, aborts, chain.state_count


def _solve_block(net: ActionNetwork, block: Block, max_states: int) -> _Solved:
    """A block: its first instant (zero-time actions), then what runs after it."""
    instant = _instant_start(net, block.members)
    rest = [i for i in block.members if i not in instant.completed]
    sizes = tuple(_phases(net, br) for br in block.branches)
    time, after, neglected, mass = 0.0, {}, 0.0, 0.0
    if instant.passed > 0 and rest:
        if block.kind == SINGLE:
            (i,) = rest
            time, after = float(net.time[i]), {i: _failure(net, i)}
        elif block.kind == CHAINS:
            branches = [[a for a in br if a in rest] for br in block.branches]
            found = _chains_after_start(net, [br for br in branches if br])
            time, after, neglected, mass = found
        else:
            time, after, states = _product_after_start(net, rest, max_states)
            sizes = (states,)
    aborts = dict(instant.aborts)
    for d, p in after.items():
        aborts[d] = aborts.get(d, 0.0) + instant.passed * p
    where = {a: k for k, a in enumerate(block.members)}
    relative = {where[d]: p for d, p in aborts.items() if p > 0}
    return _Solved(sizes, instant.passed * time, relative, neglected, mass)


def _block_key(net: ActionNetwork, block: Block, max_states: int) -> tuple[Any, ...]:
    """Everything a block's solution depends on, with actions by position in the block."""
    where = {a: k for k, a in enumerate(block.members)}
    actions = (
        (
            tuple(where[p] for p in net.predecessors[a] if p in where),
            float(net.time[a]),
            float(net.success[a]) if net.detection[a] else 1.0,
            net.phase_types[a].rates.tobytes(),
            net.phase_types[a].continue_probability.tobytes(),
        )
        for a in block.members
    )
    return (block.kind, max_states if block.kind == PRODUCT else 0, *actions)


def _solved(net: ActionNetwork, block: Block, max_states: int) -> BlockSolution:
    """A block's solution, from the cache of solved blocks when one like it was solved."""
    key = _block_key(net, block, max_states)
    found = _CACHE.get(key)
    if found is None:
        found = _CACHE[key] = _solve_block(net, block, max_states)
        while len(_CACHE) > CACHE_BLOCKS:
            _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return BlockSolution(
        block.members,
        tuple(net.actions[i] for i in block.members),
        block.kind,
        found.sizes,
        found.time,
        {block.members[k]: p for k, p in found.aborts.items()},
        found.neglected_time,
        found.neglected_probability,
    )


# --- the attempt ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SegmentedSolution:
    """The concurrent semantics' APR and failure flows, solved block by block.

    ``apr`` (1/s) = success / cycle_time; ``attempt_time`` E[attempt] (s);
    ``cycle_time`` E[cycle] = attempt_time + (1 - success)(tR + t0) (s);
    ``failure_flows`` and ``abort_probabilities`` per detection action in
    network order (``detection_actions``); ``size`` the lane-chain phases and
    product-chain states the work scaled with; ``neglected_time`` (s) and
    ``neglected_probability`` bound what truncation left out.
    """

    apr: float
    success: float
    attempt_time: float
    cycle_time: float
    detection_actions: tuple[str, ...]
    failure_flows: NDArray[np.float64]
    abort_probabilities: NDArray[np.float64]
    blocks: tuple[BlockSolution, ...]
    method: str
    size: int
    neglected_time: float
    neglected_probability: float


def _method(blocks: Sequence[BlockSolution], size: int) -> str:
    kinds = [b.kind for b in blocks]
    parts = (
        [f"{kinds.count(CHAINS)} of parallel chains by uniformisation"] if CHAINS in kinds else []
    )
    if PRODUCT in kinds:
        parts.append(f"{kinds.count(PRODUCT)} by their own product chain")
    if SINGLE in kinds:
        singles = kinds.count(SINGLE)
        parts.append(f"{singles} single action{'s' if singles != 1 else ''}")
    return (
        f"exact: {len(blocks)} block{'s' if len(blocks) != 1 else ''} at synchronisation "
        f"points ({', '.join(parts)}; {size:,} phases and states in all)"
    )


def solve_segmented(net: ActionNetwork, max_states: int = DEFAULT_MAX_STATES) -> SegmentedSolution:
    """E[attempt], P(abort at d), S and the APR of the concurrent semantics, block by block.

    E[attempt] = sum_b P(reach b) E_b and P(abort at d) = P(reach b) P_b(d)
    over the blocks of :func:`segment_blocks`; S = prod_d r_d; then
    E = E[attempt] + (1 - S)(tR + t0), APR = S / E, phi_d = P(abort at d) / E.

    Raises
    ------
    StateSpaceTooLarge
        A block that is not made of parallel chains has more than ``max_states`` states,
        or the blocks of parallel chains not yet solved (cached) would take more than
        MAX_WORK array operations (:func:`chains_work`), estimated before any is solved.
    ChainError
        The actions are not in topological order.
    """
    blocks = segment_blocks(net)
    work = sum(
        chains_work(net, block.branches)
        for block in blocks
        if block.kind == CHAINS and _block_key(net, block, max_states) not in _CACHE
    )
    if work > MAX_WORK:
        raise StateSpaceTooLarge(
            f"solving it exactly would take about {work:.2g} array operations (the limit is "
            f"{MAX_WORK:.0e}): the cvs of its parallel lanes need that many phases",
            "give the actions larger cvs (fewer phases), or estimate the APR by Monte Carlo",
            parameter="method",
        )
    return _assemble(net, [_solved(net, block, max_states) for block in blocks])


def _assemble(net: ActionNetwork, solved: Sequence[BlockSolution]) -> SegmentedSolution:
    """Renewal-reward over the blocks in order."""
    detections = [i for i in range(len(net.actions)) if net.detection[i]]
    aborts = dict.fromkeys(detections, 0.0)
    reach, attempt, failed, neglected_time, neglected_mass = 1.0, 0.0, 0.0, 0.0, 0.0
    for block in solved:
        attempt += reach * block.time
        neglected_time += reach * block.neglected_time
        neglected_mass += reach * block.neglected_probability
        for d, p in block.aborts.items():
            aborts[d] += reach * p
        for i in (j for j in block.members if net.detection[j]):
            failed += reach * _failure(net, i)  # 1 - S as a sum of non-negative terms
            reach *= 1.0 - _failure(net, i)
    cycle = attempt + failed * (net.setup_time + net.troubleshooting_time)
    abort = np.array([aborts[d] for d in detections])
    size = sum(sum(b.sizes) for b in solved)
    return SegmentedSolution(
        reach / cycle,
        reach,
        attempt,
        cycle,
        tuple(net.actions[d] for d in detections),
        abort / cycle,
        abort,
        tuple(solved),
        _method(solved, size),
        size,
        neglected_time,
        neglected_mass,
    )
