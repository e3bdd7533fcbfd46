"""How sure a nominal spec is: Monte Carlo over the inputs given as ranges.

A spec may give an input as ``{value, low, high[, distribution]}`` instead of
a number (see :class:`~collabassess.taskspec.models.InputRange`).  Every
command uses ``value``; this module draws all ranged inputs jointly and
independently ``N`` times (triangular(low, value, high) by default, uniform or
beta-PERT on request), evaluates every variant under the thesis semantics
with each draw's inputs, and summarises per variant the median and the
percentile interval [q((1 - L)/2), q((1 + L)/2)] of APR and NPV (and, with
a horizon T, of the parts per shift E[N(T)]: the mean count, so the interval
is the inputs' uncertainty about it, not the shift-to-shift spread), the
probability that the variant is the best (largest APR, or NPV with
``rank_by="npv"``) over the joint draws, and P(A better than B) for the two
most often best.

Draw ``k`` of every variant uses the same inputs, so the comparison between
variants is paired: a shared input that moves all variants alike does not
blur which one is better.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

from collabassess.draws import probability_best
from collabassess.engine.evaluate import (
    Evaluation,
    PlanEvaluation,
    ShapeCache,
    evaluate_plan,
    plan_levels,
    selected_plans,
)
from collabassess.engine.options import EvaluationOptions
from collabassess.engine.uncertainty import DEFAULT_CI_LEVEL, percentile_interval
from collabassess.exception import AnalysisError
from collabassess.levels import variant_label
from collabassess.markov.transient import Start, expected_products_batch
from collabassess.results import InputChances
from collabassess.taskspec.models import InputRange, SpecModel
from collabassess.taskspec.ranges import RangedInput, ranged_inputs
from collabassess.taskspec.spec import Spec

__all__ = [
    "Better",
    "InputUncertainty",
    "RangedInput",
    "VariantSpread",
    "draw_inputs",
    "input_uncertainty",
    "model_with",
    "ranged_inputs",
]


def _draw_one(r: InputRange, draws: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """``draws`` values of one input: triangular, uniform or beta-PERT on [low, high]."""
    width = r.high - r.low
    if width <= 0:
        return np.full(draws, r.value)
    if r.distribution == "uniform":
        return rng.uniform(r.low, r.high, size=draws)
    if r.distribution == "beta-pert":
        alpha = 1 + 4 * (r.value - r.low) / width
        beta = 1 + 4 * (r.high - r.value) / width
        return r.low + width * rng.beta(alpha, beta, size=draws)
    return rng.triangular(r.low, r.value, r.high, size=draws)


def draw_inputs(
    inputs: Sequence[RangedInput], draws: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Joint draws of the inputs, shape (draws, len(inputs)); inputs drawn independently.

    An input with low == high is that value in every draw.

    Examples
    --------
    >>> from collabassess.taskspec.models import InputRange
    >>> r = RangedInput(("actions", "a", "time"), InputRange(value=2, low=1, high=4))
    >>> x = draw_inputs([r], 1000, np.random.default_rng(1))
    >>> x.shape, bool((x >= 1).all() and (x <= 4).all())
    ((1000, 1), True)
    """
    _check_draws(draws)
    columns = [_draw_one(i.range, draws, rng) for i in inputs]
    return np.column_stack(columns) if columns else np.zeros((draws, 0))


#: Nested updates: a key holds either a new number or the updates below it.
_Updates = dict[str | int, "float | _Updates"]


def _check_draws(draws: int) -> None:
    """Refuse fewer than one joint draw (the CLI's ``--input-draws``)."""
    if draws < 1:
        raise AnalysisError(f"input_draws={draws} must be at least 1", parameter="input_draws")


def _replaced(node: Any, updates: _Updates) -> Any:
    """``node`` (a model, dict or list) with ``updates`` applied, each branch copied once."""
    new = {
        k: v if isinstance(v, float) else _replaced(_child(node, k), v) for k, v in updates.items()
    }
    if isinstance(node, BaseModel):
        return node.model_copy(update={str(k): v for k, v in new.items()})
    if isinstance(node, dict):
        return {**node, **new}
    copied = list(node)
    for index, value in new.items():
        copied[int(index)] = value
    return copied


def _child(node: Any, key: str | int) -> Any:
    return getattr(node, str(key)) if isinstance(node, BaseModel) else node[key]


def model_with(
    model: SpecModel, inputs: Sequence[RangedInput], values: Sequence[float]
) -> SpecModel:
    """``model`` with each ranged input set to its value in ``values`` (no re-validation).

    The values come from the validated ranges, so they satisfy the fields'
    bounds; copying skips pydantic's validation, which would dominate the run.
    """
    updates: _Updates = {}
    for item, value in zip(inputs, values, strict=True):
        branch = updates
        for key in item.path[:-1]:
            nested = branch.setdefault(key, {})
            assert isinstance(nested, dict)
            branch = nested
        branch[item.path[-1]] = float(value)
    replaced: SpecModel = _replaced(model, updates)
    return replaced


@dataclass(frozen=True)
class VariantSpread:
    """One variant's APR and NPV over the input draws."""

    plan_id: str
    variant: dict[str, bool]
    apr_nominal: float
    apr_median: float
    apr_interval: tuple[float, float]
    npv_median: float | None
    npv_interval: tuple[float, float] | None
    probability_best: float
    #: With a horizon: E[N(T)] at the values, and its median and interval over the draws.
    parts_nominal: float | None = None
    parts_median: float | None = None
    parts_interval: tuple[float, float] | None = None

    @property
    def label(self) -> str:
        """``plan`` or ``plan [SA=on,SB=off]``."""
        return variant_label(self.plan_id, self.variant)


@dataclass(frozen=True)
class Better:
    """Variant A against B over the joint draws: P(A better) and the paired difference A - B."""

    a: str
    b: str
    probability: float
    difference_median: float
    difference_interval: tuple[float, float]


@dataclass(frozen=True)
class InputUncertainty:
    """The result of :func:`input_uncertainty`."""

    inputs: list[RangedInput]
    draws: int
    level: float
    seed: int | None
    #: What "best" means: ``apr`` or ``npv``.
    best_by: str
    variants: list[VariantSpread]
    #: The two variants most often best, A first: P(A better than B), A - B.
    better: Better | None
    #: Per variant label, its draws of the ``best_by`` figure (draw k: one joint draw).
    samples: dict[str, NDArray[np.float64]]
    #: The nominal evaluation (every input at its value), as without ranges.
    evaluation: Evaluation
    #: The horizon T (s) of the parts per shift E[N(T)] (None: not asked for), and its start.
    horizon: float | None = None
    start: Start = "cold"


def _figures(plans: list[PlanEvaluation]) -> dict[tuple[str, int], tuple[float, float | None]]:
    """Per (plan, variant row): APR and NPV (None without economics)."""
    out: dict[tuple[str, int], tuple[float, float | None]] = {}
    for plan in plans:
        npv = plan.economics.get("net_present_value")
        for row in range(len(plan.apr)):
            out[plan.plan_id, row] = (
                float(plan.apr[row]),
                None if npv is None else float(npv[row]),
            )
    return out


#: A horizon T (s) and where it starts.
Horizon = tuple[float, Start]


def _parts(plans: list[PlanEvaluation], horizon: Horizon) -> list[float]:
    """E[N(T)] of every variant, in the order of :func:`_figures` (T and start: ``horizon``)."""
    out: list[float] = []
    for plan in plans:
        parts = np.empty(len(plan.apr))
        for group in plan.groups:
            parts[group.rows] = expected_products_batch(
                group.tau, group.r, group.setup_time, group.troubleshooting_time, *horizon
            )
        out += parts.tolist()
    return out


def _draw_figures(
    spec: Spec,
    values: NDArray[np.float64],
    inputs: list[RangedInput],
    evaluate: Callable[[Spec], list[PlanEvaluation]],
    horizon: Horizon | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """APR, NPV and E[N(T)] (draws, variants) of every variant, one evaluation per draw."""
    apr: list[list[float]] = []
    npv: list[list[float]] = []
    parts: list[list[float]] = []
    for row in values:
        drawn = Spec(model_with(spec.model, inputs, row), spec.source, spec.warnings)
        plans = evaluate(drawn)
        figures = _figures(plans)
        apr.append([a for a, _ in figures.values()])
        npv.append([n if n is not None else np.nan for _, n in figures.values()])
        if horizon is not None:
            parts.append(_parts(plans, horizon))
    npv_array = np.array(npv, float)
    return (
        np.array(apr, float),
        None if np.isnan(npv_array).all() else npv_array,
        np.array(parts, float) if horizon is not None else None,
    )


def _evaluator(
    spec: Spec,
    task_plans: list[str] | None,
    variant_filter: Mapping[str, bool] | None,
    options: EvaluationOptions,
    unnamed_off: bool,
) -> Callable[[Spec], list[PlanEvaluation]]:
    """Evaluate the selected plans of a spec with ``spec``'s structure (built once).

    The draws change numbers only, never the plans' structure, so every draw
    shares one cache of built and reduced structures.
    """
    names = selected_plans(spec, task_plans, variant_filter)
    levels = {n: plan_levels(spec, n, variant_filter, unnamed_off) or None for n in names}
    shapes: ShapeCache = {}

    def evaluate(drawn: Spec) -> list[PlanEvaluation]:
        return [evaluate_plan(drawn, n, levels[n], options, shapes=shapes) for n in names]

    return evaluate


def input_uncertainty(
    spec: Spec,
    draws: int,
    *,
    rng: np.random.Generator,
    level: float = DEFAULT_CI_LEVEL,
    task_plans: list[str] | None = None,
    variant_filter: Mapping[str, bool] | None = None,
    options: EvaluationOptions | None = None,
    rank_by: str = "apr",
    seed: int | None = None,
    unnamed_off: bool = False,
    horizon: float | None = None,
    start: Start = "cold",
) -> InputUncertainty:
    """APR and NPV intervals and P(best) of every variant over ``draws`` joint input draws.

    Parameters
    ----------
    spec
        A checked spec; its ranged inputs (:func:`ranged_inputs`) are drawn.
    draws
        How many joint draws (>= 1).
    rng
        The seeded generator the draws come from.
    level
        The level L of the percentile intervals, in (0, 1).
    task_plans, variant_filter, options, unnamed_off
        As for :func:`~collabassess.engine.evaluate.evaluate_spec`; only the
        thesis semantics is supported.
    rank_by
        The nominal evaluation's ranking; with ``npv``, P(best) and P(A better
        than B) compare NPVs, otherwise APRs.
    seed
        Recorded in the result (the draws come from ``rng``).
    horizon, start
        With a horizon T (s): also the parts per shift E[N(T)] of every variant,
        per draw, from a ``cold`` start (setup first; the block matrix exponential
        of :func:`~collabassess.markov.transient.expected_products_batch`) or a
        ``steady`` one (T APR exactly), with their median and interval.

    Returns
    -------
    InputUncertainty
        Per variant the nominal APR, the median and interval of APR and NPV and
        P(best); P(A better than B) for the two most often best; and the
        nominal evaluation (the same as without ranges).

    Examples
    --------
    >>> from collabassess.api import from_dict
    >>> spec = from_dict({"version": 1, "task": {"name": "t"},
    ...     "agents": {"R": {"type": "robot"}},
    ...     "actions": {"s": {"kind": "setup", "time": 1.0},
    ...                 "f": {"kind": "troubleshooting", "time": 2.0},
    ...                 "a": {"time": 3.0, "detection": True,
    ...                       "success": {"value": 0.9, "low": 0.8, "high": 0.95}},
    ...                 "b": {"time": 1.0}},
    ...     "task_plans": {"p": {"agent": "R", "sequence": ["a", "b"], "setup": "s",
    ...                          "troubleshooting": "f"}}})
    >>> u = input_uncertainty(spec, 200, rng=np.random.default_rng(1))
    >>> v = u.variants[0]
    >>> bool(v.apr_interval[0] < v.apr_nominal < v.apr_interval[1])
    True

    Raises
    ------
    AnalysisError
        Concurrent semantics or Monte Carlo asked for, a bad level, or a spec
        without ranged inputs.
    """
    options = options or EvaluationOptions()
    inputs = _checked_inputs(spec, options, level, rank_by, draws)
    best_by = "npv" if rank_by == "npv" else "apr"
    evaluate = _evaluator(spec, task_plans, variant_filter, options, unnamed_off)
    nominal_plans = evaluate(spec)
    nominal = _figures(nominal_plans)
    shift: Horizon | None = None if horizon is None else (horizon, start)
    apr, npv, parts = _draw_figures(spec, draw_inputs(inputs, draws, rng), inputs, evaluate, shift)
    nominal_parts = None if shift is None else _parts(nominal_plans, shift)
    keys = list(nominal)
    plans = {p.plan_id: p for p in nominal_plans}
    variants = [plans[p].variant_dict(row) for p, row in keys]
    labels = [variant_label(p, v) for (p, _), v in zip(keys, variants, strict=True)]
    compared = npv if best_by == "npv" and npv is not None else apr
    samples = {label: compared[:, j] for j, label in enumerate(labels)}
    p_best = probability_best(samples)
    spreads = [
        VariantSpread(
            plan_id=key[0],
            variant=variants[j],
            apr_nominal=nominal[key][0],
            apr_median=float(np.median(apr[:, j])),
            apr_interval=percentile_interval(apr[:, j], level),
            npv_median=None if npv is None else float(np.median(npv[:, j])),
            npv_interval=None if npv is None else percentile_interval(npv[:, j], level),
            probability_best=p_best[labels[j]],
            parts_nominal=None if nominal_parts is None else nominal_parts[j],
            parts_median=None if parts is None else float(np.median(parts[:, j])),
            parts_interval=None if parts is None else percentile_interval(parts[:, j], level),
        )
        for j, key in enumerate(keys)
    ]
    return InputUncertainty(
        inputs,
        draws,
        level,
        seed,
        best_by,
        spreads,
        _better(samples, p_best, level),
        samples,
        Evaluation(
            spec,
            nominal_plans,
            options,
            rank_by=rank_by,
            input_chances=InputChances(
                draws,
                len(inputs),
                level,
                best_by,
                {
                    InputChances.key(s.plan_id, s.variant): (s.apr_interval, s.probability_best)
                    for s in spreads
                },
            ),
        ),
        horizon,
        start,
    )


def _checked_inputs(
    spec: Spec, options: EvaluationOptions, level: float, rank_by: str, draws: int
) -> list[RangedInput]:
    """The spec's ranged inputs, after refusing what the draws cannot do (before the work)."""
    _check_draws(draws)
    if options.semantics == "concurrent" or options.monte_carlo:
        raise AnalysisError(
            "input_draws evaluates under the thesis semantics only: drop "
            "semantics='concurrent' and monte_carlo (each draw would need its own chain)",
            parameter="input_draws",
        )
    inputs = ranged_inputs(spec.model)
    if not inputs:
        raise AnalysisError(
            "input_draws needs inputs given as ranges, e.g. "
            "success: {value: 0.95, low: 0.93, high: 0.97}; this spec gives none",
            parameter="input_draws",
        )
    percentile_interval(np.zeros(1), level)  # refuses a level outside (0, 1)
    if rank_by == "npv" and spec.model.economics is None:
        raise AnalysisError("rank_by='npv' needs economics in the spec", parameter="rank_by")
    return inputs


def _better(
    samples: Mapping[str, NDArray[np.float64]], p_best: Mapping[str, float], level: float
) -> Better | None:
    """P(A > B) (ties count half) and A - B draw by draw, for the two most often best."""
    if len(samples) < 2:
        return None
    first, second = sorted(p_best, key=lambda n: -p_best[n])[:2]
    a, b = samples[first], samples[second]
    return Better(
        first,
        second,
        float(np.mean((a > b) + 0.5 * (a == b))),
        float(np.median(a - b)),
        percentile_interval(a - b, level),
    )
