"""Exports of one selected variant: the PRISM model, and diagrams of its plan and its chain."""

from __future__ import annotations

from collabassess.engine.concurrent import EvaluationOptions, action_network, solve_variant
from collabassess.engine.select import SelectedVariant
from collabassess.exception import ExportError
from collabassess.export import diagrams
from collabassess.export.prism import concurrent_prism_model, prism_model
from collabassess.levels import variant_words
from collabassess.markov.chain import state_meanings

__all__ = ["EXPORT_GRAPHS", "EXPORT_TARGETS", "export_selected"]

EXPORT_TARGETS = ("prism", "dot", "mermaid")
EXPORT_GRAPHS = ("plan", "chain")


def export_selected(
    chosen: SelectedVariant,
    target: str,
    graph: str = "plan",
    options: EvaluationOptions | None = None,
) -> str:
    """The PRISM model (``target="prism"``), or the DOT / Mermaid text of the plan or chain.

    With ``options.semantics == "concurrent"`` the chain is the concurrent one
    (explicit states; diagrams up to MAX_DIAGRAM_STATES states).

    Raises
    ------
    ExportError
        ``target`` or ``graph`` is not one of EXPORT_TARGETS / EXPORT_GRAPHS, or a
        concurrent chain too large to draw.
    """
    if target not in EXPORT_TARGETS:
        raise ExportError(
            f"target={target!r} is not an export target; targets: " + ", ".join(EXPORT_TARGETS)
        )
    if graph not in EXPORT_GRAPHS:
        raise ExportError(f"graph={graph!r} is not a graph; graphs: " + ", ".join(EXPORT_GRAPHS))
    model = chosen.spec.model
    reduction = chosen.reduction
    title = " ".join([chosen.task_plan, variant_words(chosen.variant, " ")]).rstrip()
    options = options or EvaluationOptions()
    if options.semantics == "concurrent" and (target == "prism" or graph == "chain"):
        return _export_concurrent(chosen, target, options, title)
    actions = [list(seg.actions) for seg in reduction.segments]
    meanings = state_meanings([f"SP{j + 1}" for j in range(len(actions))])
    args = (chosen.tau.tolist(), chosen.r.tolist(), chosen.setup_time, chosen.troubleshooting_time)
    if target == "prism":
        return prism_model(*args, title=title, subplan_actions=actions)
    if target == "dot":
        return (
            diagrams.plan_dot(model, reduction, title)
            if graph == "plan"
            else diagrams.chain_dot(*args, meanings, title)
        )
    return (
        diagrams.plan_mermaid(model, reduction)
        if graph == "plan"
        else diagrams.chain_mermaid(*args, meanings)
    )


def _export_concurrent(
    chosen: SelectedVariant, target: str, options: EvaluationOptions, title: str
) -> str:
    timed = chosen.timed_network(options.cv)
    if target == "prism":  # structured: Storm builds the chain, so no state limit applies here
        return concurrent_prism_model(action_network(timed), title=title)
    chain = solve_variant(timed, options.max_states).chain
    if chain.state_count > diagrams.MAX_DIAGRAM_STATES:
        raise ExportError(
            f"the concurrent chain has {chain.state_count:,} states, too many to draw (at most "
            f"{diagrams.MAX_DIAGRAM_STATES}); export it with target='prism' instead"
        )
    if target == "dot":
        return diagrams.concurrent_chain_dot(chain, title)
    return diagrams.concurrent_chain_mermaid(chain)
