"""The plan's own graph against networkx: order, reachability, cycles, on random graphs."""

from __future__ import annotations

import itertools

import networkx as nx
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.plan.dag import Dag

edge_lists = st.lists(
    st.tuples(st.integers(0, 11), st.integers(0, 11)).filter(lambda e: e[0] != e[1]),
    max_size=40,
)


def _both(edges: list[tuple[int, int]], acyclic: bool) -> tuple[Dag[int], nx.DiGraph]:
    if acyclic:  # every edge from a lower to a higher number: no cycle
        edges = [(min(e), max(e)) for e in edges]
    ours, theirs = Dag.from_edges(edges), nx.DiGraph()
    theirs.add_edges_from(edges)
    return ours, theirs


@settings(max_examples=200, deadline=None)
@given(edge_lists)
def test_the_topological_order_is_networkx_s(edges: list[tuple[int, int]]) -> None:
    ours, theirs = _both(edges, acyclic=True)
    assert ours.topological_order() == list(nx.topological_sort(theirs))
    assert ours.edges == list(theirs.edges)
    for node in theirs:
        assert list(ours.predecessors(node)) == list(theirs.predecessors(node))
        assert ours.out_degree(node) == theirs.out_degree(node)


@settings(max_examples=200, deadline=None)
@given(edge_lists, st.booleans())
def test_reachability_is_networkx_s(edges: list[tuple[int, int]], acyclic: bool) -> None:
    ours, theirs = _both(edges, acyclic)
    for node in theirs:
        assert ours.ancestors(node) == nx.ancestors(theirs, node)
        assert ours.descendants(node) == nx.descendants(theirs, node)
        for other in theirs:
            assert ours.has_path(node, other) == nx.has_path(theirs, node, other)


@settings(max_examples=200, deadline=None)
@given(edge_lists)
def test_a_cycle_is_found_exactly_when_networkx_finds_one(edges: list[tuple[int, int]]) -> None:
    ours, theirs = _both(edges, acyclic=False)
    cyclic = not nx.is_directed_acyclic_graph(theirs)
    assert (ours.topological_order() is None) == cyclic
    cycle = ours.find_cycle()
    assert bool(cycle) == cyclic
    if cycle:  # a closed walk along edges of the graph
        assert all(theirs.has_edge(u, v) for u, v in cycle)
        assert all(a[1] == b[0] for a, b in itertools.pairwise(cycle))
        assert cycle[-1][1] == cycle[0][0]


def test_node_attributes_are_kept_and_updated() -> None:
    graph: Dag[str] = Dag()
    graph.add_node("B", kind="barrier", members=("x", "y"))
    graph.add_edge("A", "B")
    graph.add_node("B", kind="barrier2")
    assert graph.nodes["B"] == {"kind": "barrier2", "members": ("x", "y")}
    assert graph.nodes["A"] == {} and graph.nodes(data=True)[0] == ("B", graph.nodes["B"])
    assert "A" in graph and len(graph) == len(graph.nodes) == 2
