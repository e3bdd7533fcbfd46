"""The directed graph of a variant: nodes with attributes, edges, order and reachability.

A task plan's DAG has a few dozen to a few thousand nodes and is built once
per structure, so a plain adjacency map in insertion order does all that the
reduction, the warnings and the diagrams ask of it: a topological order, the
predecessors of a node, what can be reached from where, and a cycle to name
when the lanes order shared actions inconsistently.  (A general graph library
costs more to import than every plan check takes.)  Iteration follows
insertion order everywhere, so the order is the same from run to run; the
topological order is the one by generations (Kahn's algorithm, every node of
in-degree zero of one round before the next round's), which the tests hold
to networkx's.
"""

from __future__ import annotations

import itertools
from collections.abc import Hashable, Iterable, Iterator
from typing import Any, Generic, TypeVar, overload

__all__ = ["Dag", "NodeView"]

Node = TypeVar("Node", bound=Hashable)


class NodeView(Generic[Node]):
    """The nodes of a :class:`Dag`: ``view[n]`` is n's attributes, ``view(data=True)`` pairs."""

    def __init__(self, data: dict[Node, dict[str, Any]]) -> None:
        self._data = data

    def __getitem__(self, node: Node) -> dict[str, Any]:
        return self._data[node]

    def __iter__(self) -> Iterator[Node]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, node: object) -> bool:
        return node in self._data

    @overload
    def __call__(self) -> list[Node]: ...
    @overload
    def __call__(self, data: bool) -> list[Any]: ...
    def __call__(self, data: bool = False) -> list[Any]:
        """The nodes in insertion order, or (node, attributes) pairs with ``data=True``."""
        return list(self._data.items()) if data else list(self._data)


class Dag(Generic[Node]):
    """A directed graph held as successor and predecessor maps, in insertion order.

    Examples
    --------
    >>> g = Dag()
    >>> g.add_node("start", kind="start")
    >>> g.add_edge("start", "A"); g.add_edge("start", "B"); g.add_edge("A", "C")
    >>> g.add_edge("B", "C")
    >>> g.topological_order()
    ['start', 'A', 'B', 'C']
    >>> sorted(g.ancestors("C")), g.has_path("A", "B"), g.nodes["start"]["kind"]
    (['A', 'B', 'start'], False, 'start')
    """

    def __init__(self) -> None:
        self._data: dict[Node, dict[str, Any]] = {}
        self._successors: dict[Node, dict[Node, None]] = {}
        self._predecessors: dict[Node, dict[Node, None]] = {}

    def add_node(self, node: Node, **attributes: Any) -> None:
        """Add ``node`` (once) and update its attributes."""
        if node not in self._data:
            self._data[node] = {}
            self._successors[node] = {}
            self._predecessors[node] = {}
        self._data[node].update(attributes)

    def add_edge(self, tail: Node, head: Node) -> None:
        """Add the edge tail -> head, adding either node (without attributes) if new."""
        for node in (tail, head):
            if node not in self._data:
                self.add_node(node)
        self._successors[tail][head] = None
        self._predecessors[head][tail] = None

    @property
    def nodes(self) -> NodeView[Node]:
        """The nodes and their attributes."""
        return NodeView(self._data)

    @property
    def edges(self) -> list[tuple[Node, Node]]:
        """Every edge (tail, head): tails in insertion order, then each tail's heads."""
        return [(u, v) for u, heads in self._successors.items() for v in heads]

    def __contains__(self, node: object) -> bool:
        return node in self._data

    def __len__(self) -> int:
        return len(self._data)

    def predecessors(self, node: Node) -> Iterator[Node]:
        """The tails of the edges into ``node``, in the order they were added."""
        return iter(self._predecessors[node])

    def successors(self, node: Node) -> Iterator[Node]:
        """The heads of the edges out of ``node``, in the order they were added."""
        return iter(self._successors[node])

    def out_degree(self, node: Node) -> int:
        """The number of edges out of ``node``."""
        return len(self._successors[node])

    def topological_order(self) -> list[Node] | None:
        """Every node, each after all its predecessors, by generations (Kahn); None on a cycle.

        Generation 0 is the nodes of in-degree 0 in insertion order; each next
        generation is the nodes whose last predecessor was in the one before,
        in the order that last edge was met.  A graph with a cycle has no
        such order (:meth:`find_cycle` names one).
        """
        waiting = {v: len(p) for v, p in self._predecessors.items() if p}
        generation = [v for v, p in self._predecessors.items() if not p]
        order: list[Node] = []
        while generation:
            order.extend(generation)
            following: list[Node] = []
            for node in generation:
                for child in self._successors[node]:
                    waiting[child] -= 1
                    if waiting[child] == 0:
                        following.append(child)
                        del waiting[child]
            generation = following
        return None if waiting else order

    def find_cycle(self) -> list[tuple[Node, Node]]:
        """The edges of one directed cycle, in order (empty when the graph is acyclic).

        A depth-first search from each node in insertion order; the first edge
        that reaches a node still on the search path closes the cycle.
        """
        state: dict[Node, int] = {}  # 1: on the current path, 2: finished
        for root in self._data:
            if root in state:
                continue
            path: list[Node] = [root]
            heads: list[Iterator[Node]] = [iter(self._successors[root])]
            state[root] = 1
            while heads:
                head = next(heads[-1], None)
                if head is None:
                    state[path.pop()] = 2
                    heads.pop()
                elif state.get(head) == 1:
                    ring = [*path[path.index(head) :], head]
                    return list(itertools.pairwise(ring))
                elif head not in state:
                    state[head] = 1
                    path.append(head)
                    heads.append(iter(self._successors[head]))
        return []

    def _reach(self, start: Node, links: dict[Node, dict[Node, None]]) -> set[Node]:
        seen = {start}
        todo = list(links[start])
        while todo:
            node = todo.pop()
            if node not in seen:
                seen.add(node)
                todo.extend(links[node])
        seen.discard(start)
        return seen

    def descendants(self, node: Node) -> set[Node]:
        """Every node reachable from ``node``, ``node`` itself left out."""
        return self._reach(node, self._successors)

    def ancestors(self, node: Node) -> set[Node]:
        """Every node from which ``node`` is reachable, ``node`` itself left out."""
        return self._reach(node, self._predecessors)

    def has_path(self, tail: Node, head: Node) -> bool:
        """True when ``head`` is ``tail`` or can be reached from it."""
        return tail == head or head in self.descendants(tail)

    @classmethod
    def from_edges(cls, edges: Iterable[tuple[Node, Node]]) -> Dag[Node]:
        """A graph of the given edges (nodes in the order they first appear)."""
        graph: Dag[Node] = cls()
        for tail, head in edges:
            graph.add_edge(tail, head)
        return graph
