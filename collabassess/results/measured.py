"""Figures measured from experiments and recordings, and the inputs' chances."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from collabassess.diagnostics import Diagnostic

__all__ = [
    "ActionCv",
    "EpisodeSubPlanTime",
    "ExperimentResult",
    "InputChances",
    "MeasuredStudy",
    "MeasuredSubPlan",
]


@dataclass(frozen=True)
class MeasuredSubPlan:
    """An equivalent sub-plan with its measured time (s) and success rate."""

    id: str
    actions: list[str]
    time: float
    success: float


@dataclass(frozen=True)
class ActionCv:
    """The coefficient of variation an experiment's concurrent chain used for one action.

    ``source`` is "measured" (sample sd / mean of its ``observations`` times in
    the experiment), "spec" (fewer than 2 observations, or a mean of 0: the
    spec's cv) or "override" (``--cv``).
    """

    cv: float
    source: str
    observations: int


@dataclass(frozen=True)
class ExperimentResult:
    """The measured information and APR of one experiment.

    ``throughput`` is good products per second of observed (wall-clock)
    time: the Monte Carlo estimate of the APR.
    """

    experiment: str
    metadata: dict[str, str]
    task_plan: str
    variant: dict[str, bool]
    episodes: int
    subplans: list[MeasuredSubPlan]
    setup_time: float
    troubleshooting_time: float
    action_times: dict[str, float]
    action_success: dict[str, float]
    attempts: dict[str, int]
    apr: float
    states: list[str]
    state_meanings: list[str]
    stationary: list[float]
    unmeasured: list[str]
    good_products: int
    observed_time: float
    success: float
    total_time: float
    apr_per_hour: float
    throughput: float
    episode_good: list[int] = field(default_factory=list, repr=False)
    episode_time: list[float] = field(default_factory=list, repr=False)
    #: Percentile interval of the bootstrap APR draws at ``ci_level`` (1/s).
    apr_ci: tuple[float, float] | None = None
    ci_level: float | None = None
    #: The bootstrap draws themselves (joint with other experiments' draw k only by index).
    apr_draws: Any = field(default=None, repr=False, compare=False)
    #: Per action and episode, what the episodes observed (an engine ``EpisodeTally``;
    #: typed loosely because results sit below the engine): what ``trials`` extends.
    episode_tally: Any = field(default=None, repr=False, compare=False)
    semantics: str = "thesis"
    #: Under the concurrent semantics, the cv each action's time had (empty under the thesis).
    action_cv: dict[str, ActionCv] = field(default_factory=dict)
    #: Located warnings about the experiment's rows that did not stop the reading
    #: (an episode cut off in the middle of the experiment).
    findings: tuple[Diagnostic, ...] = ()


@dataclass(frozen=True)
class EpisodeSubPlanTime:
    """The wall-clock time (s) of one completed sub-plan in one episode."""

    experiment: str
    replicate: str
    subplan: str
    time: float


@dataclass(frozen=True)
class MeasuredStudy:
    """Every experiment of a CSV with its measured information and APR."""

    file: str
    metadata_columns: list[str]
    experiments: list[ExperimentResult]
    subplan_times: list[EpisodeSubPlanTime]


@dataclass(frozen=True)
class InputChances:
    """How sure a nominal evaluation is over ``draws`` joint draws of its ranged inputs.

    ``variants`` maps a variant (:meth:`key`) to its APR interval (1/s, at ``level``)
    and its P(best) by ``best_by`` over the draws; ``inputs`` counts the ranged inputs.
    """

    draws: int
    inputs: int
    level: float
    best_by: str
    variants: dict[tuple[str, tuple[tuple[str, bool], ...]], tuple[tuple[float, float], float]]

    @staticmethod
    def key(plan_id: str, variant: dict[str, bool]) -> tuple[str, tuple[tuple[str, bool], ...]]:
        """A variant's key: its task plan and its strategies' levels, sorted by name."""
        return plan_id, tuple(sorted(variant.items()))
