"""The whole assessment of a study (thesis Figure 3.12): evaluation and cross-analysis.

:func:`assess_study` computes everything (it reads the inputs and nothing else);
:mod:`collabassess.report.study` renders and writes it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from collabassess.analysis.anova import factorial_anova
from collabassess.analysis.compare import compare_groups, percent_change
from collabassess.analysis.design import code_design
from collabassess.analysis.linear_anova import analyse_design, balanced_two_level
from collabassess.analysis.significance import check_alpha
from collabassess.analysis.ttest import two_sample
from collabassess.analysis.whatif import whatif
from collabassess.analysis.whatif_concurrent import whatif_concurrent
from collabassess.data.experiments import measure_experiments
from collabassess.data.table import CsvText
from collabassess.engine.decision import DecisionRequest, experiment_decision, variant_decision
from collabassess.engine.evaluate import Evaluation, evaluate_spec
from collabassess.engine.materialise import dominance, ranking
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.ranking import check_rank_by
from collabassess.engine.select import SelectedVariant, select_variant, variant_model
from collabassess.engine.sensitivity import VariantSensitivity, best_sensitivities
from collabassess.engine.sweep import plan_sweep
from collabassess.engine.verdict import Verdict, decide, experiment_chances, locate_variant
from collabassess.exception import AnalysisError, LimitError
from collabassess.results import (
    AnovaResult,
    Comparison,
    Dominance,
    ExperimentResult,
    MeasuredStudy,
    RankedVariant,
    TTestResult,
    VariantDecision,
    WhatIf,
)
from collabassess.taskspec.spec import Spec

__all__ = [
    "LOSS_VARIANTS",
    "STUDY_VARIANT_LIMIT",
    "StudyAssessment",
    "TTestRequest",
    "WhatIfRequest",
    "assess_study",
    "experiment_id",
]


@dataclass(frozen=True)
class TTestRequest:
    """Compare sub-plan ``subplan``'s episode times between experiments ``a`` and ``b``.

    A test the user asked for (``--ttest``) is ``required``: too few times in a
    sample is an error that names it.  A study's own test (a case study's)
    is skipped with a note instead.

    Attributes
    ----------
    subplan : str
        The sub-plan whose episode times are compared, e.g. ``"SP1"``.
    a, b : str
        The two experiments.
    required : bool, default True
        Whether too few times is an error (else a note).

    Examples
    --------
    >>> TTestRequest.parse("SP1:e1:e2")
    TTestRequest(subplan='SP1', a='e1', b='e2', required=True)
    """

    subplan: str
    a: str
    b: str
    required: bool = True

    @classmethod
    def parse(cls, text: str) -> TTestRequest:
        """Read ``SUBPLAN:EXPERIMENT_A:EXPERIMENT_B``."""
        parts = text.split(":")
        if len(parts) != 3 or not all(parts):
            raise AnalysisError(
                f"ttests={text!r}: write SUBPLAN:EXPERIMENT_A:EXPERIMENT_B", parameter="ttests"
            )
        return cls(parts[0], parts[1], parts[2])


@dataclass(frozen=True)
class WhatIfRequest:
    """What-if on sub-plan ``subplan`` of an experiment (measured) or a task plan (nominal).

    Attributes
    ----------
    source : str
        An experiment or a task plan.
    subplan : str
        The sub-plan, ``"SPj"``.
    success : float or None
        Its new success rate (None: unchanged).

    Examples
    --------
    >>> WhatIfRequest.parse("R2:sp2:1.0")
    WhatIfRequest(source='R2', subplan='SP2', success=1.0)
    """

    source: str
    subplan: str
    success: float | None = None

    @classmethod
    def parse(cls, text: str) -> WhatIfRequest:
        """Read ``SOURCE:SPj[:SUCCESS]``."""
        parts = text.split(":")
        if len(parts) not in (2, 3) or not parts[1].upper().startswith("SP"):
            raise AnalysisError(
                f"whatifs={text!r}: write SOURCE:SPj[:SUCCESS]", parameter="whatifs"
            )
        try:
            success = float(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise AnalysisError(
                f"whatifs={text!r}: the success {parts[2]!r} is not a number", parameter="whatifs"
            ) from None
        return cls(parts[0], parts[1].upper(), success)


@dataclass
class StudyAssessment:
    """Everything known about a study: nominal evaluation, and with data its cross-analysis.

    Attributes
    ----------
    spec : Spec
        The study's spec.
    evaluation : Evaluation
        Every plan and variant, evaluated.
    ranking : list of RankedVariant
        Every variant, best first.
    dominance : Dominance
        The best variant of each configuration.
    baselines : dict of str to SelectedVariant
        Per task plan, the variant with every factor off (the plan as written),
        which the report draws.
    measured : MeasuredStudy or None
        The experiments, with data.
    options : EvaluationOptions
        The semantics of every chain.
    anova, anova_skipped, ttests, whatifs, strategy_effects, configuration, notes
        The cross-analysis (with data) and the what-ifs asked for.
    levers : list of VariantSensitivity
        The improvement levers of each configuration's best variant.
    verdict, measured_verdict : Verdict or None
        The decision over the spec's variants, and over the experiments.
    probability_best : dict of str to float
        Each experiment's P(best) from its bootstrap draws.
    losses : list of VariantDecision
        Where the time goes in the first :data:`LOSS_VARIANTS` variants of the
        ranking (thesis semantics only).
    measured_losses : list of VariantDecision
        The same figures for each measured experiment, from its measured
        information (thesis semantics only; no agent shares).

    Examples
    --------
    >>> from collabassess.api import load
    >>> study = assess_study(load("specs/rrc-internal.yaml"))
    >>> study.measured is None, [r.task_plan for r in study.ranking]
    (True, ['R2'])
    """

    spec: Spec
    evaluation: Evaluation
    ranking: list[RankedVariant]
    dominance: Dominance
    baselines: dict[str, SelectedVariant]
    measured: MeasuredStudy | None = None
    options: EvaluationOptions = field(default_factory=EvaluationOptions)
    anova: dict[str, AnovaResult] = field(default_factory=dict)
    anova_skipped: dict[str, str] = field(default_factory=dict)
    ttests: dict[str, TTestResult] = field(default_factory=dict)
    whatifs: dict[str, WhatIf] = field(default_factory=dict)
    strategy_effects: dict[str, dict[str, float]] = field(default_factory=dict)
    configuration: Comparison | None = None
    notes: list[str] = field(default_factory=list)
    #: The improvement levers of each configuration's best variant.
    levers: list[VariantSensitivity] = field(default_factory=list)
    verdict: Verdict | None = None
    measured_verdict: Verdict | None = None
    probability_best: dict[str, float] = field(default_factory=dict)
    losses: list[VariantDecision] = field(default_factory=list)
    measured_losses: list[VariantDecision] = field(default_factory=list)


def _factor_columns(
    spec: Spec, measured: MeasuredStudy, factors: Sequence[str] | None
) -> list[str]:
    if factors:
        return list(factors)
    seen: list[str] = []
    for e in measured.experiments:
        seen += [f for f in e.variant if f not in seen]
    return seen


#: A study evaluates every variant in memory; larger sweeps belong to ``evaluate``.
STUDY_VARIANT_LIMIT = 10_000
#: The report breaks down where the time goes for this many variants, best first.
LOSS_VARIANTS = 10


def _decision(study: StudyAssessment, horizon: DecisionRequest | None = None) -> None:
    """The verdicts, the experiments' P(best), the best variants' losses (and horizon)."""
    study.verdict = decide(study.evaluation)
    measured = study.measured
    if measured is not None and measured.experiments:
        study.measured_verdict = decide(measured, study.spec)
        study.probability_best = experiment_chances(measured)
    if study.options.semantics != "thesis":
        return  # the shares are the thesis chain's
    request = dataclasses.replace(horizon or DecisionRequest(), shares=True)
    for ranked in study.ranking[:LOSS_VARIANTS]:
        plan, row = locate_variant(study.evaluation, ranked.task_plan, ranked.variant)
        study.losses.append(variant_decision(study.spec.model, plan, row, request))
    if measured is not None:
        study.measured_losses = [experiment_decision(e, request) for e in measured.experiments]


def assess_study(
    spec: Spec,
    data: str | Path | CsvText | None = None,
    *,
    factors: Sequence[str] | None = None,
    by: str = "task_plan",
    ttests: Sequence[TTestRequest] = (),
    whatifs: Sequence[WhatIfRequest] = (),
    alpha: float = 0.05,
    progress: Callable[[int, int, str], None] | None = None,
    options: EvaluationOptions | None = None,
    rank_by: str = "apr",
    horizon: DecisionRequest | None = None,
) -> StudyAssessment:
    """Evaluate every plan and variant; with data, add the cross-analysis of step 5.

    Parameters
    ----------
    spec : Spec
        A checked spec (at most :data:`STUDY_VARIANT_LIMIT` variants).
    data : str, Path, CsvText or None
        The experiment CSV (None: the nominal evaluation only).
    factors : sequence of str or None
        The ANOVA's factors (None: every factor the experiments name).
    by : str, default "task_plan"
        One ANOVA per value of this column.
    ttests : sequence of TTestRequest
        Sub-plan time t-tests between experiments.
    whatifs : sequence of WhatIfRequest
        What-ifs on experiments or task plans.
    alpha : float, default 0.05
        Significance level of the tests.
    progress : callable (done, total, what) or None
        Told as the experiments are measured.
    options : EvaluationOptions or None
        The semantics of every chain (nominal, measured, what-if).
    rank_by : str, default "apr"
        What the ranking orders by (see :mod:`collabassess.engine.ranking`).
    horizon : DecisionRequest or None
        Its horizon, start and target: the parts in that horizon of the best
        variants, beside where their time goes (thesis semantics).

    Returns
    -------
    StudyAssessment
        The evaluation, ranking, verdicts and, with data, the cross-analysis.

    Raises
    ------
    LimitError
        More variants than :data:`STUDY_VARIANT_LIMIT`.
    DataError, AnalysisError
        A located finding about the data, or an analysis that cannot be made.

    Examples
    --------
    The study's best variant is the evaluation's (the thesis Figure 3.4 robot,
    APR 0.103651 1/s; see :func:`collabassess.api.variant_results`):

    >>> from collabassess.api import load
    >>> study = assess_study(load("specs/rrc-internal.yaml"))
    >>> round(study.ranking[0].apr, 6), round(study.dominance.best["R2"].apr, 6)
    (0.103651, 0.103651)
    """
    check_alpha(alpha)  # before any work, and with no data or test to use it too
    options = options or EvaluationOptions()
    variants = sum(p.selection.count for p in plan_sweep(spec))
    if variants > STUDY_VARIANT_LIMIT:
        raise LimitError(
            f"a study holds every variant (evaluation.csv, the ranking, the plots) and this "
            f"spec has {variants:,}, more than {STUDY_VARIANT_LIMIT:,}; sweep it with "
            "`evaluate` (--top N, or -f parquet / -f csv for every variant)"
        )
    check_rank_by(spec, rank_by)
    evaluation = evaluate_spec(spec, options=options)
    evaluation.rank_by = rank_by
    study = StudyAssessment(
        spec,
        evaluation,
        ranking(evaluation),
        dominance(evaluation),
        {plan: select_variant(spec, plan) for plan in spec.model.task_plans},
        options=options,
    )
    study.levers = best_sensitivities(
        evaluation, {plan: best.variant for plan, best in study.dominance.best.items()}
    )
    if data is not None:
        study.measured = measure_experiments(spec, data, progress, options)
        _data_analyses(study, factors, by, ttests, alpha)
    for request in whatifs:
        study.whatifs[f"{request.source}:{request.subplan}"] = _whatif(study, request)
    if study.measured is None:
        rows = [{"task_plan": r.task_plan} for r in study.ranking]
        values = [r.apr for r in study.ranking]
    else:
        rows = [
            {"task_plan": e.task_plan, "experiment": e.experiment}
            for e in study.measured.experiments
        ]
        values = [e.apr for e in study.measured.experiments]
    if len({row["task_plan"] for row in rows}) > 1:
        study.configuration = compare_groups(rows, values, "task_plan", "apr")
    _decision(study, horizon)
    return study


def experiment_id(names: Sequence[str], given: str) -> str:
    """The experiment ``given`` names: itself, or ``#given`` (``#`` starts a shell comment).

    Parameters
    ----------
    names : sequence of str
        The experiments of the data.
    given : str
        The name as the user typed it.

    Returns
    -------
    str
        The experiment's name in the data.

    Raises
    ------
    AnalysisError
        No experiment has that name.

    Examples
    --------
    >>> experiment_id(["#12", "e2"], "12"), experiment_id(["#12", "e2"], "e2")
    ('#12', 'e2')
    """
    for candidate in (given, f"#{given}"):
        if candidate in names:
            return candidate
    shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
    raise AnalysisError(f"no experiment {given!r} in the data; experiments: {shown}")


def _data_analyses(
    study: StudyAssessment,
    factors: Sequence[str] | None,
    by: str,
    ttests: Sequence[TTestRequest],
    alpha: float,
) -> None:
    measured = study.measured
    assert measured is not None
    names = _factor_columns(study.spec, measured, factors)
    groups: dict[str, list[ExperimentResult]] = {}
    for e in measured.experiments:
        key = e.metadata.get(by, e.task_plan) if by != "task_plan" else e.task_plan
        groups.setdefault(key, []).append(e)
    for key, members in groups.items():
        _group_analysis(study, key, members, names, alpha)
    by_episode: dict[tuple[str, str], list[float]] = {}
    for t in measured.subplan_times:
        by_episode.setdefault((t.experiment, t.subplan), []).append(t.time)
    _ttests(study, [e.experiment for e in measured.experiments], by_episode, ttests, alpha)


def _ttests(
    study: StudyAssessment,
    names: list[str],
    by_episode: dict[tuple[str, str], list[float]],
    ttests: Sequence[TTestRequest],
    alpha: float,
) -> None:
    """Each requested t-test of sub-plan times; a study's own ones skipped when too few."""
    for request in ttests:
        a, b = (experiment_id(names, x) for x in (request.a, request.b))
        samples = [np.array(by_episode.get((name, request.subplan), [])) for name in (a, b)]
        few = [(name, len(x)) for name, x in zip((a, b), samples, strict=True) if len(x) < 2]
        if few:
            name, count = few[0]
            said = (
                f"experiment {name!r} has {count} episode(s) with a complete "
                f"{request.subplan}; a t-test needs 2 or more in each"
            )
            if request.required:
                raise AnalysisError(
                    f"ttests='{request.subplan}:{request.a}:{request.b}': {said}",
                    parameter="ttests",
                )
            study.notes.append(
                f"the t-test of {request.subplan} between {a} and {b} was skipped: {said} "
                "(simulate more episodes)"
            )
            continue
        study.ttests[f"{request.subplan}:{a}:{b}"] = two_sample(
            samples[0], samples[1], alpha=alpha, label_a=a, label_b=b
        )


def _group_anova(
    y: NDArray[np.float64], levels: NDArray[np.bool_], factors: list[str], alpha: float
) -> AnovaResult:
    """The ANOVA of one group, as the anova command analyses it.

    Contrasts for a balanced, complete 2^k design, least squares for any other
    (unequal replicates, a missing cell).
    """
    words = {f: ["on" if v else "off" for v in levels[:, j]] for j, f in enumerate(factors)}
    design = code_design(words, factors, {f: ("off", "on") for f in factors})
    if balanced_two_level(design):  # as before: the contrasts without the design's notes
        return factorial_anova(y, levels, factors, response="apr", alpha=alpha)
    result = analyse_design(y, design, response="apr", alpha=alpha)
    # The strategies are on/off by construction: no reading of the factors to report.
    kept = [n for n in result.notes if not n.startswith("factors read as")]
    return dataclasses.replace(result, notes=kept)


def _group_analysis(
    study: StudyAssessment,
    key: str,
    members: list[ExperimentResult],
    names: list[str],
    alpha: float,
) -> None:
    """ANOVA on APR and each strategy's on-vs-off change of mean APR, in one group."""
    usable = [f for f in names if all(f in e.variant for e in members)]
    if not usable:
        study.anova_skipped[key] = "no factor varies in this group"
        return
    y = np.array([e.apr for e in members])
    levels = np.array([[e.variant[f] for f in usable] for e in members], dtype=bool)
    try:
        study.anova[key] = _group_anova(y, levels, usable, alpha)
    except AnalysisError as exc:
        study.anova_skipped[key] = str(exc)
    effects = {}
    for j, f in enumerate(usable):
        on, off = y[levels[:, j]], y[~levels[:, j]]
        if len(on) and len(off):
            effects[f] = percent_change(float(on.mean()), float(off.mean()))  # NaN if off is 0
    study.strategy_effects[key] = effects


def _measured_variant(study: StudyAssessment, e: ExperimentResult) -> SelectedVariant:
    """An experiment's measured information as a selected variant of its task plan."""
    chosen = variant_model(study.spec, e.task_plan, e.variant)
    return SelectedVariant(
        study.spec,
        e.task_plan,
        dict(e.variant),
        chosen.reduction,
        np.array([s.time for s in e.subplans]),
        np.array([s.success for s in e.subplans]),
        e.setup_time,
        e.troubleshooting_time,
        dict(e.action_times),
        dict(e.action_success),
        chosen.resolved.setup,
        chosen.resolved.troubleshooting,
    )


def _whatif(study: StudyAssessment, request: WhatIfRequest) -> WhatIf:
    j = int(request.subplan[2:]) - 1
    chosen: SelectedVariant | None = None
    if study.measured is not None and request.source not in study.spec.model.task_plans:
        names = [e.experiment for e in study.measured.experiments]
        wanted = experiment_id(names, request.source)
        chosen = _measured_variant(
            study, next(e for e in study.measured.experiments if e.experiment == wanted)
        )
    if chosen is None:
        if request.source not in study.spec.model.task_plans:
            raise AnalysisError(
                f"whatifs='{request.source}:{request.subplan}' names {request.source!r}: "
                "neither an experiment of the data nor a task plan",
                parameter="whatifs",
            )
        chosen = study.baselines[request.source]
    if study.options.semantics == "concurrent":
        return whatif_concurrent(chosen, j, request.success, options=study.options)
    return whatif(
        chosen.tau,
        chosen.r,
        chosen.setup_time,
        chosen.troubleshooting_time,
        j,
        request.success,
        task_plan=chosen.task_plan,
        variant=chosen.variant,
    )
