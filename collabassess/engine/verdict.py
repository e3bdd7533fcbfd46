"""The decision up front: which variant wins, by how much, how sure, and what to watch.

:func:`decide` reads an evaluation (the spec's variants, nominal information)
or a measured study (``--data``: one variant per experiment) and returns a
:class:`Verdict`:

- the **best** variant and the **runner-up**: the first two of the ranking by
  the evaluation's ``rank_by`` (APR unless told otherwise; a measured study is
  ranked by its experiments' APR);
- the **margin** of the best over the runner-up, absolute and relative:
  Delta APR = A_best - A_runner (1/s) and 100 Delta APR / A_runner (%); the same
  for NPV when the spec has economics (relative to |NPV_runner|).  Signed: under
  ``--rank-by npv`` the best may make fewer products than the runner-up;
- **how sure**: ``certainty`` is ``exact`` (nominal information through the
  model: no input uncertainty was given, so there is no interval), ``monte-carlo``
  (a concurrent chain too large to solve: each APR has the 95 % interval of its
  simulation, and ``separated`` says whether the two intervals are apart) or
  ``bootstrap`` (measured data: each experiment's bootstrap interval at
  ``level`` and P(best), the share of joint draws in which it has the largest
  APR; see :mod:`collabassess.engine.uncertainty`) or ``input-draws``
  (``evaluate --input-draws``: the variants are ranked at the inputs' values,
  and each contender has its APR interval at ``level`` and its P(best) over the
  joint draws of the inputs given as ranges; ``separated`` is None, as both
  APRs move with the same draws and P(best) measures the order);
- the **payback**: each contender's discounted payback of its own investment
  (periods), and, when the best costs more up front, the discounted payback of
  that extra investment from the extra cash flow, Delta I = I_best - I_runner
  repaid by Delta F = F_best - F_runner per second;
- the **top improvement lever** of the best variant (for an evaluation: its
  first :func:`~collabassess.engine.sensitivity.levers` entry, none where the
  answer is a Monte Carlo estimate; for measured data none);
- the **warnings that affect** the best or the runner-up: the spec's findings
  (warnings and info) about its task plan, about one of the actions its
  variant runs, or about a strategy or agent it uses.  A finding about the
  whole file, or about something the two variants do not use (an unused
  action), is left out; so are, under the concurrent semantics, the findings
  about the thesis form only (:data:`THESIS_FORM_CODES`: an absorbed check, a
  single sub-plan, the semantics gap), which that answer does not have.  For
  measured data, the findings about the two experiments' rows follow (an
  episode cut off in the middle of an experiment).

Plain text, Markdown and JSON renderings are in :mod:`collabassess.report.verdict`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from collabassess.diagnostics import Diagnostic
from collabassess.draws import probability_best
from collabassess.economics.cashflow import discounted_payback
from collabassess.engine.evaluate import Evaluation, PlanEvaluation
from collabassess.engine.materialise import ranking
from collabassess.engine.sensitivity import Lever, levers
from collabassess.exception import AnalysisError, SelectionError
from collabassess.levels import strategies_on, variant_label
from collabassess.results import ExperimentResult, InputChances, MeasuredStudy
from collabassess.taskspec.ranges import ranged_inputs
from collabassess.taskspec.spec import Spec

__all__ = [
    "THESIS_FORM_CODES",
    "Contender",
    "Lever",
    "Margin",
    "Verdict",
    "affects",
    "agreement",
    "decide",
    "experiment_chances",
    "locate_variant",
    "relative_change",
]


#: Findings about how the thesis form reads a plan: they do not touch a concurrent answer.
THESIS_FORM_CODES = frozenset(
    {"detection-absorbed", "single-subplan", "semantics-gap", "semantics-gap-unchecked"}
)


@dataclass(frozen=True)
class Contender:
    """The best variant or the runner-up, with its figures.

    ``experiment`` names the measured experiment (None for a spec's variant);
    money is None without economics (``payback_periods`` NaN: never pays back);
    ``apr_interval`` exists for a Monte Carlo APR and for measured data,
    ``p_best`` for measured data only.
    """

    rank: int
    task_plan: str
    variant: dict[str, bool]
    label: str
    apr: float
    experiment: str | None = None
    npv: float | None = None
    payback_periods: float | None = None
    cost_per_part: float | None = None
    investment: float | None = None
    cash_flow_per_second: float | None = None
    apr_interval: tuple[float, float] | None = None
    p_best: float | None = None


@dataclass(frozen=True)
class Margin:
    """The best minus the runner-up: APR (1/s) and NPV, absolute and in % of the runner-up."""

    apr: float
    apr_percent: float
    npv: float | None = None
    npv_percent: float | None = None


@dataclass(frozen=True)
class Verdict:
    """The decision in one place: see the module's description for each field's meaning."""

    source: str  # "nominal" (the spec's variants) or "measured" (experiments)
    semantics: str
    rank_by: str
    ranked: int  # how many variants (or experiments) were ranked
    best: Contender
    runner_up: Contender | None
    margin: Margin | None
    certainty: str  # "exact", "monte-carlo", "bootstrap" or "input-draws"
    level: float | None  # of the intervals (None when exact)
    separated: bool | None  # the two APR intervals do not overlap (None without both)
    currency: str
    extra_investment: float | None  # I_best - I_runner (None without money)
    extra_payback_periods: float | None  # of that extra investment, when it is > 0
    warnings: tuple[Diagnostic, ...]
    top_lever: Lever | None = None
    #: How many inputs the spec gives as ranges (a nominal answer takes their values).
    ranged_inputs: int = 0
    #: A sweep's rows kept per plan when that left the runner-up out (None otherwise).
    kept_top: int | None = None


def relative_change(new: float, base: float) -> float:
    """100 (new - base) / |base| in %; 0 when both are 0, +-inf when only the base is.

    Examples
    --------
    >>> relative_change(1.1, 1.0), relative_change(-5.0, -10.0)
    (10.000000000000009, 50.0)
    """
    if base == 0:
        return 0.0 if new == 0 else math.copysign(math.inf, new)
    return 100.0 * (new - base) / abs(base)


def affects(finding: Diagnostic, task_plan: str, actions: set[str], uses: set[str]) -> bool:
    """Whether a finding concerns a variant of ``task_plan`` that runs ``actions``.

    ``uses`` are the strategies on (or applied) in the variant and its agents.
    """
    if len(finding.path) < 2:
        return False
    kind, name = finding.path[0], finding.path[1]
    if kind == "task_plans":
        return name == task_plan
    if kind == "actions":
        return name in actions
    if kind in ("strategies", "agents"):
        return name in uses
    return False


def _relevant(
    warnings: Sequence[Diagnostic],
    scopes: Sequence[tuple[str, set[str], set[str]]],
    semantics: str,
) -> tuple[Diagnostic, ...]:
    dropped = THESIS_FORM_CODES if semantics == "concurrent" else frozenset()
    return tuple(
        d for d in warnings if d.code not in dropped and any(affects(d, *scope) for scope in scopes)
    )


def _margin(best: Contender, runner: Contender | None) -> Margin | None:
    if runner is None:
        return None
    npv = npv_percent = None
    if best.npv is not None and runner.npv is not None:
        npv = best.npv - runner.npv
        npv_percent = relative_change(best.npv, runner.npv)
    return Margin(best.apr - runner.apr, relative_change(best.apr, runner.apr), npv, npv_percent)


def _separated(best: Contender, runner: Contender | None) -> bool | None:
    if runner is None or best.apr_interval is None or runner.apr_interval is None:
        return None
    low_best, high_best = best.apr_interval
    low_runner, high_runner = runner.apr_interval
    return low_best > high_runner or high_best < low_runner


def locate_variant(
    evaluation: Evaluation, plan_id: str, variant: dict[str, bool]
) -> tuple[PlanEvaluation, int]:
    """The evaluated plan holding a variant (as the ranking names it) and its row there.

    Raises
    ------
    SelectionError
        The evaluation does not hold that variant.
    """
    for plan in evaluation.plans:
        if plan.plan_id != plan_id:
            continue
        wanted = np.array([variant[f] for f in plan.factors], dtype=bool)
        rows = np.flatnonzero((plan.variants == wanted).all(axis=1))
        if len(rows):
            return plan, int(rows[0])
    raise SelectionError("variant", variant_label(plan_id, variant), "is not in the evaluation")


def _money(plan: PlanEvaluation, row: int, column: str) -> float | None:
    values = plan.economics.get(column)
    return None if values is None else float(values[row])


def _contender(
    evaluation: Evaluation, rank: int, plan_id: str, variant: dict[str, bool]
) -> tuple[Contender, tuple[str, set[str], set[str]]]:
    plan, row = locate_variant(evaluation, plan_id, variant)
    interval = plan.concurrent[row].apr_ci if plan.concurrent is not None else None
    chance = None
    if evaluation.input_chances is not None:
        interval, chance = evaluation.input_chances.variants[InputChances.key(plan_id, variant)]
    contender = Contender(
        rank,
        plan_id,
        variant,
        variant_label(plan_id, variant),
        float(plan.apr[row]),
        npv=_money(plan, row, "net_present_value"),
        payback_periods=_money(plan, row, "discounted_payback_periods"),
        cost_per_part=_money(plan, row, "cost_per_part"),
        investment=_money(plan, row, "investment"),
        cash_flow_per_second=_money(plan, row, "cash_flow_per_second"),
        apr_interval=interval,
        p_best=chance,
    )
    group, _ = plan.group_of(row)
    uses = set(plan.resolved.applied) | set(strategies_on(variant)) | set(plan.resolved.agent_ids)
    return contender, (plan_id, set(group.action_times), uses)


def _extra_payback(
    evaluation: Evaluation, best: Contender, runner: Contender | None
) -> tuple[float | None, float | None]:
    """I_best - I_runner, and its discounted payback from F_best - F_runner when it is > 0."""
    if runner is None or best.investment is None or runner.investment is None:
        return None, None
    inputs = next(p.economic_inputs for p in evaluation.plans if p.plan_id == best.task_plan)
    extra = best.investment - runner.investment
    if extra <= 0 or inputs is None:
        return extra, None
    assert best.cash_flow_per_second is not None and runner.cash_flow_per_second is not None
    flow = best.cash_flow_per_second - runner.cash_flow_per_second
    return extra, float(discounted_payback(flow, inputs, extra)[0])


def _decide_evaluation(
    evaluation: Evaluation, warnings: Sequence[Diagnostic], lever: Lever | None
) -> Verdict:
    ranked = ranking(evaluation)
    if not ranked:
        raise AnalysisError("an evaluation without variants has no verdict")
    picked = [_contender(evaluation, r.rank, r.task_plan, r.variant) for r in ranked[:2]]
    if lever is None:
        plan, row = locate_variant(evaluation, ranked[0].task_plan, ranked[0].variant)
        found = levers(evaluation, plan, row, rank_by=evaluation.rank_by)
        lever = found[0] if found else None
    best = picked[0][0]
    runner = picked[1][0] if len(picked) > 1 else None
    monte_carlo = best.apr_interval is not None or (
        runner is not None and runner.apr_interval is not None
    )
    chances = evaluation.input_chances
    certainty = "input-draws" if chances else ("monte-carlo" if monte_carlo else "exact")
    econ = evaluation.spec.model.economics
    extra, extra_payback = _extra_payback(evaluation, best, runner)
    # A sweep that kept each plan's best `top` ranked every variant it swept (its summaries).
    swept = sum(s.variants for s in evaluation.summaries.values()) or sum(
        len(p.variants) for p in evaluation.plans
    )
    return Verdict(
        source="nominal",
        semantics=evaluation.options.semantics,
        rank_by=evaluation.rank_by,
        ranked=swept,
        # The ranking keeps the `top` best over all plans: with top 1 the runner-up is cut.
        kept_top=evaluation.top if runner is None and swept > 1 else None,
        best=best,
        runner_up=runner,
        margin=_margin(best, runner),
        certainty=certainty,
        level=chances.level if chances else (0.95 if monte_carlo else None),
        # Joint draws: both APRs move with the same inputs, so whether the marginal
        # intervals overlap says little; P(best) is the measure.
        separated=None if chances else _separated(best, runner),
        currency=(econ.currency if econ else "") or "",
        extra_investment=extra,
        extra_payback_periods=extra_payback,
        warnings=_relevant(warnings, [scope for _, scope in picked], evaluation.options.semantics),
        top_lever=lever,
        ranged_inputs=len(ranged_inputs(evaluation.spec.model)),
    )


def experiment_chances(study: MeasuredStudy) -> dict[str, float]:
    """Each experiment's P(best): the share of joint bootstrap draws where its APR is largest.

    Empty when some experiment has no draws.
    """
    if not all(e.apr_draws is not None for e in study.experiments):
        return {}
    return probability_best({e.experiment: np.asarray(e.apr_draws) for e in study.experiments})


def agreement(nominal: Verdict | None, measured: Verdict | None) -> str | None:
    """Whether the measured experiments pick the model's best, in words (None without both).

    The two verdicts rank different things (the spec's variants on its
    nominal information, the experiments on theirs), so a reader meets two
    "best" answers; this says whether they agree, and when they do not,
    whether the measurements can tell (their APR intervals separate) or
    could flip with more episodes.

    Examples
    --------
    >>> def verdict(source, jig, experiment=None, separated=None):
    ...     label = "cell[JIG]" if jig else "cell[none]"
    ...     best = Contender(1, "cell", {"JIG": jig}, label, 0.06, experiment=experiment)
    ...     return Verdict(source, "thesis", "apr", 2, best, None, None, "exact", None,
    ...                    separated, "EUR", None, None, ())
    >>> print(agreement(verdict("nominal", True), verdict("measured", True, "E2")))
    the measured best is the model's best too, cell[JIG]
    >>> said = agreement(verdict("nominal", True), verdict("measured", False, "E1", False))
    >>> for part in said.split("; "):
    ...     print(part)
    the model ranks cell[JIG] first, the measurements E1 (cell[none])
    their intervals overlap, so the data do not contradict the model yet: more episodes would tell
    >>> "contradict the model;" in agreement(
    ...     verdict("nominal", True), verdict("measured", False, "E1", True))
    True
    """
    if nominal is None or measured is None:
        return None
    model, data = nominal.best, measured.best
    if (model.task_plan, model.variant) == (data.task_plan, data.variant):
        return f"the measured best is the model's best too, {model.label}"
    said = f"the model ranks {model.label} first, the measurements {data.experiment} ({data.label})"
    if measured.separated:
        return (
            f"{said}, and their intervals do not overlap: the data contradict the model; "
            "compare the spec's times and success rates with the measured ones"
        )
    return (
        f"{said}; their intervals overlap, so the data do not contradict the model yet: "
        "more episodes would tell"
    )


def _experiment_contender(e: ExperimentResult, rank: int, p_best: float | None) -> Contender:
    return Contender(
        rank,
        e.task_plan,
        e.variant,
        variant_label(e.task_plan, e.variant),
        e.apr,
        experiment=e.experiment,
        apr_interval=e.apr_ci,
        p_best=p_best,
    )


def _experiment_scope(spec: Spec | None, e: ExperimentResult) -> tuple[str, set[str], set[str]]:
    uses = set(strategies_on(e.variant))
    if spec is not None and e.task_plan in spec.model.task_plans:
        plan = spec.model.task_plans[e.task_plan]
        uses |= set(plan.apply) | ({plan.agent} if plan.agent else set(plan.agents or []))
    return e.task_plan, set(e.action_times), uses


def _decide_measured(
    study: MeasuredStudy, spec: Spec | None, warnings: Sequence[Diagnostic], lever: Lever | None
) -> Verdict:
    experiments = study.experiments
    if not experiments:
        raise AnalysisError("a study without experiments has no verdict")
    # Stable: ties keep the data's order, like the ranking of variants keeps spec order.
    order = sorted(range(len(experiments)), key=lambda i: -experiments[i].apr)
    chances = experiment_chances(study)
    picked = [
        _experiment_contender(experiments[i], rank, chances.get(experiments[i].experiment))
        for rank, i in enumerate(order[:2], start=1)
    ]
    best = picked[0]
    runner = picked[1] if len(picked) > 1 else None
    levels = {e.ci_level for e in experiments if e.ci_level is not None}
    return Verdict(
        source="measured",
        semantics=experiments[0].semantics,
        rank_by="apr",
        ranked=len(experiments),
        best=best,
        runner_up=runner,
        margin=_margin(best, runner),
        certainty="bootstrap" if best.apr_interval is not None else "exact",
        level=levels.pop() if len(levels) == 1 else None,
        separated=_separated(best, runner),
        currency="",
        extra_investment=None,
        extra_payback_periods=None,
        warnings=_relevant(
            warnings,
            [_experiment_scope(spec, experiments[i]) for i in order[:2]],
            experiments[0].semantics,
        )
        + tuple(d for i in order[:2] for d in experiments[i].findings),
        top_lever=lever,
    )


def decide(
    source: Evaluation | MeasuredStudy,
    spec: Spec | None = None,
    *,
    warnings: Sequence[Diagnostic] | None = None,
    top_lever: Lever | None = None,
) -> Verdict:
    """The verdict of an evaluation (the spec's variants) or of a measured study.

    Parameters
    ----------
    source
        An :class:`~collabassess.engine.evaluate.Evaluation` (ranked by its
        ``rank_by``; from a sweep, its listed variants) or a
        :class:`~collabassess.results.MeasuredStudy` (ranked by APR).
    spec
        The spec of a measured study (for which warnings affect its experiments);
        an evaluation carries its own.
    warnings
        The findings to pick from (default: the spec's; pass them without the
        ones ``--ignore`` drops).
    top_lever
        The first improvement lever, if the caller computed them; otherwise,
        for an evaluation, the best variant's first lever
        (:func:`collabassess.engine.sensitivity.levers`; none where the answer
        is a Monte Carlo estimate).

    Returns
    -------
    Verdict
        Best and runner-up, the margin, how sure, the payback, the lever, the warnings.

    Raises
    ------
    AnalysisError
        Nothing was evaluated (no variant, no experiment).

    Examples
    --------
    >>> from collabassess.engine.check import load_spec
    >>> from collabassess.engine.evaluate import evaluate_spec
    >>> from collabassess.resources import bundled_spec_path
    >>> verdict = decide(evaluate_spec(load_spec(bundled_spec_path())))
    >>> verdict.best.apr >= verdict.runner_up.apr, verdict.certainty
    (True, 'exact')
    """
    if isinstance(source, MeasuredStudy):
        given = warnings if warnings is not None else (spec.warnings if spec else ())
        return _decide_measured(source, spec, given, top_lever)
    given = warnings if warnings is not None else source.spec.warnings
    return _decide_evaluation(source, given, top_lever)
