"""The CTMC of a task-plan variant in the PRISM language, for PRISM and Storm.

``R{"products"}=? [ LRA ]`` on the exported model equals collabassess's APR.
Under the thesis semantics the reward structure "products" pays r_m / tau_m
per second in state Sm, so its long-run average is pi_m r_m / tau_m
(eq. 3.50).  Under the concurrent semantics the export is structured (one
variable per timed action, see :func:`concurrent_prism_model`): the model
checker builds the product chain itself, so the export's size grows with the
plan, not with the number of states.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from collabassess.exception import ExportError
from collabassess.markov.concurrent import ActionNetwork

__all__ = ["LRA_PROPERTY", "MAX_SPLIT_CHECKS", "concurrent_prism_model", "prism_model"]

LRA_PROPERTY = 'R{"products"}=? [ LRA ]'

#: At most this many zero-time checks may depend on one timed action's completion
#: together with other actions (each doubles that action's completion commands).
MAX_SPLIT_CHECKS = 10

RUNNING, SETUP, TROUBLE = 0, 1, 2


def _num(value: float) -> str:
    return repr(float(value))


def prism_model(
    tau: Sequence[float],
    r: Sequence[float],
    setup_time: float,
    troubleshooting_time: float,
    *,
    title: str = "task plan",
    subplan_actions: Sequence[Sequence[str]] | None = None,
) -> str:
    """PRISM ``ctmc`` text: state s = 0 setup, 1..m sub-plans, m + 1 troubleshooting."""
    tau_a = np.asarray(tau, dtype=float)
    r_a = np.asarray(r, dtype=float)
    m = len(tau_a)
    trouble = m + 1
    lines = [
        f"// collabassess export: {title}",
        "// states: s=0 setup, s=1..m executing sub-plan j, s=m+1 troubleshooting",
        f"// check: {LRA_PROPERTY}  (= APR, products per second)",
        "// Storm reads PRISM-style CTMC commands with -pc (stormpy: prism_compatibility=True)",
        "ctmc",
        "",
        "module task_plan",
        f"  s : [0..{trouble}] init 0;",
        f"  [] s=0 -> {_num(1 / setup_time)} : (s'=1);",
    ]
    for j in range(1, m):
        tj, rj = tau_a[j - 1], r_a[j - 1]
        branches = []
        if rj > 0:
            branches.append(f"{_num(rj / tj)} : (s'={j + 1})")
        if rj < 1:
            branches.append(f"{_num((1 - rj) / tj)} : (s'={trouble})")
        lines.append(f"  [] s={j} -> {' + '.join(branches)};")
    lines.append(f"  [] s={m} -> {_num(1 / tau_a[-1])} : (s'=1);")
    lines.append(f"  [] s={trouble} -> {_num(1 / troubleshooting_time)} : (s'=0);")
    lines += ["endmodule", "", 'label "setup" = s=0;', f'label "troubleshooting" = s={trouble};']
    for j in range(1, m + 1):
        comment = ""
        if subplan_actions is not None:
            comment = f"  // {', '.join(subplan_actions[j - 1])}"
        lines.append(f'label "SP{j}" = s={j};{comment}')
    lines += ["", 'rewards "products"', f"  s={m} : {_num(r_a[-1] / tau_a[-1])};", "endrewards", ""]
    return "\n".join(lines)


class _Concurrent:
    """What the structured export needs: timed actions, zero-time checks folded in."""

    def __init__(self, net: ActionNetwork):
        self.net = net
        n = len(net.actions)
        self.timed = [i for i in range(n) if net.time[i] > 0]
        self.count = {i: net.phase_types[i].phase_count for i in self.timed}
        #: The timed actions that action i waits for (through zero-time ones).
        self.pre: list[frozenset[int]] = [frozenset()] * n
        for i in _topological(net):
            self.pre[i] = frozenset().union(
                *({p} if net.time[p] > 0 else self.pre[p] for p in net.predecessors[i])
            )
        self.r = [float(net.success[i]) if net.detection[i] else 1.0 for i in range(n)]
        self.checks = [i for i in range(n) if net.time[i] == 0 and self.r[i] < 1]
        self.start_success = math.prod(self.r[z] for z in self.checks if not self.pre[z])
        later: dict[int, set[int]] = {i: set() for i in range(n)}
        for i in range(n):
            for t in self.pre[i]:
                later[t].add(i)
        self.ends = {a for a in self.timed if not any(self.net.time[d] > 0 for d in later[a])}

    def done(self, actions: frozenset[int] | set[int]) -> str:
        """The guard "all these timed actions are done" (true for none)."""
        return " & ".join(f"a{t}={self.count[t]}" for t in sorted(actions)) or "true"

    def reset(self, mode: int) -> str:
        return " & ".join([f"(mode'={mode})"] + [f"(a{t}'=0)" for t in self.timed])


def _topological(net: ActionNetwork) -> list[int]:
    order: list[int] = []
    placed: set[int] = set()
    pending = list(range(len(net.actions)))
    while pending:
        ready = [i for i in pending if all(p in placed for p in net.predecessors[i])]
        if not ready:
            raise ExportError("the plan's predecessors form a cycle")
        order += ready
        placed.update(ready)
        pending = [i for i in pending if i not in placed]
    return order


def _branches(pairs: Sequence[tuple[float, str]]) -> str:
    return " + ".join(f"{_num(rate)} : {update}" for rate, update in pairs if rate > 0)


def _advances(model: _Concurrent, a: int, guard: str) -> list[str]:
    """Going on from phase j to j + 1; runs of equal rates without completion as one command."""
    fit = model.net.phase_types[a]
    advance, finish = fit.advance_rates(), fit.completion_rates()
    lines, j = [], 0
    while j < fit.phase_count - 1:
        last = j
        while (
            last + 1 < fit.phase_count - 1
            and finish[j] == finish[last + 1] == 0
            and advance[last + 1] == advance[j]
        ):
            last += 1
        at = f"a{a}={j}" if last == j else f"a{a}>={j} & a{a}<={last}"
        lines.append(f"  [] {guard} & {at} -> {_num(advance[j])} : (a{a}'=a{a}+1);")
        j = last + 1
    return lines


def _completions(model: _Concurrent, a: int, guard: str) -> tuple[list[str], list[str]]:
    """Commands and "products" reward items of action ``a`` completing from each phase."""
    finish = model.net.phase_types[a].completion_rates()
    checks = [z for z in model.checks if a in model.pre[z]]
    split = [z for z in checks if model.pre[z] != {a}]
    if len(split) > MAX_SPLIT_CHECKS:
        raise ExportError(
            f"{model.net.actions[a]!r} enables {len(split)} zero-time checks that also wait for "
            f"other actions (at most {MAX_SPLIT_CHECKS} can be exported): give them a time > 0"
        )
    fixed = math.prod(model.r[z] for z in checks if z not in split) * model.r[a]
    others = set(model.timed) - {a} - model.pre[a]
    commands, rewards = [], []
    for j in np.flatnonzero(finish > 0).tolist():
        rate, at = float(finish[j]), f"{guard} & a{a}={j}"
        if a in model.ends:
            rho = fixed * math.prod(model.r[z] for z in split)
            product = f"{at} & {model.done(others)}" if others else at
            success = rate * rho * model.start_success
            commands.append(
                f"  [] {product} -> "
                + _branches(
                    [(success, model.reset(RUNNING)), (rate - success, model.reset(TROUBLE))]
                )
                + ";"
            )
            if rate * rho > 0:
                rewards.append(f"  {product} : {_num(rate * rho)};")
            if not others:
                continue
            at = f"{at} & !({model.done(others)})"
        for chosen in itertools.product((True, False), repeat=len(split)):
            terms = [
                model.done(model.pre[z] - {a}) if on else f"!({model.done(model.pre[z] - {a})})"
                for z, on in zip(split, chosen, strict=True)
            ]
            rho = fixed * math.prod(model.r[z] for z, on in zip(split, chosen, strict=True) if on)
            branches = [
                (rate * rho, f"(a{a}'={model.count[a]})"),
                (rate * (1 - rho), model.reset(TROUBLE)),
            ]
            commands.append(f"  [] {' & '.join([at, *terms])} -> {_branches(branches)};")
    return commands, rewards


def concurrent_prism_model(net: ActionNetwork, *, title: str = "task plan") -> str:
    """The concurrent semantics of a network as a structured PRISM ``ctmc``, reward "products".

    Variables: ``mode`` (0 running, 1 setup, 2 troubleshooting) and, for each
    timed action i with n_i phases, ``a{i}`` in 0..n_i: its phase while it
    waits or runs, n_i once it is done.  Action i runs while its timed
    predecessors are done; in phase j it goes on at rate lambda_j c_j and
    completes at rate lambda_j (1 - c_j).  Zero-time actions have no
    variable: they are done once the timed actions they wait for are, and a
    zero-time check's success r is folded into the completion that enables
    it (one command per subset of the checks it may enable; at most
    MAX_SPLIT_CHECKS of them may also wait for other actions).  A failing
    check sends every variable back to 0 in troubleshooting (rate 1 / tR to
    setup, 1 / t0 to running); the completion that finishes the plan restarts
    it, and the reward "products" pays that completion's rate times its
    success in every state that has it, so ``R{"products"}=? [ LRA ]`` is the
    APR.  The reachable states are those of
    :func:`~collabassess.markov.concurrent.build_chain` (minus troubleshooting
    when no check can fail).

    Raises
    ------
    ExportError
        A timed action whose completion may enable more than MAX_SPLIT_CHECKS
        zero-time checks that also wait for other actions.
    """
    model = _Concurrent(net)
    lines = [
        f"// collabassess export: {title} (concurrent semantics)",
        "// mode=0 running, mode=1 setup, mode=2 troubleshooting; a<i> = phase of action i,",
        "// = its phase count once done (zero-time actions are folded into the guards)",
        f"// check: {LRA_PROPERTY}  (= APR, products per second)",
        "// Storm reads PRISM-style CTMC commands with -pc (stormpy: prism_compatibility=True)",
        "ctmc",
        "",
        "module task_plan",
        f"  mode : [0..2] init {SETUP};",
    ]
    lines += [f"  a{i} : [0..{model.count[i]}] init 0;  // {net.actions[i]}" for i in model.timed]
    start = model.start_success / net.setup_time
    lines.append(
        f"  [] mode={SETUP} -> "
        + _branches(
            [(start, f"(mode'={RUNNING})"), (1 / net.setup_time - start, f"(mode'={TROUBLE})")]
        )
        + ";"
    )
    lines.append(f"  [] mode={TROUBLE} -> {_num(1 / net.troubleshooting_time)} : (mode'={SETUP});")
    rewards: list[str] = []
    for a in model.timed:
        guard = f"mode={RUNNING}" + (f" & {model.done(model.pre[a])}" if model.pre[a] else "")
        lines += _advances(model, a, guard)
        commands, items = _completions(model, a, guard)
        lines += commands
        rewards += items
    lines += ["endmodule", "", f'label "setup" = mode={SETUP};']
    lines += [f'label "troubleshooting" = mode={TROUBLE};', "", 'rewards "products"']
    return "\n".join([*lines, *rewards, "endrewards", ""])
