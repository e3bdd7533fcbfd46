"""Plan the next round of robot trials from a measured study.

The measured study (one :class:`~collabassess.results.ExperimentResult` per
experiment, from ``evaluate --data``'s reader) becomes the evidence that
:func:`collabassess.engine.trials.plan_trials` extends with imagined episodes.
"""

from __future__ import annotations

from collabassess.engine.select import variant_model
from collabassess.engine.trials import ExperimentEvidence
from collabassess.exception import AnalysisError
from collabassess.results import MeasuredStudy
from collabassess.taskspec.spec import Spec

__all__ = ["study_evidence"]


def study_evidence(spec: Spec, study: MeasuredStudy) -> list[ExperimentEvidence]:
    r"""Each experiment's episodes with the variant its numbers go through.

    Parameters
    ----------
    spec : Spec
        The spec the experiments ran.
    study : MeasuredStudy
        The experiments as ``evaluate --data`` measured them (thesis semantics).

    Returns
    -------
    list of ExperimentEvidence
        Per experiment: its reduction, setup and troubleshooting actions, the
        per-episode tally and the nominal values of the unmeasured actions.

    Raises
    ------
    AnalysisError
        The study was read under the concurrent semantics (the plan uses the
        thesis closed form).

    Examples
    --------
    30 episodes per experiment: "good" passed its check every time, "bad"
    every other time.

    >>> from collabassess.api import load
    >>> from collabassess.data.experiments import measure_experiments
    >>> spec = load("tests/fixtures/trials/one-check.yaml")
    >>> study = measure_experiments(spec, "tests/fixtures/trials/runs.csv")
    >>> [(e.name, e.tally.episodes, int(e.tally.successes["C"].sum()))
    ...  for e in study_evidence(spec, study)]
    [('good', 30, 30), ('bad', 30, 15)]
    """
    concurrent = [e.experiment for e in study.experiments if e.semantics == "concurrent"]
    if concurrent:
        raise AnalysisError(
            "planning more trials uses the thesis semantics' closed form; "
            "drop semantics='concurrent'",
            parameter="semantics",
        )
    evidence = []
    for result in study.experiments:
        chosen = variant_model(spec, result.task_plan, result.variant)
        evidence.append(
            ExperimentEvidence(
                result.experiment,
                chosen.reduction,
                chosen.resolved.setup,
                chosen.resolved.troubleshooting,
                {a: spec.model.actions[a].detection for a in chosen.successes},
                result.episode_tally,
                chosen.times,
                chosen.successes,
            )
        )
    return evidence
