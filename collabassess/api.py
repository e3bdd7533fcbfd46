"""The Python API: load, check and evaluate specs without the command line.

Every function here is re-exported by :mod:`collabassess`; the library never
prints or exits and raises :class:`~collabassess.exception.CollabassessError`
subclasses (located :class:`~collabassess.diagnostics.Diagnostic` findings for
a user's file).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from collabassess.analysis.money import action_whatif, strategy_whatif
from collabassess.analysis.trials import study_evidence
from collabassess.analysis.whatif import whatif
from collabassess.analysis.whatif_concurrent import whatif_concurrent
from collabassess.engine.check import (
    ValidationOutcome,
    load_spec,
    load_spec_data,
    spec_files,
    validate_files,
)
from collabassess.engine.evaluate import Evaluation, evaluate_spec
from collabassess.engine.inputs import InputUncertainty, input_uncertainty
from collabassess.engine.materialise import evaluation_results
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.select import SelectedVariant, select_variant
from collabassess.engine.sensitivity import VariantSensitivity, evaluation_sensitivities
from collabassess.engine.trials import TrialGoal, TrialPlan, plan_trials
from collabassess.engine.uncertainty import DEFAULT_CI_LEVEL
from collabassess.export.variant import export_selected
from collabassess.report.documents import evaluation_document
from collabassess.results import StrategyWhatIf, VariantResult, VariantWhatIf, WhatIf
from collabassess.taskspec.models import SpecModel, spec_mapping
from collabassess.taskspec.spec import Spec

__all__ = [
    "EvaluationOptions",
    "ValidationOutcome",
    "evaluate",
    "evaluation_document",
    "export_variant",
    "from_dict",
    "from_model",
    "input_draws",
    "load",
    "plan_more_trials",
    "select",
    "sensitivities",
    "spec_files",
    "sweep",
    "validate_files",
    "variant_results",
    "whatif_action",
    "whatif_for_spec",
    "whatif_strategy",
]


def load(path: str | Path) -> Spec:
    """Load and fully check a spec file.

    Parameters
    ----------
    path : str or Path
        The spec's YAML file.

    Returns
    -------
    Spec
        The checked spec: its typed model and where each value was written.

    Raises
    ------
    SpecUnusable
        The file cannot be read as a YAML mapping.
    SpecInvalid
        The spec has findings (each located by file, line and column).

    Examples
    --------
    >>> spec = load("specs/rrc-internal.yaml")
    >>> list(spec.model.task_plans), spec.model.actions["A3"].success
    (['R2'], 0.97)
    """
    return load_spec(path)


def from_dict(data: Mapping[str, Any], name: str = "<python>") -> Spec:
    """Build and fully check a spec from plain Python data (the YAML's structure).

    Parameters
    ----------
    data : mapping
        The spec as YAML would load it.
    name : str, default "<python>"
        The name findings are located in (where a file name would be).

    Returns
    -------
    Spec
        The checked spec.

    Raises
    ------
    SpecInvalid
        The data has findings, located by key path.

    Examples
    --------
    Sub-plans {pick} (2 s, r = 0.9) and {place} (1 s); an attempt lasts
    E = 2 + 0.9 * 1 + 0.1 * (5 + 1) = 3.5 s, so APR = 0.9 / 3.5 = 0.257143 1/s:

    >>> spec = from_dict({
    ...     "version": 1, "task": {"name": "demo"},
    ...     "agents": {"R": {"type": "robot", "manipulators": ["arm"]}},
    ...     "actions": {"setup": {"kind": "setup", "time": 1.0},
    ...                 "fix": {"kind": "troubleshooting", "time": 5.0},
    ...                 "pick": {"time": 2.0, "success": 0.9, "detection": True},
    ...                 "place": {"time": 1.0}},
    ...     "task_plans": {"P": {"agent": "R", "sequence": ["pick", "place"]}}})
    >>> round(variant_results(evaluate(spec))[0].apr, 6)
    0.257143
    """
    return load_spec_data(dict(data), name)


def from_model(model: SpecModel, name: str = "<python>") -> Spec:
    """Build and check a spec from the typed models (:mod:`collabassess.taskspec.models`).

    Parameters
    ----------
    model : SpecModel
        The spec as pydantic models.
    name : str, default "<python>"
        The name findings are located in.

    Returns
    -------
    Spec
        The checked spec, as :func:`from_dict` builds it from the model's data.

    Examples
    --------
    One sub-plan of 2 s that always succeeds: APR = 1 / 2 1/s.

    >>> from collabassess.taskspec.models import Action, Agent, SpecModel, Task, TaskPlan
    >>> model = SpecModel(
    ...     version=1, task=Task(name="one"),
    ...     agents={"R": Agent(type="robot", manipulators=["arm"])},
    ...     actions={"setup": Action(kind="setup", time=1.0),
    ...              "fix": Action(kind="troubleshooting", time=5.0),
    ...              "move": Action(time=2.0)},
    ...     task_plans={"P": TaskPlan(agent="R", sequence=["move"])})
    >>> variant_results(evaluate(from_model(model)))[0].apr
    0.5
    """
    return from_dict(spec_mapping(model), name)


def _spec(spec: Spec | str | Path) -> Spec:
    return spec if isinstance(spec, Spec) else load_spec(spec)


def evaluate(
    spec: Spec | str | Path,
    task_plans: list[str] | None = None,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
) -> Evaluation:
    r"""Evaluate a spec (or the spec at a path): every task plan and 2^k strategy variant.

    Each variant's plan is reduced to equivalent sub-plans (tau_j, r_j) and
    its chain solved; under the thesis semantics
    :math:`APR = R / E`, :math:`E = \sum_j P_j \tau_j + (1 - P_m)(t_R + t_0)`
    (docs/model.md).

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    task_plans : list of str or None
        The task plans to evaluate (None: all).
    variant : mapping of str to bool or None
        Keep only the variants that match it (e.g. ``{"SA": True}``).
    options : EvaluationOptions or None
        Semantics, cv override, state limit and Monte Carlo
        (:class:`~collabassess.engine.options.EvaluationOptions`).

    Returns
    -------
    Evaluation
        Per plan, the variants' APRs (1/s), chains and economics.

    Examples
    --------
    The pin-in-hole plan RD-T1 with SA and SB on (SC on, then off); the
    closed form on the selected variant's sub-plans agrees:

    >>> from collabassess.markov.chain import apr_closed_form
    >>> evaluation = evaluate("specs/pih.yaml", ["RD-T1"], {"SA": True, "SB": True})
    >>> [round(float(a), 4) for a in evaluation.plans[0].apr]
    [0.0313, 0.0417]
    >>> c = select("specs/pih.yaml", "RD-T1", "SA=on,SB=on,SC=on")
    >>> round(float(apr_closed_form(c.tau, c.r, c.setup_time, c.troubleshooting_time)), 4)
    0.0313
    """
    return evaluate_spec(_spec(spec), task_plans, variant, options)


def input_draws(
    spec: Spec | str | Path,
    draws: int = 1000,
    *,
    seed: int = 2026,
    level: float = DEFAULT_CI_LEVEL,
    task_plans: list[str] | None = None,
    variant: Mapping[str, bool] | None = None,
    rank_by: str = "apr",
) -> InputUncertainty:
    """How sure a spec's ranking is, given its inputs' ranges (``evaluate --input-draws``).

    Draws every input given as ``{value, low, high}`` ``draws`` times (seeded by
    ``seed``) and evaluates each variant under the thesis semantics per draw:
    per variant the median and ``level`` percentile interval of APR and NPV,
    P(best) (by NPV with ``rank_by="npv"``, else APR) and P(A better than B)
    for the two most often best.  See
    :func:`collabassess.engine.inputs.input_uncertainty`.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    draws : int, default 1000
        How many input draws.
    seed : int, default 2026
        Seed of the numpy Generator the draws come from.
    level : float
        The percentile interval's coverage (default 0.95).
    task_plans : list of str or None
        The task plans to evaluate (None: all).
    variant : mapping of str to bool or None
        Keep only the variants that match it.
    rank_by : {"apr", "npv"}, default "apr"
        What "best" means.

    Returns
    -------
    InputUncertainty
        Per variant the medians, intervals and P(best); ``better`` compares the
        two most often best.

    Examples
    --------
    >>> u = input_draws("specs/kitting-ranges.yaml", 100, seed=1)
    >>> [v.label for v in u.variants]
    ['kitting[CAM2]', 'kitting[none]']
    >>> u.better.a, u.better.b
    ('kitting[CAM2]', 'kitting[none]')
    """
    return input_uncertainty(
        _spec(spec),
        draws,
        rng=np.random.default_rng(seed),
        level=level,
        task_plans=task_plans,
        variant_filter=variant,
        rank_by=rank_by,
        seed=seed,
    )


def sweep(
    spec: Spec | str | Path,
    task_plans: list[str] | None = None,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    top: int = 20,
    scheduler: str | None = None,
) -> Evaluation:
    """Sweep any number of variants in bounded memory; keep each plan's ``top`` best.

    The result's plans hold their ``top`` best variants (in variant order);
    ``summaries`` gives, per plan, the variants seen, the best, the worst and
    the APR quartiles.  ``scheduler`` (a Dask address) spreads the chunks over
    a cluster with identical results.  To write every variant, see
    :func:`collabassess.report.streamed.stream_sweep`.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    task_plans : list of str or None
        The task plans to sweep (None: all).
    variant : mapping of str to bool or None
        Keep only the variants that match it.
    options : EvaluationOptions or None
        As :func:`evaluate` takes them.
    top : int, default 20
        How many best variants each plan keeps.
    scheduler : str or None
        A Dask scheduler address (None: this process).

    Returns
    -------
    Evaluation
        The kept variants per plan, and ``summaries`` of all of them.

    Examples
    --------
    The two best of RD-T1's eight variants are those :func:`evaluate` ranks
    highest:

    >>> result = sweep("specs/pih.yaml", ["RD-T1"], top=2)
    >>> [round(float(a), 4) for a in result.plans[0].apr]
    [0.0417, 0.0422]
    >>> every = sorted(float(a) for a in evaluate("specs/pih.yaml", ["RD-T1"]).plans[0].apr)
    >>> [round(a, 4) for a in every[-2:]], round(every[0], 4)
    ([0.0417, 0.0422], 0.0298)
    >>> result.summaries["RD-T1"].variants, round(result.summaries["RD-T1"].worst.apr, 4)
    (8, 0.0298)
    """
    from collabassess.engine.sweep import sweep_spec
    from collabassess.parallel import connect_runner

    runner = connect_runner(scheduler)
    try:
        return sweep_spec(_spec(spec), task_plans, variant, options, top=top, runner=runner)
    finally:
        runner.close()


def sensitivities(
    spec: Spec | str | Path | Evaluation,
    task_plans: list[str] | None = None,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    *,
    rank_by: str | None = None,
) -> list[VariantSensitivity]:
    r"""What to improve: every evaluated variant's exact sensitivities, as ranked levers.

    ``spec`` is a spec (or its path), evaluated with ``task_plans``,
    ``variant`` and ``options`` as :func:`evaluate` does, or an evaluation
    already made.  The derivatives are exact (forward mode through
    :math:`APR = R / E`, e.g. :math:`\partial APR / \partial \tau_j = -R P_j / E^2`);
    an elasticity is :math:`x \, \partial APR / \partial x / APR`.

    Parameters
    ----------
    spec : Spec, str, Path or Evaluation
        A spec, its path, or an evaluation already made.
    task_plans, variant, options
        As :func:`evaluate` takes them (ignored for an evaluation).
    rank_by : str or None
        "apr" ranks by the APR gain, "npv" (or any money key) by the NPV gain.

    Returns
    -------
    list of VariantSensitivity
        Each evaluated variant's levers, best first
        (:class:`~collabassess.engine.sensitivity.Lever`: ``action``,
        ``parameter`` "time" or "success", ``value``, ``d_apr``, ``elasticity``,
        ``gain``, ``d_npv``, ``npv_gain``).

    Examples
    --------
    >>> found = sensitivities("specs/kitting.yaml", variant={"CAM2": True})
    >>> top = found[0].levers[0]
    >>> top.action, top.parameter, round(top.elasticity, 4)
    ('Inspect', 'time', -0.276)
    """
    evaluation = (
        spec
        if isinstance(spec, Evaluation)
        else evaluate_spec(_spec(spec), task_plans, variant, options)
    )
    return list(evaluation_sensitivities(evaluation, rank_by=rank_by))


def variant_results(evaluation: Evaluation) -> list[VariantResult]:
    """Every variant of every plan as a typed result (chain, pi, APR, economics).

    Parameters
    ----------
    evaluation : Evaluation
        What :func:`evaluate` returned.

    Returns
    -------
    list of VariantResult
        Plan by plan, variant by variant.

    Examples
    --------
    The thesis Figure 3.4 robot: SP1 lasts 1 + 0.8 + max(2 + 1.5, 3) = 5.3 s
    (r = 0.97 * 0.95 = 0.9215), SP2 max(1.1 + 1.3, 0.7 + 1.4) + 0.9 = 3.3 s, so
    APR = 0.9215 / (5.3 + 0.9215 * 3.3 + 0.0785 * 7) = 0.103651 1/s, which the
    explicit stationary solve repeats as pi_2 r_2 / tau_2:

    >>> first = variant_results(evaluate("specs/rrc-internal.yaml"))[0]
    >>> first.states, round(first.apr, 6)
    (['S0', 'S1', 'S2', 'S3'], 0.103651)
    >>> round(first.stationary[2] / first.subplans[1].time, 6)
    0.103651
    """
    return list(evaluation_results(evaluation))


def select(
    spec: Spec | str | Path,
    task_plan: str | None = None,
    variant: str | Mapping[str, bool] | None = None,
) -> SelectedVariant:
    """One variant of one task plan, with its chain parameters; factors not named are off.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    task_plan : str or None
        The task plan (None when the spec has only one).
    variant : str, mapping of str to bool, or None
        The variant, e.g. ``"SA=on,SB=off"`` or ``{"SA": True}``.

    Returns
    -------
    SelectedVariant
        The variant, its equivalent sub-plans (``tau``, ``r``), setup and
        troubleshooting times.

    Raises
    ------
    SelectionError
        An unknown task plan or factor, or a variant text that cannot be read.

    Examples
    --------
    >>> from collabassess.markov.chain import apr_closed_form, stationary_explicit
    >>> chosen = select("specs/pih.yaml", "RS-T1", "SB=on")
    >>> chosen.variant, len(chosen.tau)
    ({'SB': True, 'SC': False}, 5)
    >>> round(float(apr_closed_form(chosen.tau, chosen.r, chosen.setup_time,
    ...                             chosen.troubleshooting_time)), 6)
    0.030713
    """
    return select_variant(_spec(spec), task_plan, variant)


def whatif_for_spec(
    spec: Spec | str | Path,
    task_plan: str,
    subplan_index: int,
    *,
    variant: str | Mapping[str, bool] | None = None,
    success: float | None = None,
    max_delta: float | None = None,
    options: EvaluationOptions | None = None,
) -> WhatIf:
    r"""The new-strategy estimate on one variant of a task plan (unnamed factors are off).

    ``subplan_index`` counts from 0 (SP1 is 0).  Under the thesis semantics
    this is :func:`collabassess.analysis.whatif.whatif`: the break-even
    :math:`\Delta t^* = (R_{new} / APR_{base} - E_{0,new}) / P_j`.  Under the
    concurrent semantics (``options``) the extra time goes to the action that
    closes the sub-plan.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    task_plan : str
        The task plan.
    subplan_index : int
        The sub-plan that changes, from 0.
    variant : str, mapping of str to bool, or None
        The variant (factors not named are off).
    success : float or None
        The sub-plan's new success rate (None: unchanged).
    max_delta : float or None
        The end of the curve's dt axis.
    options : EvaluationOptions or None
        The semantics (thesis unless it says concurrent).

    Returns
    -------
    WhatIf
        Base APR, the APR at dt = 0, the break-even dt and the curve.

    Examples
    --------
    SP3 of RD-T1 (6.79 s, r = 0.9) made perfect can take 2.854 s longer before
    the APR falls back to the base; the closed form at that time agrees:

    >>> from collabassess.markov.chain import apr_closed_form
    >>> w = whatif_for_spec("specs/pih.yaml", "RD-T1", 2, success=1.0)
    >>> round(w.breakeven_delta_t, 3)
    2.854
    >>> round(float(apr_closed_form([3.1, 10.25, 6.79 + w.breakeven_delta_t, 1.8],
    ...                             [0.995, 1, 1, 1], 0.5, 5.0)), 8) == round(w.apr_base, 8)
    True
    """
    chosen = select_variant(_spec(spec), task_plan, variant)
    if options is not None and options.semantics == "concurrent":
        return whatif_concurrent(chosen, subplan_index, success, max_delta, options)
    return whatif(
        chosen.tau,
        chosen.r,
        chosen.setup_time,
        chosen.troubleshooting_time,
        subplan_index,
        success,
        max_delta,
        task_plan=chosen.task_plan,
        variant=chosen.variant,
    )


def whatif_strategy(
    spec: Spec | str | Path,
    task_plan: str,
    strategy: str,
    *,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    action: str | None = None,
    time: float | None = None,
    success: float | None = None,
) -> StrategyWhatIf:
    """A strategy off and on in one variant (other factors as ``variant`` says, else off).

    Gives APR and NPV both ways and the exact break-evens: the largest
    investment and the largest running cost per second at which NPV with the
    strategy is still at least NPV without it.  NPV is linear in the
    investment, so the investment break-even is the strategy's investment plus
    the NPV it gains.  With ``action`` (and a new ``time`` or ``success``) both
    sides use the spec with that action changed.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec with economics, or the path of one.
    task_plan : str
        The task plan.
    strategy : str
        The strategy (factor) switched off and on.
    variant : mapping of str to bool or None
        The other factors (not named: off).
    options : EvaluationOptions or None
        As :func:`evaluate` takes them.
    action : str or None
        An action changed on both sides.
    time, success : float or None
        The action's new base time (s) or success rate.

    Returns
    -------
    StrategyWhatIf
        ``off`` and ``on`` figures and the break-even investment and running
        cost.

    Examples
    --------
    >>> w = whatif_strategy("specs/kitting.yaml", "kitting", "CAM2")
    >>> w.on.npv > w.off.npv, round(w.breakeven_investment - w.investment, 2) == round(
    ...     w.on.npv - w.off.npv, 2)
    (True, True)
    """
    return strategy_whatif(
        _spec(spec),
        task_plan,
        strategy,
        variant,
        options,
        action=action,
        time=time,
        success=success,
    )


def whatif_action(
    spec: Spec | str | Path,
    task_plan: str,
    action: str,
    *,
    variant: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    time: float | None = None,
    success: float | None = None,
) -> VariantWhatIf:
    """One variant before and after one action's base ``time`` or ``success`` changes.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    task_plan : str
        The task plan.
    action : str
        The action that changes.
    variant : mapping of str to bool or None
        The variant (factors not named: off).
    options : EvaluationOptions or None
        As :func:`evaluate` takes them.
    time, success : float or None
        The action's new base time (s) or success rate.

    Returns
    -------
    VariantWhatIf
        The variant's figures ``before`` and ``after``.

    Examples
    --------
    The after-APR is the APR of the spec evaluated with the new time:

    >>> w = whatif_action("specs/kitting.yaml", "kitting", "Inspect", time=3.0)
    >>> round(w.before.apr, 6), round(w.after.apr, 6)
    (0.063447, 0.067815)
    """
    return action_whatif(
        _spec(spec), task_plan, action, variant, options, time=time, success=success
    )


def export_variant(
    spec: Spec | str | Path,
    target: str,
    *,
    task_plan: str | None = None,
    variant: str | Mapping[str, bool] | None = None,
    graph: str = "plan",
    options: EvaluationOptions | None = None,
) -> str:
    """PRISM model, or DOT / Mermaid of the plan graph or of the CTMC, of one variant.

    Parameters
    ----------
    spec : Spec, str or Path
        A checked spec, or the path of one.
    target : {"prism", "dot", "mermaid"}
        The output language.
    task_plan : str or None
        The task plan (None when the spec has only one).
    variant : str, mapping of str to bool, or None
        The variant (factors not named: off).
    graph : {"plan", "chain"}, default "plan"
        For DOT / Mermaid: the task-plan graph or the CTMC.
    options : EvaluationOptions or None
        The semantics of the exported chain.

    Returns
    -------
    str
        The model or graph text.

    Examples
    --------
    >>> text = export_variant("specs/non-collaboration.yaml", "prism", task_plan="P1")
    >>> text.splitlines()[4]
    'ctmc'
    """
    return export_selected(select_variant(_spec(spec), task_plan, variant), target, graph, options)


def plan_more_trials(
    spec: Spec | str | Path,
    data: str | Path,
    goal: TrialGoal | None = None,
    **options: Any,
) -> TrialPlan:
    r"""How many more episodes per experiment until the study's winner is clear.

    Reads the experiment CSV ``data`` as ``evaluate --data`` does and runs
    :func:`collabassess.engine.trials.plan_trials` on its experiments.

    Parameters
    ----------
    spec : Spec, str or Path
        The spec the experiments ran.
    data : str or Path
        The experiment CSV (experiment, replicate, action, time, success).
    goal : TrialGoal or None
        What "clear" means (None: plan_trials's default).
    **options
        plan_trials's keywords (``assurance``, ``simulations``, ``draws``,
        ``max_extra``, ``contender_share``, ``seed``).

    Returns
    -------
    TrialPlan
        The extra episodes needed (0: none), the assurance of each size tried
        and the contenders.

    Raises
    ------
    DataError
        A located finding about the CSV.
    AnalysisError
        Fewer than two experiments, or an option out of range.

    Examples
    --------
    An experiment whose check passed 30 times in 30 against one that passed
    every other time (``tests/fixtures/trials``): the first is best in every
    imagined future already.

    >>> plan = plan_more_trials("tests/fixtures/trials/one-check.yaml",
    ...                         "tests/fixtures/trials/runs.csv", simulations=40)
    >>> plan.extra, plan.contenders
    (0, ['good'])
    """
    from collabassess.data.experiments import measure_experiments

    loaded = _spec(spec)
    study = measure_experiments(loaded, data)
    return plan_trials(study_evidence(loaded, study), goal, **options)
