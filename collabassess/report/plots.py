"""Plots with matplotlib (imported only here, with the non-interactive Agg backend).

Each plot is written in the format its path's suffix names: ``.png`` for the
report folder, ``.svg`` for the HTML page (text kept as text, so the page
stays small and searchable, and no date in the file, so it is reproducible).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from collabassess.engine.sensitivity import VariantSensitivity
from collabassess.fileio import ensure_folder, file_stems, write_bytes
from collabassess.levels import variant_label
from collabassess.results import AnovaResult, WhatIf
from collabassess.units import with_unit

if TYPE_CHECKING:
    from collabassess.analysis.study import StudyAssessment

__all__ = [
    "anova_group_plots",
    "anova_plots",
    "apr_bar_plot",
    "pih_comparison_plot",
    "study_plots",
    "tornado_plot",
    "whatif_plot",
]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Path, force: bool = True) -> None:
    """Render in the format of the path's suffix in memory, then write it safely."""
    buffer = io.BytesIO()
    fig.tight_layout()
    if path.suffix == ".svg":
        with plt.rc_context({"svg.fonttype": "none", "svg.hashsalt": path.stem}):
            fig.savefig(buffer, format="svg", metadata={"Date": None})
    else:
        fig.savefig(buffer, format="png", dpi=120)
    plt.close(fig)
    write_bytes(path, buffer.getvalue(), force=force)


def anova_plots(
    result: AnovaResult,
    folder: Path,
    prefix: str = "",
    *,
    force: bool = True,
    group: str = "",
    suffix: str = ".png",
) -> list[Path]:
    """The plots of an ANOVA, as files in ``folder`` in the format ``suffix`` names.

    Effects of two-level terms: a normal and a half-normal probability plot, a
    Pareto chart of the effects and one of the standardised effects; main-effect
    and two-factor interaction plots; residuals against fitted values and a
    normal QQ plot of the residuals.  Titles name ``group`` (a task plan, a
    value of ``by``) and the response with its unit.
    """
    ensure_folder(folder)
    about = f"{group}: {with_unit(result.response)}" if group else with_unit(result.response)

    def at(name: str) -> Path:
        return folder / f"{prefix}{name}{suffix}"

    paths = []
    if any(t.effect is not None for t in result.terms):
        paths += [
            _normal_plot(result, at("normal_effects"), force, about),
            _half_normal_plot(result, at("half_normal"), force, about),
            _pareto_plot(result, at("pareto"), force, about),
            _standardised_pareto(result, at("pareto_standardised"), force, about),
            _main_effects_plot(result, at("main_effects"), force, about),
        ]
    if result.two_way_means:
        paths.append(_interaction_plot(result, at("interactions"), force, about))
    if result.residuals:
        paths.append(_residual_plots(result, at("residuals"), force, about))
    return paths


def anova_group_plots(
    results: Mapping[str, AnovaResult],
    folder: Path,
    *,
    force: bool,
    by: str = "",
    suffix: str = ".png",
) -> list[Path]:
    """The plots of one ANOVA per group, each file named after its group's value.

    A group's value comes from the data, so it only names the file, through
    :func:`~collabassess.fileio.file_stems` (a safe alphabet, collisions
    refused, checked before any plot is drawn); it never chooses the folder.
    The key ``""`` means a single ANOVA: its files have no prefix.
    """
    stems = file_stems(results, what=by or "group")
    paths = []
    for key, result in results.items():
        paths += anova_plots(
            result,
            folder,
            prefix=f"{stems[key]}_" if key else "",
            force=force,
            group=(f"{by} = {key}" if by else key) if key else "",
            suffix=suffix,
        )
    return paths


def _two_level_terms(result: AnovaResult) -> list[Any]:
    return [t for t in result.terms if t.effect is not None]


def _normal_plot(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    from scipy import stats

    plt = _pyplot()
    terms = _two_level_terms(result)
    effects = np.array([t.effect for t in terms])
    names = np.array([t.term for t in terms])
    order = np.argsort(effects)
    m = len(effects)
    quantiles = stats.norm.ppf((np.arange(1, m + 1) - 0.5) / m)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.scatter(effects[order], quantiles)
    for x, y, label in zip(effects[order], quantiles, names[order], strict=True):
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, 2), fontsize=8)
    ax.set_xlabel(f"effect on {with_unit(result.response)}")
    ax.set_ylabel("normal quantile")
    ax.set_title(f"Normal probability plot of effects — {about}")
    _save(plt, fig, path, force)
    return path


def _standardised(result: AnovaResult) -> tuple[np.ndarray, float | None, str]:
    """Standardised effects, the reference line and what they are."""
    from scipy import stats

    terms = _two_level_terms(result)
    effects = np.array([t.effect for t in terms], dtype=float)
    if result.lenth and result.lenth.pse > 0:
        margin = result.lenth.margin_of_error / result.lenth.pse
        return np.abs(effects) / result.lenth.pse, margin, "|effect| / Lenth's PSE"
    f_values = np.array([t.F if t.F is not None else np.nan for t in terms], dtype=float)
    df = result.error.df
    line = float(stats.t.ppf(1 - result.alpha / 2, df)) if df else None
    return np.sqrt(f_values), line, "|t| = sqrt(F0)"


def _standardised_pareto(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    plt = _pyplot()
    names = np.array([t.term for t in _two_level_terms(result)])
    values, line, what = _standardised(result)
    desc = np.argsort(np.nan_to_num(values))[::-1]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.barh(names[desc][::-1], np.nan_to_num(values[desc])[::-1])
    if line is not None:
        ax.axvline(line, color="red", linestyle="--", label=f"alpha = {result.alpha:g}")
        ax.legend()
    ax.set_xlabel(f"standardised effect ({what})")
    ax.set_title(f"Pareto chart of standardised effects — {about}")
    _save(plt, fig, path, force)
    return path


def _interaction_plot(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    plt = _pyplot()
    pairs = list(result.two_way_means.items())
    fig, axes = plt.subplots(1, len(pairs), figsize=(3.2 * len(pairs), 3.5), squeeze=False)
    for ax, (term, means) in zip(axes[0], pairs, strict=True):
        first, second = term.split(":")
        for level in ("low", "high"):
            ax.plot(
                ["low", "high"],
                [means[f"low,{level}"], means[f"high,{level}"]],
                marker="o",
                label=f"{second} {level}",
            )
        ax.set_xlabel(first)
        ax.set_title(term)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel(f"mean {with_unit(result.response)}")
    fig.suptitle(f"Two-factor interactions — {about}")
    _save(plt, fig, path, force)
    return path


def _residual_plots(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    from scipy import stats

    plt = _pyplot()
    fitted, residuals = np.array(result.fitted), np.array(result.residuals)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    left.scatter(fitted, residuals)
    left.axhline(0.0, color="grey", linestyle="--")
    left.set_xlabel(f"fitted {with_unit(result.response)}")
    left.set_ylabel("residual")
    left.set_title(f"Residuals vs fitted — {about}")
    (theoretical, ordered), (slope, intercept, _) = stats.probplot(residuals, dist="norm")
    right.scatter(theoretical, ordered)
    right.plot(theoretical, slope * np.asarray(theoretical) + intercept, color="red")
    right.set_xlabel("normal quantile")
    right.set_ylabel("ordered residual")
    right.set_title(f"Normal QQ plot of residuals — {about}")
    _save(plt, fig, path, force)
    return path


def _half_normal_plot(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    from scipy import stats

    plt = _pyplot()
    terms = _two_level_terms(result)
    effects = np.array([t.effect for t in terms])
    names = np.array([t.term for t in terms])
    order = np.argsort(np.abs(effects))
    m = len(effects)
    quantiles = stats.halfnorm.ppf((np.arange(1, m + 1) - 0.5) / m)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.scatter(np.abs(effects[order]), quantiles)
    for x, y, label in zip(np.abs(effects[order]), quantiles, names[order], strict=True):
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, 2), fontsize=8)
    ax.set_xlabel(f"|effect| on {with_unit(result.response)}")
    ax.set_ylabel("half-normal quantile")
    ax.set_title(f"Half-normal plot of effects — {about}")
    _save(plt, fig, path, force)
    return path


def _pareto_plot(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    plt = _pyplot()
    terms = _two_level_terms(result)
    effects = np.array([t.effect for t in terms])
    names = np.array([t.term for t in terms])
    desc = np.argsort(np.abs(effects))[::-1]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.barh(names[desc][::-1], np.abs(effects[desc])[::-1])
    if result.lenth:
        ax.axvline(
            result.lenth.margin_of_error,
            color="red",
            linestyle="--",
            label="Lenth margin of error",
        )
        ax.legend()
    ax.set_xlabel(f"|effect| on {with_unit(result.response)}")
    ax.set_title(f"Pareto chart of effects — {about}")
    _save(plt, fig, path, force)
    return path


def _main_effects_plot(result: AnovaResult, path: Path, force: bool, about: str) -> Path:
    plt = _pyplot()
    mains = [t for t in _two_level_terms(result) if ":" not in t.term]
    count = max(len(mains), 1)
    fig, axes = plt.subplots(1, count, figsize=(3 * count, 3.5), sharey=True, squeeze=False)
    for ax, term in zip(axes[0], mains, strict=False):
        ax.plot(["off", "on"], [term.mean_off, term.mean_on], marker="o")
        ax.set_title(term.term)
    axes[0][0].set_ylabel(f"mean {with_unit(result.response)}")
    fig.suptitle(f"Main effects — {about}")
    _save(plt, fig, path, force)
    return path


def whatif_plot(result: WhatIf, path: Path, *, force: bool = True) -> Path:
    """APR against extra time, and the cost-effective region in the (dt, r) plane."""
    plt = _pyplot()
    ensure_folder(path.parent)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    dt = [p["delta_t"] for p in result.curve]
    left.plot(dt, [p["apr"] for p in result.curve], label=f"r = {result.success_new:.3g}")
    left.axhline(result.apr_base, color="grey", linestyle="--", label="base APR")
    if result.breakeven_delta_t > 0:
        left.axvline(
            result.breakeven_delta_t,
            color="red",
            linestyle=":",
            label=f"break-even {result.breakeven_delta_t:.3g} s",
        )
    left.set_xlabel(f"extra time on {result.subplan} (s)")
    left.set_ylabel("APR (1/s)")
    left.set_title(f"{variant_label(result.task_plan, result.variant)}: APR against extra time")
    left.legend()
    r = [p["success"] for p in result.region]
    bound = [max(p["breakeven_delta_t"], 0.0) for p in result.region]
    right.fill_between(r, 0, bound, alpha=0.3, label="cost-effective")
    right.plot(r, bound, color="C0")
    right.set_xlabel(f"success rate of {result.subplan}")
    right.set_ylabel("extra time (s)")
    right.set_title("cost-effective region")
    right.legend()
    _save(plt, fig, path, force)
    return path


def apr_bar_plot(
    labels: list[str], values: list[float], path: Path, title: str, *, force: bool = True
) -> Path:
    """A bar chart of APR (1/s) per label, written to ``path``."""
    plt = _pyplot()
    ensure_folder(path.parent)
    fig, ax = plt.subplots(figsize=(max(6, 0.35 * len(labels)), 4))
    ax.bar(range(len(values)), values)
    ax.set_xticks(range(len(values)), labels, rotation=75, ha="right", fontsize=7)
    ax.set_ylabel("APR (1/s)")
    ax.set_title(title)
    _save(plt, fig, path, force)
    return path


def pih_comparison_plot(
    experiments: list[dict[str, Any]],
    published: Mapping[int, tuple[float, float, float]],
    path: Path,
    *,
    force: bool = True,
) -> Path:
    """Simulated vs published APR per experiment, and means by configuration and task."""
    plt = _pyplot()
    ensure_folder(path.parent)
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.2), gridspec_kw={"width_ratios": [3, 1]})
    ids = [e["id"] for e in experiments]
    x = np.arange(len(ids))
    left.bar(x - 0.2, [e["apr"] for e in experiments], 0.4, label="simulated")
    left.bar(x + 0.2, [published[i][2] for i in ids], 0.4, label="thesis")
    left.set_xticks(x, [f"#{i}" for i in ids], fontsize=7)
    left.set_ylabel("APR (1/s)")
    left.set_title("APR by experiment")
    left.legend()
    groups = [(c, t) for c in ("RD", "RS") for t in ("T1", "T2")]
    means = [
        np.mean([e["apr"] for e in experiments if e["configuration"] == c and e["task"] == t])
        for c, t in groups
    ]
    right.bar([f"{c} {t}" for c, t in groups], means, color=["C0", "C0", "C2", "C2"])
    right.set_title("mean APR by configuration and task")
    _save(plt, fig, path, force)
    return path


def tornado_plot(
    found: VariantSensitivity,
    path: Path,
    *,
    shown: int = 10,
    change: float = 0.10,
    force: bool = True,
) -> Path:
    """Tornado of the best ``shown`` levers: the APR's change for a ``change`` better or worse.

    First order: a lever of gain g (% APR per 1 % improvement) moves the APR by
    +-100 ``change`` g %, better to the right, worse to the left.
    """
    plt = _pyplot()
    ensure_folder(path.parent)
    chosen = [lever for lever in found.levers[:shown] if np.isfinite(lever.gain)][::-1]
    fig, ax = plt.subplots(figsize=(7, 1.2 + 0.35 * max(len(chosen), 1)))
    swing = np.array([100 * change * lever.gain for lever in chosen])
    names = [f"{lever.action} ({lever.parameter})" for lever in chosen]
    ax.barh(names, swing, color="tab:green", label=f"{100 * change:g} % better")
    ax.barh(names, -swing, color="tab:red", label=f"{100 * change:g} % worse")
    ax.axvline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel("APR change (%), first order")
    ax.set_title(f"{found.label}: improvement levers", fontsize=9)
    ax.tick_params(axis="y", labelsize=7)
    ax.legend(fontsize=7, loc="lower right")
    _save(plt, fig, path, force)
    return path


def study_plots(
    study: StudyAssessment, folder: Path, suffix: str = ".png", *, force: bool = True
) -> tuple[list[str], list[str]]:
    """Every plot of a study written to ``folder`` (format by ``suffix``): names and notes.

    The APR of every variant; with data the APR of every experiment and the
    ANOVA plots; one plot per what-if; one tornado per configuration's levers.
    Names that come from data (ANOVA groups, what-if keys) pass through
    :func:`~collabassess.fileio.file_stems`: a safe alphabet, collisions
    refused, so a value never chooses the folder.  Without matplotlib: no
    plots, and a note.
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return [], ["matplotlib is not installed: no plots"]
    names = []
    ranked = study.ranking
    labels = [variant_label(r.task_plan, r.variant) if r.variant else r.task_plan for r in ranked]
    names.append(
        apr_bar_plot(
            labels,
            [r.apr for r in ranked],
            folder / f"apr_by_variant{suffix}",
            "APR of every variant (nominal)",
            force=force,
        ).name
    )
    if study.measured is not None:
        exps = study.measured.experiments
        names.append(
            apr_bar_plot(
                [e.experiment for e in exps],
                [e.apr for e in exps],
                folder / f"apr_by_experiment{suffix}",
                "APR of every experiment (measured)",
                force=force,
            ).name
        )
    names += [p.name for p in anova_group_plots(study.anova, folder, force=force, suffix=suffix)]
    # The safe alphabet has no '#' or space, so the names are also plain Markdown links.
    stems = file_stems(study.whatifs, what="--whatif")
    for key, w in study.whatifs.items():
        names.append(whatif_plot(w, folder / f"whatif_{stems[key]}{suffix}", force=force).name)
    plans = file_stems({f.task_plan: f for f in study.levers if f.levers}, what="task plan")
    names += [
        tornado_plot(f, folder / f"levers_{plans[f.task_plan]}{suffix}", force=force).name
        for f in study.levers
        if f.levers
    ]
    return names, []
