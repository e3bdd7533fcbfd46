"""Decomposition and series/parallel reduction against brute-force path enumeration."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from collabassess.engine.check import load_spec, load_spec_text
from collabassess.engine.evaluate import evaluate_plan
from collabassess.exception import StructureError
from collabassess.plan.dag import Dag
from collabassess.plan.reduce import END, START, build_graph, reduce_structure
from collabassess.plan.structure import PlanStructure
from tests.conftest import SPECS


def structure(lanes: dict[str, list[str]], coordination=()) -> PlanStructure:
    return PlanStructure(
        tuple((k, tuple(v)) for k, v in lanes.items()), tuple(tuple(g) for g in coordination)
    )


def test_proper_decomposition_of_one_lane() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(1, 30))
        actions = [f"A{i}" for i in range(n)]
        detection = {a for a in actions[:-1] if rng.random() < 0.3}
        red = reduce_structure(structure({"arm": actions}), detection.__contains__)
        assert len(red.segments) == len(detection) + 1
        flat = [a for s in red.segments for a in s.actions]
        assert flat == actions  # disjoint, covering, in order
        for seg in red.segments[:-1]:
            assert seg.actions[-1] in detection
            assert not set(seg.actions[:-1]) & detection


def test_figure_3_4_equivalent_subplan() -> None:
    spec = load_spec(SPECS / "rrc-internal.yaml")
    plan = evaluate_plan(spec, "R2")
    t = {a: act.time for a, act in spec.model.actions.items()}
    r = {a: act.success for a, act in spec.model.actions.items()}
    group = plan.groups[0]
    assert [set(s.actions) for s in group.reduction.segments] == [
        {"A1", "A2", "A3", "A4", "A5"},
        {"A6", "A7", "A8", "A9", "A10"},
    ]
    assert group.tau[0, 0] == pytest.approx(t["A1"] + t["A5"] + max(t["A2"] + t["A3"], t["A4"]))
    assert group.r[0, 0] == pytest.approx(r["A1"] * r["A2"] * r["A3"] * r["A4"] * r["A5"])


def test_figure_3_13_mapping_gives_four_states() -> None:
    text = """version: 1
task: {name: fig-3.13}
agents: {R: {type: robot, manipulators: [arm]}}
actions:
  A0: {kind: setup, time: 1}
  A5: {kind: troubleshooting, time: 5}
  A1: {time: 1}
  A2: {time: 1, success: 0.9, detection: true}
  A3: {time: 1}
  A4: {time: 1}
task_plans: {P: {agent: R, sequence: [A1, A2, A3, A4]}}
"""
    from collabassess.engine.materialise import variant_results

    plan = evaluate_plan(load_spec_text(text), "P")
    (result,) = variant_results(plan)
    assert len(result.subplans) == 2
    assert result.states == ["S0", "S1", "S2", "S3"]


@pytest.mark.parametrize(
    ("plan_id", "subplans"), [("RD-T1", 4), ("RD-T2", 4), ("RS-T1", 5), ("RS-T2", 5)]
)
def test_peg_in_hole_plans_have_thesis_shape(plan_id: str, subplans: int) -> None:
    from collabassess.engine.materialise import variant_results

    plan = evaluate_plan(load_spec(SPECS / "pih.yaml"), plan_id)
    for result in variant_results(plan):
        assert len(result.subplans) == subplans
        assert len(result.states) == subplans + 2


def as_networkx(graph: Dag[str]) -> nx.DiGraph:
    """The same graph as networkx's: nodes with their attributes, then the edges, in order."""
    out = nx.DiGraph()
    out.add_nodes_from(graph.nodes(data=True))
    out.add_edges_from(graph.edges)
    return out


def brute_force(lanes, coordination, times, successes, detection):
    """Oracle: cut points by path enumeration, segment time as max over all paths.

    The cut points are the nodes on every start-to-end path of networkx's
    transitive reduction: an edge a longer path implies (a lane that starts
    at, or idles between, joint actions) runs beside nothing.
    """
    s = structure(lanes, coordination)
    graph = as_networkx(build_graph(s))
    paths = list(nx.all_simple_paths(nx.transitive_reduction(graph), START, END))
    common = set.intersection(*(set(p) for p in paths))
    order = list(nx.topological_sort(graph))
    cuts = []
    for node in order:
        if node not in common or node in (START, END):
            continue
        members = graph.nodes[node].get("members", (node,))
        if any(detection(m) for m in members):
            cuts.append(node)
    bounds = [START, *cuts, END]
    out = []
    for a, b in itertools.pairwise(bounds):
        best = 0.0
        nodes: set[str] = set()
        for path in nx.all_simple_paths(graph, a, b):
            inner = [n for n in path[1:] if n in times]
            nodes |= set(inner)
            best = max(best, sum(times[n] for n in inner))
        out.append((best, float(np.prod([successes[n] for n in nodes]))))
    return out


def test_reduction_matches_brute_force_on_random_two_lane_plans() -> None:
    rng = np.random.default_rng(17)
    checked = 0
    for _ in range(300):
        n_joint = int(rng.integers(0, 3))
        joints = [f"J{i}" for i in range(n_joint)]
        left = [f"L{i}" for i in range(int(rng.integers(1, 5)))]
        right = [f"R{i}" for i in range(int(rng.integers(1, 5)))]
        for j in joints:
            left.insert(int(rng.integers(0, len(left) + 1)), j)
            right.insert(int(rng.integers(0, len(right) + 1)), j)
        left = (
            sorted(left, key=lambda a: (joints.index(a) if a in joints else -1, 0))
            if False
            else left
        )
        coordination = []
        lonely_l = [a for a in left if a not in joints]
        lonely_r = [a for a in right if a not in joints]
        if lonely_l and lonely_r and rng.random() < 0.5:
            coordination.append([str(rng.choice(lonely_l)), str(rng.choice(lonely_r))])
        actions = set(left) | set(right)
        detection_set = {a for a in actions if rng.random() < 0.35}
        times = {a: float(rng.uniform(0.1, 5)) for a in actions}
        succ = {a: float(rng.uniform(0.5, 1)) if a in detection_set else 1.0 for a in actions}
        s = structure({"left": left, "right": right}, coordination)
        try:
            red = reduce_structure(s, detection_set.__contains__)
        except StructureError:
            continue  # inconsistent joint order or empty last part: refused, tested elsewhere
        expected = brute_force(
            {"left": left, "right": right}, coordination, times, succ, detection_set.__contains__
        )
        t_arr = {a: np.array([v]) for a, v in times.items()}
        s_arr = {a: np.array([v]) for a, v in succ.items()}
        from collabassess.plan.reduce import segment_information

        tau, r = segment_information(red, t_arr, s_arr)
        assert len(expected) == tau.shape[1]
        for j, (t_exp, r_exp) in enumerate(expected):
            assert tau[0, j] == pytest.approx(t_exp, rel=1e-12)
            assert r[0, j] == pytest.approx(r_exp, rel=1e-12)
        checked += 1
    assert checked > 100


def _matches_brute_force(lanes, coordination, rng: np.random.Generator) -> bool:
    """The reduction's (tau, r) per sub-plan against :func:`brute_force` (False: refused)."""
    from collabassess.plan.reduce import segment_information

    actions = {a for lane in lanes.values() for a in lane}
    detection_set = {a for a in actions if rng.random() < 0.35}
    times = {a: float(rng.uniform(0.1, 5)) for a in actions}
    succ = {a: float(rng.uniform(0.5, 1)) if a in detection_set else 1.0 for a in actions}
    try:
        red = reduce_structure(structure(lanes, coordination), detection_set.__contains__)
    except StructureError:
        return False  # an empty last part (a lane ending on a check): refused, tested elsewhere
    expected = brute_force(lanes, coordination, times, succ, detection_set.__contains__)
    t_arr = {a: np.array([v]) for a, v in times.items()}
    s_arr = {a: np.array([v]) for a, v in succ.items()}
    tau, r = segment_information(red, t_arr, s_arr)
    assert len(expected) == tau.shape[1], (lanes, coordination, sorted(detection_set))
    for j, (t_exp, r_exp) in enumerate(expected):
        assert tau[0, j] == pytest.approx(t_exp, rel=1e-12)
        assert r[0, j] == pytest.approx(r_exp, rel=1e-12)
    return True


def test_reduction_matches_brute_force_on_random_three_lane_plans() -> None:
    """Three lanes grown step by step: a private action on one lane, a joint action on two
    or three, or a coordination product of two lanes' new actions.

    Lanes then start late, idle between joint actions and end early, and a tail
    of one joint action can leave several edges from one node jumping over
    checks (the sweep's counts must add up, not merely be set).
    """
    rng = np.random.default_rng(29)
    checked = 0
    for _ in range(250):
        lanes: dict[str, list[str]] = {"a": [], "b": [], "c": []}
        coordination: list[list[str]] = []
        for step in range(int(rng.integers(3, 12))):
            kind = rng.random()
            if kind < 0.5:
                lanes[str(rng.choice(list(lanes)))].append(f"P{step}")
            elif kind < 0.85:
                members = rng.choice(list(lanes), size=int(rng.integers(2, 4)), replace=False)
                for lane in members:
                    lanes[str(lane)].append(f"J{step}")
            else:
                first, second = rng.choice(list(lanes), size=2, replace=False)
                lanes[str(first)].append(f"C{step}x")
                lanes[str(second)].append(f"C{step}y")
                coordination.append([f"C{step}x", f"C{step}y"])
        lanes = {k: v for k, v in lanes.items() if v}
        if len(lanes) < 2:
            continue
        checked += _matches_brute_force(lanes, coordination, rng)
    assert checked > 100


def test_the_exact_checkpoint_test_gives_one_answer_whatever_its_chunk() -> None:
    """Candidates taken 1, 2, 3 or 7 at a time, or all at once: the same set.

    Every node of random three-lane plans is a candidate here, and the answer
    is also each node's own comparability with every other (networkx).
    """
    from collabassess.plan.reduce import _beside_nothing

    rng = np.random.default_rng(41)
    for _ in range(60):
        lanes: dict[str, list[str]] = {"a": [], "b": [], "c": []}
        for step in range(int(rng.integers(3, 10))):
            if rng.random() < 0.5:
                lanes[str(rng.choice(list(lanes)))].append(f"P{step}")
            else:
                for lane in rng.choice(list(lanes), size=int(rng.integers(2, 4)), replace=False):
                    lanes[str(lane)].append(f"J{step}")
        graph = build_graph(structure({k: v for k, v in lanes.items() if v}))
        order = graph.topological_order()
        assert order is not None
        every = list(range(len(order)))
        whole = _beside_nothing(graph, order, every, chunk=len(every) + 1)
        nx_graph = as_networkx(graph)
        related = {
            i
            for i, node in enumerate(order)
            if len(nx.ancestors(nx_graph, node) | nx.descendants(nx_graph, node)) == len(order) - 1
        }
        assert whole == related
        for chunk in (1, 2, 3, 7):
            assert _beside_nothing(graph, order, every, chunk=chunk) == whole


def test_several_edges_from_one_node_jumping_over_checks_all_count() -> None:
    """Two lanes start late at J2 and J3, and J5 forks into a coordination product.

    Found by a random search: the sweep must add up the edges leaving one node
    (J5 -> C6y and J5 -> J8 both jump over C6x), not merely mark them, or C6x,
    which C6y runs beside, is taken for a checkpoint.  The detection actions
    and times are drawn anew in each of the 40 rounds.
    """
    lanes = {
        "l0": ["J2", "J3", "J5", "J8"],
        "l1": ["P0", "P1", "J2", "J3", "P4", "J5", "C6x", "P7", "J8"],
        "l2": ["J3", "J5", "C6y", "J8"],
    }
    rng = np.random.default_rng(3)
    assert sum(_matches_brute_force(lanes, [["C6x", "C6y"]], rng) for _ in range(40)) > 15


def test_cycle_is_named_with_its_path() -> None:
    s = structure({"left": ["A", "B"], "right": ["B", "A"]})
    with pytest.raises(StructureError) as info:
        reduce_structure(s, lambda a: False)
    assert info.value.code == "plan-cycle"
    assert "A" in info.value.message and "B" in info.value.message


def test_a_coordination_product_inside_a_sub_plan_makes_both_arms_wait() -> None:
    """Left L1 X L2 J, right R1 Y R2 J, coordination [X, Y], J a joint check.

    After the product both arms wait for its slower member, so
    SP1 = max(L1 + X, R1 + Y) + max(L2, R2) + J = max(2, 5) + max(5, 1) + 1 = 11
    (without the wait it would be max(1 + 1 + 5, 4 + 1 + 1) + 1 = 8).
    """
    from collabassess.plan.reduce import segment_information

    s = structure(
        {"left": ["L1", "X", "L2", "J", "E"], "right": ["R1", "Y", "R2", "J"]}, [["X", "Y"]]
    )
    red = reduce_structure(s, {"J"}.__contains__)
    assert [set(seg.actions) for seg in red.segments] == [
        {"L1", "X", "L2", "R1", "Y", "R2", "J"},
        {"E"},
    ]
    times = {"L1": 1.0, "X": 1.0, "L2": 5.0, "R1": 4.0, "Y": 1.0, "R2": 1.0, "J": 1.0, "E": 2.0}
    tau, r = segment_information(
        red,
        {a: np.array([t]) for a, t in times.items()},
        {a: np.array([0.5 if a == "J" else 1.0]) for a in times},
    )
    assert tau.tolist() == [[11.0, 2.0]]
    assert r.tolist() == [[0.5, 1.0]]
    assert not red.segments[0].is_chain and red.segments[1].is_chain
    assert red.segments[0].closing == ("J",)


def test_a_coordination_product_with_a_check_closes_a_sub_plan() -> None:
    """[C, Y] with C a detection action: the product is the checkpoint; both close SP1."""
    s = structure({"left": ["A", "C", "B"], "right": ["D", "Y", "F"]}, [["C", "Y"]])
    red = reduce_structure(s, {"C"}.__contains__)
    assert [set(seg.actions) for seg in red.segments] == [{"A", "C", "D", "Y"}, {"B", "F"}]
    assert set(red.segments[0].closing) == {"C", "Y"}
    times = {"A": 1.0, "C": 2.0, "D": 0.5, "Y": 4.0, "B": 3.0, "F": 1.0}
    from collabassess.plan.reduce import segment_information

    tau, _ = segment_information(
        red, {a: np.array([t]) for a, t in times.items()}, {a: np.ones(1) for a in times}
    )
    assert tau.tolist() == [[4.5, 3.0]]  # max(1 + 2, 0.5 + 4), then max(3, 1)
    # Without a detection member the product is not a checkpoint: one sub-plan.
    one = reduce_structure(s, lambda a: False)
    assert len(one.segments) == 1


def test_action_order_waits_for_lanes_and_whole_products() -> None:
    """Left A X B, right C Y D, product [X, Y]: B and D wait for both X and Y."""
    from collabassess.plan.reduce import action_order

    s = structure({"left": ["A", "X", "B"], "right": ["C", "Y", "D"]}, [["X", "Y"]])
    red = reduce_structure(s, lambda a: False)
    order, preds = action_order(red)
    waits = {order[i]: {order[p] for p in ps} for i, ps in enumerate(preds)}
    assert waits == {
        "A": set(),
        "C": set(),
        "X": {"A"},
        "Y": {"C"},
        "B": {"X", "Y"},
        "D": {"X", "Y"},
    }
    assert sorted(order) == ["A", "B", "C", "D", "X", "Y"]
    for i, ps in enumerate(preds):
        assert all(p < i for p in ps)  # a topological order


def test_dependence_follows_the_dag() -> None:
    from collabassess.plan.reduce import depends_on

    spec = load_spec(SPECS / "rrc-internal.yaml")
    red = evaluate_plan(spec, "R2").groups[0].reduction
    assert depends_on(red, "A3", "A3")
    assert depends_on(red, "A3", "A5") and depends_on(red, "A3", "A10")
    assert not depends_on(red, "A3", "A4")  # the other arm
    assert not depends_on(red, "A5", "A3")  # not backwards
    assert red.absorbed(lambda a: spec.model.actions[a].detection) == [("A3", 0)]
    assert red.actions == [a for seg in red.segments for a in seg.actions]
    assert sorted(red.actions) == sorted(f"A{i}" for i in range(1, 11))
    assert [len(seg.actions) for seg in red.segments] == [5, 5]


def test_a_lane_ending_on_a_check_leaves_an_empty_sub_plan() -> None:
    with pytest.raises(StructureError) as info:
        reduce_structure(structure({"arm": ["A", "C"]}), {"C"}.__contains__)
    assert info.value.code == "subplan-empty"
    assert info.value.path == ("lanes",)


def test_a_cycle_through_a_product_is_named() -> None:
    """Left X A, right A Y, product [X, Y]: A waits for Y (via the product), Y for A."""
    s = structure({"left": ["X", "A"], "right": ["A", "Y"]}, [["X", "Y"]])
    with pytest.raises(StructureError) as info:
        reduce_structure(s, lambda a: False)
    assert info.value.code == "plan-cycle" and info.value.path == ("lanes",)
    assert "(coordination)" in info.value.message
    names = info.value.message.split(": ", 1)[1].split(" -> ")
    assert names[0] == names[-1]  # a closed path, whichever node it starts from
    assert set(names) == {"A", "Y", "(coordination)"} and len(names) == 4


def test_segment_time_of_a_chain_and_of_a_fork() -> None:
    from collabassess.plan.reduce import segment_information

    one = reduce_structure(structure({"arm": ["A", "B", "C"]}), lambda a: False)
    assert one.segments[0].is_chain and one.segments[0].closing == ()
    times = {"A": np.array([1.0, 2.0]), "B": np.array([3.0, 0.5]), "C": np.array([0.25, 4.0])}
    tau, r = segment_information(one, times, {a: np.ones(2) for a in times})
    assert tau.tolist() == [[4.25], [6.5]] and r.tolist() == [[1.0], [1.0]]
    fork = reduce_structure(
        structure({"l": ["J", "A", "K"], "r": ["J", "B", "K"]}), lambda a: False
    )
    assert not fork.segments[0].is_chain
    t = {"J": np.array([1.0]), "A": np.array([5.0]), "B": np.array([2.0]), "K": np.array([0.5])}
    succ = {"J": np.array([0.5]), "A": np.array([0.5]), "B": np.array([1.0]), "K": np.array([1.0])}
    tau, r = segment_information(fork, t, succ)
    assert tau.tolist() == [[6.5]] and r.tolist() == [[0.25]]
