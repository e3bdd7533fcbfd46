"""One process written in several forms gives one answer (hypothesis, quick suite).

A random multi-lane plan is built from *sync events* (coordination products
or joint actions among two or more running lanes); lanes may end at an event
while others carry on, and the last lane still running finishes with a tail
that may hold checks.  The same process is then written

* with each lane that ends at the last event joining the survivor's tail as
  joint actions (the waiting agents join the inspection),
* with zero-time padding actions in series inside lanes,
* with the lanes listed in another order,

and the thesis APR must agree to 1e-12.  The minimal case of a lane that
ends at a coordination product is pinned by hand: APR = 0.8 / 7.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from collabassess.api import from_dict
from collabassess.engine.check import check_spec, errors_of
from collabassess.engine.concurrent import EvaluationOptions
from collabassess.engine.evaluate import evaluate_spec
from collabassess.taskspec.load import spec_from_data

SUCCESS = st.sampled_from([0.5, 0.8, 0.95, 1.0])
TIME = st.sampled_from([0.5, 1.0, 1.5, 2.0, 3.25])


@dataclass
class _Plan:
    actions: dict[str, dict] = field(default_factory=dict)
    lanes: dict[str, list[str]] = field(default_factory=dict)
    coordination: list[list[str]] = field(default_factory=list)
    survivor: str = ""
    tail: list[str] = field(default_factory=list)
    ended_last: list[str] = field(default_factory=list)

    def new_action(self, draw: st.DrawFn, detection: bool) -> str:
        name = f"x{len(self.actions)}"
        entry: dict = {"time": draw(TIME)}
        if detection:
            entry.update(detection=True, success=draw(SUCCESS))
        self.actions[name] = entry
        return name


def _privates(draw: st.DrawFn, plan: _Plan, lane: str, most: int, checks: bool) -> None:
    for _ in range(draw(st.integers(0, most))):
        plan.lanes[lane].append(plan.new_action(draw, checks and draw(st.booleans())))


def _sync(draw: st.DrawFn, plan: _Plan, members: list[str]) -> bool:
    """Add a sync event; True when a lane may end there (no lane ends with a check)."""
    if draw(st.booleans()):  # a joint action: one action in every member lane
        check = draw(st.booleans())
        joint = plan.new_action(draw, check)
        for lane in members:
            plan.lanes[lane].append(joint)
        return not check
    # A coordination product: one action per member lane.
    group = [plan.new_action(draw, False) for _ in members]
    for lane, action in zip(members, group, strict=True):
        plan.lanes[lane].append(action)
    plan.coordination.append(group)
    return True


@st.composite
def plans(draw: st.DrawFn) -> _Plan:
    plan = _Plan()
    tail_start = 0
    alive = [f"L{i}" for i in range(draw(st.integers(2, 3)))]
    plan.lanes = {lane: [plan.new_action(draw, False)] for lane in alive}
    for _ in range(draw(st.integers(1, 3))):
        for lane in alive:
            _privates(draw, plan, lane, 2, checks=True)
        members = draw(st.lists(st.sampled_from(alive), min_size=2, unique=True))
        may_end = _sync(draw, plan, sorted(members, key=alive.index))
        ending = [lane for lane in members if may_end and draw(st.booleans())]
        if len(ending) == len(alive):
            ending = ending[1:]
        if len(alive) - len(ending) == 1 and not set(alive) - set(ending) <= set(members):
            ending = []  # the lane left running must take part in the event
        if len(alive) - len(ending) == 1:  # every lane but one ends here
            plan.ended_last = ending
            alive = [lane for lane in alive if lane not in ending]
            tail_start = len(plan.lanes[alive[0]])
            break
        alive = [lane for lane in alive if lane not in ending]
        if len(alive) < 2:
            break
    for lane in alive:
        _privates(draw, plan, lane, 3, checks=True)
        plan.lanes[lane].append(plan.new_action(draw, False))  # no lane ends with a check
    plan.survivor = alive[0] if len(alive) == 1 else ""
    if plan.survivor and plan.ended_last:
        # The survivor's actions after the lanes ended (they are all its own).
        plan.tail = plan.lanes[plan.survivor][tail_start:]
    return plan


def _spec(plan: _Plan) -> dict:
    actions = {
        "setup": {"kind": "setup", "time": 0.5},
        "fix": {"kind": "troubleshooting", "time": 5.0},
        **plan.actions,
    }
    task_plan: dict = {"agent": "R", "lanes": plan.lanes}
    if plan.coordination:
        task_plan["coordination"] = plan.coordination
    return {
        "version": 1,
        "task": {"name": "forms"},
        "agents": {"R": {"type": "robot", "manipulators": sorted(plan.lanes)}},
        "actions": actions,
        "task_plans": {"P": task_plan},
    }


def _thesis_apr(plan: _Plan) -> float:
    spec = spec_from_data(_spec(plan))
    assert not errors_of(check_spec(spec, warnings=False))  # the gap search is not needed here
    return float(evaluate_spec(spec).plans[0].apr[0])


def _joined(plan: _Plan) -> _Plan:
    """Every lane that ended at the last event joins the survivor's tail."""
    other = copy.deepcopy(plan)
    for lane in plan.ended_last:
        other.lanes[lane] = [*other.lanes[lane], *plan.tail]
    return other


def _padded(plan: _Plan, where: list[int]) -> _Plan:
    """A zero-time action in series before some action of each lane."""
    other = copy.deepcopy(plan)
    for k, (_lane, sequence) in enumerate(sorted(other.lanes.items())):
        at = where[k % len(where)] % len(sequence)
        name = f"pad{k}"
        other.actions[name] = {"time": 0.0}
        sequence.insert(at, name)
    return other


def _reordered(plan: _Plan) -> _Plan:
    other = copy.deepcopy(plan)
    other.lanes = dict(reversed(list(other.lanes.items())))
    return other


FORMS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@FORMS
@given(plans())
def test_a_lane_ending_at_an_event_equals_joining_the_survivors_tail(plan: _Plan) -> None:
    assume(plan.ended_last and plan.tail)
    assert math.isclose(_thesis_apr(plan), _thesis_apr(_joined(plan)), rel_tol=1e-12)


@FORMS
@given(plans(), st.lists(st.integers(0, 20), min_size=1, max_size=3))
def test_zero_time_padding_in_series_changes_nothing(plan: _Plan, where: list[int]) -> None:
    """Where the pads leave the checkpoints as they were, the APR is the same.

    A pad put where its lane would otherwise wait (between two joint actions,
    or before a late start) runs beside the other lanes' checks there: the
    thesis form is a matter of structure, so those checks are absorbed, as
    after a lane that goes on past a product (the semantics-gap warning then
    says the thesis answer is off).
    """
    padded = _padded(plan, where)
    assume(_closers(padded) == _closers(plan))
    assert math.isclose(_thesis_apr(plan), _thesis_apr(padded), rel_tol=1e-12)


def _closers(plan: _Plan) -> list[tuple[str, ...]]:
    """The checkpoints of the plan's sub-plans (the actions that close them)."""
    reduction = evaluate_spec(spec_from_data(_spec(plan))).plans[0].groups[0].reduction
    return [seg.closing for seg in reduction.segments]


@FORMS
@given(plans())
def test_the_order_of_the_lanes_changes_nothing(plan: _Plan) -> None:
    assert math.isclose(_thesis_apr(plan), _thesis_apr(_reordered(plan)), rel_tol=1e-12)


TAIL_AFTER_BARRIER = {
    "version": 1,
    "task": {"name": "tail-after-barrier"},
    "agents": {"R": {"type": "robot", "manipulators": ["a", "b"]}},
    "actions": {
        "setup": {"kind": "setup", "time": 1},
        "fix": {"kind": "troubleshooting", "time": 10},
        "a1": {"time": 2},
        "b1": {"time": 3},
        "b2": {"time": 1, "success": 0.8, "detection": True},
        "b3": {"time": 1},
    },
    "task_plans": {
        "P": {
            "agent": "R",
            "lanes": {"a": ["a1"], "b": ["b1", "b2", "b3"]},
            "coordination": [["a1", "b1"]],
        },
    },
}


def test_a_check_after_a_lane_ends_is_a_checkpoint() -> None:
    # Attempt: 3 s to the barrier, 1 s check; success 0.8 then 1 s more; a failure
    # costs 10 s troubleshooting and 1 s setup: APR = 0.8 / (4 + 0.8 + 0.2 * 11) = 0.8 / 7.
    evaluation = evaluate_spec(from_dict(TAIL_AFTER_BARRIER))
    plan = evaluation.plans[0]
    assert math.isclose(float(plan.apr[0]), 0.8 / 7, rel_tol=1e-14)
    segments = plan.groups[0].reduction.segments
    assert [s.actions for s in segments] == [("a1", "b1", "b2"), ("b3",)]
    joined = copy.deepcopy(TAIL_AFTER_BARRIER)
    joined["task_plans"]["P"]["lanes"]["a"] = ["a1", "b2", "b3"]
    assert math.isclose(
        float(evaluate_spec(from_dict(joined)).plans[0].apr[0]), 0.8 / 7, rel_tol=1e-14
    )


@st.composite
def idle_lanes(draw: st.DrawFn) -> tuple[_Plan, _Plan]:
    """A lane that idles until, and between, the joint actions it shares with a busy lane.

    The busy lane ``M`` runs private actions (some checks) and joint actions
    with lane ``W``, which does nothing else until its last joint action and
    may go on after it with a tail of its own.  The second form has ``W`` join
    every action of ``M`` up to that joint action instead (the same process:
    a joint action is one action, so ``W`` waits either way).
    """
    plan = _Plan()
    busy: list[str] = []
    joints: list[str] = []
    for _ in range(draw(st.integers(1, 6))):
        if draw(st.booleans()):
            joint = plan.new_action(draw, draw(st.booleans()))
            busy.append(joint)
            joints.append(joint)
        else:
            busy.append(plan.new_action(draw, draw(st.booleans())))
    if not joints:
        joints.append(plan.new_action(draw, draw(st.booleans())))
        busy.append(joints[-1])
    last = busy.index(joints[-1])
    tail = [plan.new_action(draw, draw(st.booleans())) for _ in range(draw(st.integers(0, 2)))]
    busy.append(plan.new_action(draw, False))  # no lane ends with a check
    if tail or plan.actions[joints[-1]].get("detection"):
        tail.append(plan.new_action(draw, False))
    plan.lanes = {"M": busy, "W": [*joints, *tail]}
    joined = copy.deepcopy(plan)
    joined.lanes["W"] = [*busy[: last + 1], *tail]
    return plan, joined


@FORMS
@given(idle_lanes())
def test_a_lane_idle_until_or_between_joint_actions_equals_joining_them(
    forms: tuple[_Plan, _Plan],
) -> None:
    """The checks of the busy lane are checkpoints either way: nothing runs beside them.

    (Before, the idle lane's edges from the start, or between two joint actions,
    jumped over them, and they were absorbed into one sub-plan.)
    """
    idle, joined = forms
    assert math.isclose(_thesis_apr(idle), _thesis_apr(joined), rel_tol=1e-12)
    if _checks_are_checkpoint_actions(idle):  # and the concurrent semantics, by another road
        assert math.isclose(_deterministic_apr(idle), _thesis_apr(idle), rel_tol=1e-12)


LATE_START = {
    "version": 1,
    "task": {"name": "late-start"},
    "agents": {"R": {"type": "robot", "manipulators": ["arm"]}, "P": {"type": "human"}},
    "actions": {
        "setup": {"kind": "setup", "time": 1},
        "fix": {"kind": "troubleshooting", "time": 10},
        "a1": {"time": 3},
        "a2": {"time": 1, "success": 0.8, "detection": True},
        "j": {"time": 2},
        "b1": {"time": 1, "success": 0.9, "detection": True},
        "b2": {"time": 1},
    },
    "task_plans": {
        "late": {"agents": ["R", "P"], "lanes": {"R": ["a1", "a2", "j"], "P": ["j", "b1", "b2"]}}
    },
}


def test_a_check_before_a_lane_starts_is_a_checkpoint() -> None:
    """P starts at the joint action j: before it only R works, so a2 ends a sub-plan.

    SP1 = a1 a2 (4 s, r 0.8), SP2 = j b1 (3 s, r 0.9), SP3 = b2 (1 s); a failure
    before SP3 costs 10 s troubleshooting and 1 s setup: E = 4 + 0.8 * 3 + 0.72 * 1
    + 0.28 * 11 = 10.2 s and APR = 0.72 / 10.2.  No warning: the thesis form is
    exact here (fixed times, every check ending its sub-plan).
    """
    spec = from_dict(LATE_START)
    plan = evaluate_spec(spec).plans[0]
    assert math.isclose(float(plan.apr[0]), 0.72 / 10.2, rel_tol=1e-14)
    segments = plan.groups[0].reduction.segments
    assert [s.actions for s in segments] == [("a1", "a2"), ("j", "b1"), ("b2",)]
    assert [d.code for d in spec.warnings if d.severity.value == "warning"] == []


def _checks_are_checkpoint_actions(plan: _Plan) -> bool:
    """Every check is itself an action on every path (not a member of a product)."""
    spec = spec_from_data(_spec(plan))
    reduction = evaluate_spec(spec).plans[0].groups[0].reduction
    closers = {seg.closing for seg in reduction.segments}
    checks = [a for a, entry in plan.actions.items() if entry.get("detection")]
    return all((check,) in closers for check in checks)


def _deterministic_apr(plan: _Plan) -> float:
    spec = spec_from_data(_spec(plan))
    options = EvaluationOptions(semantics="concurrent", distribution="deterministic")
    concurrent = evaluate_spec(spec, options=options).plans[0]
    assert concurrent.concurrent is not None
    assert concurrent.concurrent[0].solver == "deterministic"
    return float(concurrent.apr[0])


@FORMS
@given(plans())
def test_deterministic_concurrent_equals_the_thesis_where_the_thesis_is_exact(
    plan: _Plan,
) -> None:
    # With fixed times and every check on a checkpoint, an attempt aborts exactly where
    # its sub-plan ends: the two semantics are the same process.
    assume(_checks_are_checkpoint_actions(plan))
    assert math.isclose(_deterministic_apr(plan), _thesis_apr(plan), rel_tol=1e-12)
