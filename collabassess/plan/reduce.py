"""Proper decomposition and series/parallel reduction to equivalent sub-plans.

The variant is a DAG of action instances: edges follow each lane, a joint
action (one id in several lanes) is one node, and a coordination product is a
barrier node that every member's successor waits for.  A *checkpoint* is a
node that every other node precedes or follows (nothing runs beside it: on
every start-to-end path once edges that a longer path implies are set aside)
and that is, or holds, a detection action; the actions between consecutive
checkpoints form one equivalent sub-plan with

    t = length of the critical (longest) path through that part, each action once,
    r = product of r over its actions, each action once.

With one lane this is the proper decomposition of Theorems 3.2.2-3.2.4.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from collabassess.exception import StructureError
from collabassess.plan.dag import Dag
from collabassess.plan.structure import PlanStructure

__all__ = [
    "END",
    "START",
    "Reduction",
    "Segment",
    "action_order",
    "build_graph",
    "depends_on",
    "reduce_structure",
    "segment_information",
]

START = "\x00start"
END = "\x00end"


def _barrier(index: int) -> str:
    return f"\x00barrier{index}"


@dataclass(frozen=True)
class Segment:
    """One equivalent sub-plan: its actions in topological order and their in-part edges."""

    actions: tuple[str, ...]
    predecessors: tuple[tuple[int, ...], ...]  # local indices of in-segment action predecessors
    closing_predecessors: tuple[int, ...]  # local indices feeding the checkpoint that closes it
    is_chain: bool
    #: The actions of the checkpoint that closes the segment: the detection action, the
    #: members of the coordination product, or none (the end of the plan).
    closing: tuple[str, ...] = ()

    def time(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """Critical-path length for times of shape (variants, len(actions))."""
        times = np.asarray(times, dtype=np.float64)
        if self.is_chain:
            return np.asarray(times.sum(axis=1), dtype=np.float64)
        finish: list[NDArray[np.float64]] = []
        zero = np.zeros(times.shape[0])
        for local, preds in enumerate(self.predecessors):
            start = zero
            for p in preds:
                start = np.maximum(start, finish[p])
            finish.append(start + times[:, local])
        out = zero
        for p in self.closing_predecessors:
            out = np.maximum(out, finish[p])
        return out


@dataclass(frozen=True)
class Reduction:
    """A variant's DAG and its chain of equivalent sub-plans."""

    structure: PlanStructure
    segments: tuple[Segment, ...]
    graph: Dag[str]

    @property
    def actions(self) -> list[str]:
        """Every action of the variant, sub-plan by sub-plan."""
        return [a for seg in self.segments for a in seg.actions]

    def absorbed(self, is_detection: Callable[[str], bool]) -> list[tuple[str, int]]:
        """(detection action, index of its sub-plan) of those not on a checkpoint.

        Such an action is absorbed into its equivalent sub-plan: under the thesis
        semantics its failure only takes effect when that sub-plan ends.
        """
        return [
            (a, j)
            for j, seg in enumerate(self.segments)
            for a in seg.actions
            if is_detection(a) and a not in seg.closing
        ]


def action_order(reduction: Reduction) -> tuple[tuple[str, ...], tuple[tuple[int, ...], ...]]:
    """The variant's actions in topological order, and what each one waits for.

    An action waits for its lane predecessor in every lane it belongs to and,
    when that predecessor is a member of a coordination product, for every
    member of the product (the barrier node of the DAG).  Returned as indices
    into the returned order.
    """
    graph = reduction.graph
    order = [n for n in _order(graph) if graph.nodes[n]["kind"] == "action"]
    index = {a: i for i, a in enumerate(order)}
    preds: list[tuple[int, ...]] = []
    for action in order:
        found: set[int] = set()
        for p in graph.predecessors(action):
            kind = graph.nodes[p]["kind"]
            if kind == "action":
                found.add(index[p])
            elif kind == "barrier":
                found |= {index[m] for m in graph.predecessors(p)}
        preds.append(tuple(sorted(found)))
    return tuple(order), tuple(preds)


def depends_on(reduction: Reduction, earlier: str, action: str) -> bool:
    """True when ``action`` is ``earlier`` or can only start after it (a path in the DAG).

    Actions that are not downstream of a failed detection action (the other
    arm of a coordination product) may still run to their end.
    """
    return reduction.graph.has_path(earlier, action)


def build_graph(structure: PlanStructure) -> Dag[str]:
    """The DAG of a variant, START and END included; barrier nodes hold their members."""
    graph: Dag[str] = Dag()
    graph.add_node(START, kind="start")
    graph.add_node(END, kind="end")
    barrier_of: dict[str, str] = {}
    for index, group in enumerate(structure.coordination):
        node = _barrier(index)
        graph.add_node(node, kind="barrier", members=tuple(group))
        for member in group:
            barrier_of[member] = node
    lane_ends = []
    for _lane, sequence in structure.lanes:
        previous = START
        for action in sequence:
            graph.add_node(action, kind="action")
            graph.add_edge(previous, action)
            previous = barrier_of.get(action, action)
            if previous != action:
                graph.add_edge(action, previous)
        lane_ends.append(previous)
    # A lane that ends at a joint action or a coordination product another lane
    # carries on from stops there: an edge from it to END would bypass every
    # later checkpoint of that lane.
    for end in lane_ends:
        if graph.out_degree(end) == 0:
            graph.add_edge(end, END)
    return graph


def _order(graph: Dag[str]) -> list[str]:
    """The topological order of a graph that :func:`reduce_structure` found acyclic."""
    order = graph.topological_order()
    assert order is not None
    return order


def _cycle_message(graph: Dag[str]) -> str:
    cycle = graph.find_cycle()
    names = [u for u, _ in cycle] + [cycle[-1][1]]
    shown = [n if not n.startswith("\x00") else "(coordination)" for n in names]
    return " -> ".join(shown)


def reduce_structure(structure: PlanStructure, is_detection: Callable[[str], bool]) -> Reduction:
    """Split a variant into its chain of equivalent sub-plans.

    Raises
    ------
    StructureError
        ``plan-cycle`` when joint actions or coordination products order the
        lanes inconsistently (the cycle is named), ``subplan-empty`` when a
        checkpoint closes a part with no action.
    """
    graph = build_graph(structure)
    order = graph.topological_order()
    if order is None:
        raise StructureError(
            ("lanes",),
            "plan-cycle",
            f"the lanes order joint actions or coordination products "
            f"inconsistently: {_cycle_message(graph)}",
            "every lane must meet shared actions in the same order",
        )
    position = {node: i for i, node in enumerate(order)}
    cover = np.zeros(len(order) + 1, dtype=np.int64)
    for u, v in graph.edges:
        a, b = position[u], position[v]
        if b - a > 1:
            cover[a + 1] += 1
            cover[b] -= 1
    on_every_path = np.cumsum(cover)[: len(order)] == 0

    def can_close(node: str) -> bool:
        kind = graph.nodes[node]["kind"]
        if kind == "action":
            return is_detection(node)
        if kind == "barrier":
            return any(is_detection(m) for m in graph.nodes[node]["members"])
        return bool(kind == "end")

    # An edge that some path also covers (a lane that starts at, or idles between,
    # actions it shares with another lane) jumps over checks nothing runs beside.
    jumped = [i for i, node in enumerate(order) if not on_every_path[i] and can_close(node)]
    alone = _beside_nothing(graph, order, jumped) if jumped else set()

    def closes(node: str, i: int) -> bool:
        return bool(on_every_path[i] or i in alone) and can_close(node)

    segments: list[Segment] = []
    current: list[str] = []
    for i, node in enumerate(order):
        kind = graph.nodes[node]["kind"]
        if kind == "action":
            current.append(node)
        if kind != "start" and closes(node, i):
            if not current:
                raise StructureError(
                    ("lanes",),
                    "subplan-empty",
                    "a detection action ends its lane, so the last sub-plan has no action",
                    "the last action of a plan must not be a detection action",
                )
            segments.append(_make_segment(graph, current, node))
            current = []
    return Reduction(structure, tuple(segments), graph)


#: Candidates tested in one pass: each node's two bitsets hold at most this many bits
#: (about 1 kB a node), whatever the number of candidates.
CANDIDATE_CHUNK = 4096


def _beside_nothing(
    graph: Dag[str], order: list[str], candidates: list[int], chunk: int = CANDIDATE_CHUNK
) -> set[int]:
    """Those ``candidates`` (positions in ``order``) that every other node precedes or follows.

    A node is on every start-to-end path when no edge jumps over its position
    in a topological order; that is the same as preceding or following every
    other node only where no edge is implied by a longer path.  This is the
    exact test: per node, the candidates at or before it (``upstream``, one
    forward pass) and at or after it (``downstream``, one backward pass), as
    bitsets; a candidate is beside nothing when it is in one of the two sets of
    every node.  O(E k / 64) word operations for k candidates, taken ``chunk``
    candidates at a time so that the memory stays O(V chunk) bits.
    """
    alone: set[int] = set()
    for first in range(0, len(candidates), chunk):
        alone |= _beside_nothing_of(graph, order, candidates[first : first + chunk])
    return alone


def _beside_nothing_of(graph: Dag[str], order: list[str], candidates: list[int]) -> set[int]:
    """:func:`_beside_nothing` for candidates that fit one pass."""
    bit = {order[i]: 1 << k for k, i in enumerate(candidates)}
    upstream: dict[str, int] = {}
    for node in order:
        found = bit.get(node, 0)
        for p in graph.predecessors(node):
            found |= upstream[p]
        upstream[node] = found
    downstream: dict[str, int] = {}
    for node in reversed(order):
        found = bit.get(node, 0)
        for s in graph.successors(node):
            found |= downstream[s]
        downstream[node] = found
    everywhere = (1 << len(candidates)) - 1
    for node in order:
        everywhere &= upstream[node] | downstream[node]
    return {i for k, i in enumerate(candidates) if everywhere >> k & 1}


def _make_segment(graph: Dag[str], actions: list[str], closing: str) -> Segment:
    local = {a: i for i, a in enumerate(actions)}

    def action_preds(node: str, seen: set[str] | None = None) -> set[int]:
        # Barriers have no duration: look through them to the actions that feed them.
        found: set[int] = set()
        for p in graph.predecessors(node):
            if p in local:
                found.add(local[p])
            elif graph.nodes[p]["kind"] == "barrier" and not _is_before(p, actions, graph):
                found |= action_preds(p)
        return found

    preds = tuple(tuple(sorted(action_preds(a))) for a in actions)
    closing_preds = (local[closing],) if closing in local else tuple(sorted(action_preds(closing)))
    chain = all(
        len(p) == (0 if i == 0 else 1) and (i == 0 or p[0] == i - 1) for i, p in enumerate(preds)
    ) and closing_preds == (len(actions) - 1,)
    kind = graph.nodes[closing]["kind"]
    closers = (closing,) if kind == "action" else tuple(graph.nodes[closing].get("members", ()))
    return Segment(tuple(actions), preds, closing_preds, chain, closers)


def _is_before(barrier: str, actions: list[str], graph: Dag[str]) -> bool:
    """A barrier belongs to this segment unless all its members are outside it."""
    members = graph.nodes[barrier]["members"]
    return not any(m in actions for m in members)


def segment_information(
    reduction: Reduction,
    times: Mapping[str, NDArray[np.float64]],
    successes: Mapping[str, NDArray[np.float64]],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Equivalent sub-plan information for a batch of variants.

    Parameters
    ----------
    times, successes
        Per action id, arrays of shape (variants,): mean time (s) and success rate.

    Returns
    -------
    tau, r
        Arrays of shape (variants, m): t_j = critical path length (s),
        r_j = prod of r over the sub-plan's actions.
    """
    taus, rs = [], []
    for segment in reduction.segments:
        t = np.stack([np.asarray(times[a], dtype=np.float64) for a in segment.actions], axis=1)
        s = np.stack([np.asarray(successes[a], dtype=np.float64) for a in segment.actions], axis=1)
        taus.append(segment.time(t))
        rs.append(np.prod(s, axis=1))
    return np.stack(taus, axis=1), np.stack(rs, axis=1)
