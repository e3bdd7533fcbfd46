"""The whole assessment of a study (thesis Figure 3.12) in one folder.

``assess_study`` computes everything (no I/O besides reading the inputs);
``write_study`` writes report.md, JSON/CSV results and PNG plots into a folder.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from collabassess.analysis.anova import AnovaResult, factorial_anova
from collabassess.analysis.compare import Comparison, compare_groups
from collabassess.analysis.ttest import AnalysisError, TTestResult, two_sample
from collabassess.analysis.whatif import WhatIf, whatif
from collabassess.data.experiments import MeasuredStudy, measure_experiments
from collabassess.engine import Evaluation, evaluate_spec
from collabassess.results import dominance, evaluation_to_dict, ranking
from collabassess.spec.load import Spec


@dataclass(frozen=True)
class TTestRequest:
    """Compare sub-plan ``subplan``'s episode times between experiments ``a`` and ``b``."""

    subplan: str
    a: str
    b: str

    @classmethod
    def parse(cls, text: str) -> TTestRequest:
        parts = text.split(":")
        if len(parts) != 3 or not all(parts):
            raise AnalysisError(f"--ttest takes SUBPLAN:EXPERIMENT_A:EXPERIMENT_B, got {text!r}")
        return cls(*parts)


@dataclass(frozen=True)
class WhatIfRequest:
    """What-if on sub-plan ``subplan`` of an experiment (measured) or a task plan (nominal)."""

    source: str
    subplan: str
    success: float | None = None

    @classmethod
    def parse(cls, text: str) -> WhatIfRequest:
        parts = text.split(":")
        if len(parts) not in (2, 3) or not parts[1].upper().startswith("SP"):
            raise AnalysisError(f"--whatif takes SOURCE:SPj[:SUCCESS], got {text!r}")
        try:
            success = float(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise AnalysisError(f"--whatif success must be a number, got {parts[2]!r}") from None
        return cls(parts[0], parts[1].upper(), success)


@dataclass
class StudyAssessment:
    spec: Spec
    evaluation: Evaluation
    measured: MeasuredStudy | None = None
    anova: dict[str, AnovaResult] = field(default_factory=dict)
    anova_skipped: dict[str, str] = field(default_factory=dict)
    ttests: dict[str, TTestResult] = field(default_factory=dict)
    whatifs: dict[str, WhatIf] = field(default_factory=dict)
    strategy_effects: dict[str, dict[str, float]] = field(default_factory=dict)
    configuration: Comparison | None = None
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"evaluation": evaluation_to_dict(self.evaluation)}
        if self.measured is not None:
            out["experiments"] = [e.to_dict() for e in self.measured.experiments]
        out["anova"] = {k: v.to_dict() for k, v in self.anova.items()}
        out["anova_skipped"] = self.anova_skipped
        out["ttests"] = {k: v.to_dict() for k, v in self.ttests.items()}
        out["whatif"] = {k: v.to_dict() for k, v in self.whatifs.items()}
        out["strategy_effects"] = self.strategy_effects
        out["configuration"] = self.configuration.to_dict() if self.configuration else None
        out["notes"] = self.notes
        return out


def _factor_columns(spec: Spec, measured: MeasuredStudy, factors: Sequence[str] | None
                    ) -> list[str]:
    if factors:
        return list(factors)
    seen: list[str] = []
    for e in measured.experiments:
        seen += [f for f in e.variant if f not in seen]
    return seen


def assess_study(spec: Spec, data: str | Path | None = None, *,
                 factors: Sequence[str] | None = None, by: str = "task_plan",
                 ttests: Sequence[TTestRequest] = (), whatifs: Sequence[WhatIfRequest] = (),
                 alpha: float = 0.05,
                 progress: Callable[[int, int, str], None] | None = None) -> StudyAssessment:
    """Evaluate every plan and variant; with data, add the cross-analysis of step 5."""
    study = StudyAssessment(spec, evaluate_spec(spec))
    if data is not None:
        study.measured = measure_experiments(spec, data, progress)
        _data_analyses(study, factors, by, ttests, alpha)
    for request in whatifs:
        study.whatifs[f"{request.source}:{request.subplan}"] = _whatif(study, request)
    if study.measured is None:
        rows = [{"task_plan": r.task_plan} for r in ranking(study.evaluation)]
        values = [r.apr for r in ranking(study.evaluation)]
    else:
        rows = [{"task_plan": e.task_plan, "experiment": e.experiment}
                for e in study.measured.experiments]
        values = [e.apr for e in study.measured.experiments]
    if len({row["task_plan"] for row in rows}) > 1:
        study.configuration = compare_groups(rows, values, "task_plan", "apr")
    return study


def _data_analyses(study: StudyAssessment, factors: Sequence[str] | None, by: str,
                   ttests: Sequence[TTestRequest], alpha: float) -> None:
    import numpy as np

    measured = study.measured
    assert measured is not None
    names = _factor_columns(study.spec, measured, factors)
    groups: dict[str, list[Any]] = {}
    for e in measured.experiments:
        key = e.metadata.get(by, e.task_plan) if by != "task_plan" else e.task_plan
        groups.setdefault(key, []).append(e)
    for key, members in groups.items():
        usable = [f for f in names if all(f in e.variant for e in members)]
        if not usable:
            study.anova_skipped[key] = "no factor varies in this group"
            continue
        y = np.array([e.apr for e in members])
        levels = np.array([[e.variant[f] for f in usable] for e in members], dtype=bool)
        try:
            study.anova[key] = factorial_anova(y, levels, usable, response="apr", alpha=alpha)
        except AnalysisError as exc:
            study.anova_skipped[key] = str(exc)
        effects = {}
        for j, f in enumerate(usable):
            on, off = y[levels[:, j]], y[~levels[:, j]]
            if len(on) and len(off):
                effects[f] = float(100 * (on.mean() - off.mean()) / off.mean())
        study.strategy_effects[key] = effects
    by_episode: dict[tuple[str, str], list[float]] = {}
    for t in measured.subplan_times:
        by_episode.setdefault((t.experiment, t.subplan), []).append(t.time)
    for request in ttests:
        a = by_episode.get((request.a, request.subplan))
        b = by_episode.get((request.b, request.subplan))
        if not a or not b:
            raise AnalysisError(f"--ttest {request.subplan}:{request.a}:{request.b}: no "
                                "episode times for that sub-plan in one of the experiments")
        study.ttests[f"{request.subplan}:{request.a}:{request.b}"] = two_sample(
            np.array(a), np.array(b), alpha=alpha, label_a=request.a, label_b=request.b)


def _whatif(study: StudyAssessment, request: WhatIfRequest) -> WhatIf:
    import numpy as np

    j = int(request.subplan[2:]) - 1
    if study.measured is not None:
        for e in study.measured.experiments:
            if e.experiment == request.source:
                tau = np.array([s.time for s in e.subplans])
                r = np.array([s.success for s in e.subplans])
                return whatif(tau, r, e.setup_time, e.troubleshooting_time, j,
                              request.success, task_plan=e.task_plan, variant=e.variant)
    from collabassess.api import whatif_for_spec

    if request.source not in study.spec.model.task_plans:
        raise AnalysisError(f"--whatif names {request.source!r}: neither an experiment of the "
                            "data nor a task plan")
    return whatif_for_spec(study.spec, request.source, j, success=request.success)


# --- writing -------------------------------------------------------------------------


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}g}"


def study_markdown(study: StudyAssessment, plots: Sequence[str] = (), preamble: str = "") -> str:
    from collabassess.api import export_variant
    from collabassess.report.analysis import anova_markdown

    model = study.spec.model
    lines = [preamble.rstrip(), ""] if preamble else []
    lines += [f"{'##' if preamble else '#'} Assessment of {model.task.name}", ""]
    for label, text in (("Goal", model.task.goal), ("Initial state", model.task.initial_state),
                        ("Final state", model.task.final_state)):
        if text:
            lines.append(f"- {label}: {text}")
    lines += ["", f"Spec: `{study.spec.file}`", ""]
    lines += ["## Task plans", ""]
    for plan in study.evaluation.plans:
        group = plan.groups[0]
        systems = ", ".join(f"{a} ({s})" for a, s in group.systems.items())
        lines += [f"### {plan.plan_id}", "",
                  f"Pattern `{group.pattern}`; systems {systems}; "
                  f"{group.subplan_count} equivalent sub-plans, "
                  f"{group.subplan_count + 2} CTMC states; factors "
                  f"{', '.join(plan.factors) or 'none'}.", "", "```mermaid",
                  export_variant(study.spec, "mermaid", task_plan=plan.plan_id).rstrip(), "```",
                  "", "```mermaid",
                  export_variant(study.spec, "mermaid", task_plan=plan.plan_id,
                                 graph="chain").rstrip(), "```", ""]
    lines += ["## Ranking of all variants (nominal information)", "",
              "| rank | task plan | strategies on | APR (1/s) | APR (1/h) |",
              "|---:|---|---|---:|---:|"]
    for r in ranking(study.evaluation):
        on = ", ".join(f for f, v in r.variant.items() if v) or "-"
        lines.append(f"| {r.rank} | {r.task_plan} | {on} | {r.apr:.5g} | {r.apr * 3600:.4g} |")
    dom = dominance(study.evaluation)
    lines += ["", f"Leading configuration: **{dom['leader']}**; its best APR over each "
                  "configuration's best: " + ", ".join(
                      f"{k} {_fmt(v)}" for k, v in dom["ratio_to_best"].items()) + ".", ""]
    if study.measured is not None:
        lines += ["## Measured experiments", "",
                  "| experiment | task plan | strategies on | episodes | Σt (s) | Πr (%) | "
                  "APR (1/s) | observed throughput (1/s) |",
                  "|---|---|---|---:|---:|---:|---:|---:|"]
        for e in study.measured.experiments:
            on = ", ".join(f for f, v in e.variant.items() if v) or "-"
            lines.append(f"| {e.experiment} | {e.task_plan} | {on} | {e.episodes} | "
                         f"{e.total_time:.2f} | {100 * e.success:.1f} | {e.apr:.4f} | "
                         f"{e.throughput:.4f} |")
        lines.append("")
    if study.ttests:
        lines += ["## Data validation (t-tests on sub-plan times)", "",
                  "| comparison | mean a (s) | mean b (s) | t | df | p | verdict |",
                  "|---|---:|---:|---:|---:|---:|---|"]
        for key, t in study.ttests.items():
            lines.append(f"| {key} | {t.mean_a:.4g} ± {t.sd_a:.3g} | {t.mean_b:.4g} ± "
                         f"{t.sd_b:.3g} | {t.t:.4g} | {t.df:g} | {t.p:.3g} | {t.verdict} |")
        lines.append("")
    if study.anova or study.anova_skipped:
        lines += ["## Influence of strategies (ANOVA on APR)", ""]
        for key, result in study.anova.items():
            lines += [f"### {key}", "", anova_markdown(result)]
        for key, why in study.anova_skipped.items():
            lines += [f"### {key}", "", f"No ANOVA: {why}.", ""]
    if study.strategy_effects:
        lines += ["## Strategy on vs off (mean APR, % change)", ""]
        for key, effects in study.strategy_effects.items():
            lines.append(f"- {key}: " + ", ".join(f"{f} {v:+.2f} %" for f, v in effects.items()))
        lines.append("")
    if study.configuration is not None:
        c = study.configuration
        lines += ["## Configurations", "", "| task plan | n | mean APR | vs "
                  f"{c.reference} (%) | best APR | best / {c.reference}'s best |",
                  "|---|---:|---:|---:|---:|---:|"]
        for g in c.groups:
            lines.append(f"| {g.group} | {g.n} | {g.mean:.5g} | "
                         f"{c.percent_difference[g.group]:+.2f} | {g.best:.5g} | "
                         f"{_fmt(c.best_ratio[g.group])} |")
        lines.append("")
    if study.whatifs:
        lines += ["## Estimation of a new strategy", ""]
        for key, w in study.whatifs.items():
            lines.append(f"- {key}: base APR {w.apr_base:.5g} 1/s; with success "
                         f"{w.success_new:.3g} the strategy pays off while it adds less than "
                         f"**{_fmt(w.breakeven_delta_t)} s** to {w.subplan}.")
        lines.append("")
    if plots:
        lines += ["## Plots", ""] + [f"![{p}](plots/{p})" for p in plots] + [""]
    lines += [f"Note: {n}" for n in study.notes]
    return "\n".join(lines).rstrip() + "\n"


def write_study(study: StudyAssessment, out: Path, *, force: bool = False,
                plots: bool = True, extra_files: dict[str, str] | None = None,
                preamble: str = "") -> list[Path]:
    """Write the folder; refuse a non-empty existing folder unless ``force``."""
    from collabassess.fileio import prepare_folder, write_atomic
    from collabassess.report.analysis import clean_json
    from collabassess.report.evaluation import render_csv
    from collabassess.report.measured import measured_csv, subplan_times_csv

    prepare_folder(out, force=force)
    written = []
    plot_names = _write_plots(study, out / "plots") if plots else []
    files = {"evaluation.csv": render_csv(study.evaluation),
             "results.json": clean_json(study.to_dict())}
    if study.measured is not None:
        files["results.csv"] = measured_csv(study.measured)
        files["subplan_times.csv"] = subplan_times_csv(study.measured)
    files.update(extra_files or {})
    files["report.md"] = study_markdown(study, plot_names, preamble)
    for name, text in files.items():
        path = out / name
        write_atomic(path, text, force=True)
        written.append(path)
    return written + [out / "plots" / p for p in plot_names]


def _write_plots(study: StudyAssessment, folder: Path) -> list[str]:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        study.notes.append("matplotlib is not installed: no plots")
        return []
    from collabassess.report.plots import anova_plots, apr_bar_plot, whatif_plot

    names = []
    ranked = ranking(study.evaluation)
    labels = [r.task_plan + ("[" + ",".join(f for f, v in r.variant.items() if v) + "]"
                             if r.variant else "") for r in ranked]
    names.append(apr_bar_plot(labels, [r.apr for r in ranked], folder / "apr_by_variant.png",
                              "APR of every variant (nominal)").name)
    if study.measured is not None:
        exps = study.measured.experiments
        names.append(apr_bar_plot([e.experiment for e in exps], [e.apr for e in exps],
                                  folder / "apr_by_experiment.png",
                                  "APR of every experiment (measured)").name)
    for key, result in study.anova.items():
        names += [p.name for p in anova_plots(result, folder, prefix=f"{key}_")]
    for key, w in study.whatifs.items():
        safe = key.replace(":", "_")
        names.append(whatif_plot(w, folder / f"whatif_{safe}.png").name)
    return names
