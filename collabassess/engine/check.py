"""The whole check of a spec (schema, references, every plan's structure, warnings).

Errors come first: a spec with an error gets no warnings.  Warnings (see
:mod:`collabassess.plan.warnings`) are findings of severity ``warning`` (and
``info``).  The ``semantics-gap`` warning compares the thesis APR with the
concurrent one (each action's cv; cv 0 is a deterministic time) for every
structure with parallel lanes of each plan, each with every information
factor off, with each information factor that touches its actions on alone,
and with all of those on (k + 2 variants for k such factors, identical
information evaluated once); it reports the structure's largest gap, where it
exceeds 2 % by more than the estimate's 95 % half-width.  The concurrent APR
is exact where that chain has at most GAP_MAX_STATES states, else a seeded
Monte Carlo (gamma times, the conditional estimator: each attempt's checks are
averaged out given its drawn times, so only the times' spread is left in the
interval): a first GAP_PILOT_EPISODES attempts settle the variants whose whole
interval lies on one side of the 2 % line (within it: no gap; beyond it: a
gap), GAP_EPISODES decide the others.  At most GAP_BUDGET concurrent
evaluations are spent per spec (every structure with its information factors
off first, then the other variants); a plan that the budget did not cover gets one
``semantics-gap-unchecked`` finding (info) saying how much was left out.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from collabassess.diagnostics import Diagnostic, Severity
from collabassess.engine.refusals import concurrent_refusals
from collabassess.exception import ChainError, SpecInvalid, SpecUnusable
from collabassess.levels import variant_words
from collabassess.markov.chain import apr_closed_form
from collabassess.plan.checks import StructureVariant, level_rows, plan_findings
from collabassess.plan.information import Information, factors_touching, variant_information
from collabassess.plan.reduce import segment_information
from collabassess.plan.variants import ResolvedPlan
from collabassess.plan.warnings import PlanShapes, model_warnings, plan_shapes
from collabassess.taskspec.checks import sort_findings
from collabassess.taskspec.load import read_spec, read_spec_text, spec_from_data
from collabassess.taskspec.spec import Spec
from collabassess.taskspec.yamlsource import read_yaml_file

if TYPE_CHECKING:  # the concurrent engine loads only where a structure has parallel lanes
    from collabassess.engine.options import EvaluationOptions
    from collabassess.markov.montecarlo import TimedNetwork

__all__ = [
    "GAP_BUDGET",
    "GAP_EPISODES",
    "GAP_MAX_STATES",
    "GAP_PILOT_EPISODES",
    "GAP_THRESHOLD",
    "ConcurrentApr",
    "ValidationOutcome",
    "check_spec",
    "errors_of",
    "exact_then_monte_carlo",
    "load_spec",
    "load_spec_data",
    "load_spec_text",
    "semantics_gaps",
    "spec_files",
    "validate_files",
    "with_run_gaps",
]

#: Relative difference of thesis and concurrent APR above which ``semantics-gap`` warns.
GAP_THRESHOLD = 0.02
#: The concurrent APR is exact where its chain has at most this many states ...
GAP_MAX_STATES = 20_000
#: ... else simulated with this many attempts and this seed,
GAP_EPISODES = 40_000
GAP_SEED = 2026
#: ... after a first simulation of this many that settles the clear cases.
GAP_PILOT_EPISODES = 4_000
#: Concurrent evaluations (one variant's network each) the check spends per spec.
GAP_BUDGET = 64

#: A concurrent APR: (APR 1/s, 95 % half-width (0 when exact), how it was computed).
ConcurrentApr = Callable[["TimedNetwork"], tuple[float, float, str]]


def _simulated(net: TimedNetwork, episodes: int) -> tuple[float, float, str]:
    from collabassess.markov.montecarlo import simulate_attempts

    estimate = simulate_attempts(net, episodes, GAP_SEED, "gamma", estimator="conditional")
    how = f"a Monte Carlo of the concurrent semantics ({episodes:,} attempts)"
    return estimate.apr, (estimate.ci_high - estimate.ci_low) / 2, how


def exact_then_monte_carlo(
    net: TimedNetwork, episodes: int = GAP_EPISODES
) -> tuple[float, float, str]:
    """The concurrent APR: the exact chain up to GAP_MAX_STATES states, else a Monte Carlo.

    The Monte Carlo draws gamma times with each action's cv (an action of cv 0
    takes its mean time), ``episodes`` attempts seeded by GAP_SEED, and
    averages each attempt's checks out given its times (the conditional
    estimator, unbiased like the crude one and with a narrower interval).
    """
    from collabassess.engine.concurrent import exact_concurrent_apr

    try:
        return exact_concurrent_apr(net, GAP_MAX_STATES), 0.0, "the concurrent semantics"
    except ChainError:  # too many Erlang phases, or a deterministic time: simulate instead
        return _simulated(net, episodes)


def _within(thesis: float, concurrent: float, margin: float) -> bool:
    """The two APRs agree: no gap beyond 2 % once the estimate's half-width is allowed."""
    return thesis <= 0 or abs(concurrent - thesis) - margin <= GAP_THRESHOLD * thesis


def _settled(thesis: float, concurrent: float, margin: float) -> bool:
    """The whole interval ``concurrent`` ± ``margin`` lies on one side of the 2 % line.

    :func:`_within` at either end of the interval: within even at its farthest
    point (no gap), or beyond even at its nearest (a gap).
    """
    return _within(thesis, concurrent, -margin) or not _within(thesis, concurrent, margin)


def _simulated_unless_settled(net: TimedNetwork, thesis: float) -> tuple[float, float, str]:
    """A pilot simulation, then (when the pilot cannot tell) the full one."""
    pilot = _simulated(net, GAP_PILOT_EPISODES)
    if _settled(thesis, pilot[0], pilot[1]):
        return pilot  # clearly within 2 % of the thesis APR, or clearly beyond it
    return _simulated(net, GAP_EPISODES)


@dataclass(frozen=True)
class _Gap:
    """One variant's two APRs."""

    row: NDArray[np.bool_]
    thesis: float
    concurrent: float
    margin: float
    how: str


@dataclass
class _Structure:
    """A structure with parallel lanes, its information variants and what was found."""

    resolved: ResolvedPlan
    shape: StructureVariant
    rows: NDArray[np.bool_]  # (variants, factors); row 0: every information factor off
    info: Information
    thesis: NDArray[np.float64]
    gaps: list[_Gap] = dataclasses.field(default_factory=list)
    evaluated: int = 0  # variants computed (the budget may stop short of len(rows))


def _information_rows(spec: Spec, resolved: ResolvedPlan, shape: StructureVariant) -> _Structure:
    """Every information factor off, each touching one on alone, all of them on; deduplicated."""
    model = spec.model
    actions = [*shape.structure.actions(), resolved.setup, resolved.troubleshooting]
    free = [f for f in factors_touching(model, resolved, actions) if f not in shape.levels]
    base = level_rows(resolved, (), shape.levels)
    rows = [base[0]]
    column = {f: i for i, f in enumerate(resolved.factors)}
    for group in [[f] for f in free] + ([free] if len(free) >= 2 else []):
        row = base[0].copy()
        row[[column[f] for f in group]] = True
        rows.append(row)
    matrix = np.array(rows, dtype=bool)
    times, succ = variant_information(model, resolved, shape.structure.actions(), matrix)
    seen: dict[bytes, int] = {}
    for i in range(len(matrix)):
        key = b"".join(v[i].tobytes() for d in (times, succ) for v in d.values())
        seen.setdefault(key, i)
    keep = sorted(seen.values())
    times = {a: v[keep] for a, v in times.items()}
    succ = {a: v[keep] for a, v in succ.items()}
    tau, r = segment_information(shape.reduction, times, succ)
    thesis = np.asarray(
        apr_closed_form(tau, r, times[resolved.setup], times[resolved.troubleshooting]), float
    )
    return _Structure(resolved, shape, matrix[keep], (times, succ), np.atleast_1d(thesis))


def _network(spec: Spec, item: _Structure, i: int, cv: float | None) -> TimedNetwork:
    """Variant ``i`` of a structure as a timed network (``cv``: every action's, if given)."""
    from collabassess.engine.concurrent import timed_network

    times, succ = item.info
    resolved = item.resolved
    return timed_network(
        spec.model,
        item.shape.reduction,
        {a: float(v[i]) for a, v in times.items()},
        {a: float(v[i]) for a, v in succ.items()},
        resolved.setup,
        resolved.troubleshooting,
        cv,
    )


def _concurrent_answers(
    nets: list[TimedNetwork], thesis: list[float], concurrent_apr: ConcurrentApr | None
) -> list[tuple[float, float, str]]:
    """Each network's concurrent APR, half-width and how it was computed.

    By default exact where the chain has at most GAP_MAX_STATES states (the
    networks of one structure enumerated together), else a pilot simulation,
    else the full one.
    """
    if not nets:  # no parallel lanes: the concurrent engine stays unloaded
        return []
    if concurrent_apr is not None:
        return [concurrent_apr(net) for net in nets]
    from collabassess.engine.concurrent import exact_concurrent_aprs

    exact = exact_concurrent_aprs(nets, GAP_MAX_STATES)
    return [
        (apr, 0.0, "the concurrent semantics")
        if apr is not None
        else _simulated_unless_settled(net, value)
        for net, value, apr in zip(nets, thesis, exact, strict=True)
    ]


def _gap_finding(spec: Spec, item: _Structure) -> Diagnostic | None:
    """The structure's largest gap, if any."""
    if not item.gaps:
        return None
    worst = max(item.gaps, key=lambda g: abs(g.concurrent - g.thesis) / g.thesis)
    resolved = item.resolved
    words = variant_words(dict(zip(resolved.factors, map(bool, worst.row), strict=True)))
    where = f" in variant {words}" if words else ""
    change = 100 * (worst.concurrent - worst.thesis) / worst.thesis
    spread = f" ± {worst.margin:.2g}" if worst.margin > 0 else ""  # a simulation's 95 % half-width
    finding = spec.diagnostic(
        ("task_plans", resolved.plan_id),
        "semantics-gap",
        f"task plan {resolved.plan_id!r}{where}: the thesis semantics gives APR "
        f"{worst.thesis:.6g} 1/s, {worst.how} {worst.concurrent:.6g}{spread} 1/s "
        f"({change:+.1f} %) "
        "with the actions' time variability (cv): the thesis form takes parallel lanes at "
        "the critical path of mean times and lets absorbed checks fail late",
        "the thesis form is exact for deterministic times with every check ending its "
        "sub-plan (on a checkpoint, and on a critical path there); otherwise evaluate with "
        "--semantics concurrent (and give each action's cv)",
    )
    return dataclasses.replace(finding, severity=Severity.WARNING)


def _unchecked(spec: Spec, plan_id: str, items: list[_Structure]) -> list[Diagnostic]:
    """One info finding when the budget left structures (or their variants) of a plan out."""
    missed = sum(1 for item in items if item.evaluated == 0)
    partly = sum(1 for item in items if 0 < item.evaluated < len(item.rows))
    if not missed and not partly:
        return []
    told = []
    if missed:
        told.append(f"{missed} of its {len(items)} structures with parallel lanes were not checked")
    if partly:
        told.append(f"{partly} in only some of their information variants")
    finding = spec.diagnostic(
        ("task_plans", plan_id),
        "semantics-gap-unchecked",
        f"task plan {plan_id!r}: the semantics-gap check stopped at its budget of "
        f"{GAP_BUDGET} concurrent evaluations per spec: " + ", and ".join(told),
        "evaluate with --semantics concurrent, which computes every variant",
    )
    return [dataclasses.replace(finding, severity=Severity.INFO)]


def semantics_gaps(
    spec: Spec,
    shapes: PlanShapes | None = None,
    *,
    cv: float | None = None,
    concurrent_apr: ConcurrentApr | None = None,
) -> list[Diagnostic]:
    """``semantics-gap`` warnings (one per structure, its largest gap beyond 2 %).

    ``cv`` replaces every action's cv (a run's ``--cv``); ``concurrent_apr``
    computes a network's concurrent APR as (APR, 95 % half-width, how, in
    words), by default :func:`exact_then_monte_carlo` after a pilot
    simulation.  Also ``semantics-gap-unchecked`` (info) for the plans that
    the budget of GAP_BUDGET evaluations did not cover.
    """
    items = [
        _information_rows(spec, resolved, shape)
        for resolved, structures in (plan_shapes(spec) if shapes is None else shapes)
        for shape in structures
        if len(shape.structure.lanes) > 1  # one lane: the two semantics are the same chain
    ]
    # First every structure with its information factors off, then the other variants.
    order = [(item, 0) for item in items] + [
        (item, i) for item in items for i in range(1, len(item.rows))
    ]
    chosen = order[:GAP_BUDGET]
    nets = [_network(spec, item, i, cv) for item, i in chosen]
    thesis = [float(item.thesis[i]) for item, i in chosen]
    answers = _concurrent_answers(nets, thesis, concurrent_apr)
    for (item, i), value, (concurrent, margin, how) in zip(chosen, thesis, answers, strict=True):
        item.evaluated += 1
        if not _within(value, concurrent, margin):
            item.gaps.append(_Gap(item.rows[i], value, concurrent, margin, how))
    out = [f for item in items if (f := _gap_finding(spec, item)) is not None]
    for plan_id in dict.fromkeys(item.resolved.plan_id for item in items):
        out += _unchecked(spec, plan_id, [x for x in items if x.resolved.plan_id == plan_id])
    return out


#: The findings a run recomputes with its own cv and method.
GAP_CODES = ("semantics-gap", "semantics-gap-unchecked")


def with_run_gaps(spec: Spec, options: EvaluationOptions) -> Spec:
    """The spec with its gap findings recomputed as a concurrent run computes its APR.

    A spec's warnings are found at load time with each action's cv and the
    default method; a run with ``--cv``, another ``--method`` or another
    ``--distribution`` answers differently, so its gap is computed again
    (the other findings are kept).  A thesis run keeps the load-time gaps.
    """
    from collabassess.engine.methods import gap_solver

    if options.semantics != "concurrent":
        return spec
    kept = [d for d in spec.warnings if d.code not in GAP_CODES]
    gaps = semantics_gaps(spec, cv=options.cv, concurrent_apr=gap_solver(options))
    return dataclasses.replace(spec, warnings=tuple(sort_findings(kept + gaps)))


def errors_of(findings: list[Diagnostic]) -> list[Diagnostic]:
    """The findings of severity error."""
    return [d for d in findings if d.severity is Severity.ERROR]


def check_spec(spec: Spec, warnings: bool = True) -> list[Diagnostic]:
    """Findings about the plans of a spec that passed :func:`read_spec`, in file order.

    Errors first decide; only an error-free spec is searched for warnings, and
    only when ``warnings`` (the semantics-gap search solves or simulates
    concurrent chains, which a simulation that never shows warnings skips).
    """
    shapes: PlanShapes = []  # built and reduced once, for the errors and both warnings
    errors = plan_findings(spec, shapes)
    if errors_of(errors) or not warnings:
        return sort_findings(errors)
    return sort_findings(errors + model_warnings(spec, shapes) + semantics_gaps(spec, shapes))


def _checked(spec: Spec, warnings: bool = True) -> Spec:
    findings = check_spec(spec, warnings)
    if errors_of(findings):
        raise SpecInvalid(findings)
    return dataclasses.replace(spec, warnings=tuple(findings))


def load_spec(path: str | Path, display_name: str | None = None, warnings: bool = True) -> Spec:
    """Read a spec file and run every check; a spec returned can be evaluated.

    Its warnings are kept in ``spec.warnings`` (none are searched for when
    ``warnings`` is false: errors are always checked).

    Raises
    ------
    SpecUnusable, SpecInvalid
        With located diagnostics.
    """
    return _checked(read_spec(path, display_name), warnings)


def load_spec_text(text: str, file: str = "<string>") -> Spec:
    """Like :func:`load_spec` for YAML text."""
    return _checked(read_spec_text(text, file))


def load_spec_data(data: dict[str, Any], name: str = "<python>") -> Spec:
    """Like :func:`load_spec` for plain Python data with the YAML's structure."""
    return _checked(spec_from_data(data, name))


@dataclass
class ValidationOutcome:
    """Every finding of the files checked; ``unusable`` when one could not be read.

    Attributes
    ----------
    diagnostics : list of Diagnostic
        The located findings (errors and warnings) of every file, in order.
    unusable : bool
        True when a file could not be read as a YAML mapping at all.

    Examples
    --------
    >>> outcome = ValidationOutcome()
    >>> outcome.diagnostics, outcome.unusable
    ([], False)
    """

    diagnostics: list[Diagnostic] = field(default_factory=list)
    unusable: bool = False


#: The top-level keys of a spec: a YAML file with none of them is not a spec.
SPEC_KEYS = frozenset({"version", "task", "agents", "actions", "task_plans"})
#: A ROS bag's topic map has ``actions`` too; its ``episode_start`` (no spec has one) tells it.
TOPIC_MAP_KEY = "episode_start"


def _says_it_is_not_a_spec(path: Path) -> bool:
    """True when the file parses as a mapping without any spec key (a workflow, a config)."""
    try:
        data = read_yaml_file(path).data
    except SpecUnusable:
        return False  # it says nothing about what it is: check it and report why
    keys = set(map(str, data)) if isinstance(data, dict) else set()
    return isinstance(data, dict) and (not SPEC_KEYS & keys or TOPIC_MAP_KEY in keys)


def spec_files(paths: Sequence[str | Path]) -> list[Path]:
    """The spec files to check: files as given, folders searched for ``*.yaml`` / ``*.yml``.

    Inside a folder (recursively, hidden folders skipped) a YAML file is
    left out only when its content says it is not a spec: a mapping with none
    of the spec's top-level keys, or a ROS bag's topic map (it has
    ``episode_start``). Files named explicitly are always checked.

    Parameters
    ----------
    paths : sequence of str or Path
        Files and folders, as a user names them.

    Returns
    -------
    list of Path
        The files to check, in the order given; a folder's specs sorted by
        path.

    Examples
    --------
    >>> [p.name for p in spec_files(["specs"])][:3]
    ['hrc-direct.yaml', 'hrc-indirect.yaml', 'hrc-screwing.yaml']
    >>> spec_files(["not-there.yaml"])   # named files are kept; checking them reports them
    [PosixPath('not-there.yaml')]
    """
    out: list[Path] = []
    for given in map(Path, paths):
        if not given.is_dir():
            out.append(given)
            continue
        found = sorted(
            p
            for pattern in ("*.yaml", "*.yml")
            for p in given.rglob(pattern)
            if p.is_file() and not any(part.startswith(".") for part in p.relative_to(given).parts)
        )
        out += [p for p in found if not _says_it_is_not_a_spec(p)]
    return out


def validate_files(paths: Sequence[str | Path]) -> ValidationOutcome:
    """Check spec files (and the specs in folders); collect every finding.

    Parameters
    ----------
    paths : sequence of str or Path
        Files and folders, searched as :func:`spec_files` does.

    Returns
    -------
    ValidationOutcome
        Every file's findings; ``unusable`` when a file could not be read.

    Examples
    --------
    >>> outcome = validate_files(["specs/non-collaboration.yaml"])
    >>> outcome.unusable, [d.code for d in outcome.diagnostics]
    (False, [])
    """
    outcome = ValidationOutcome()
    for path in spec_files(paths):
        try:
            spec = read_spec(path)
            findings = check_spec(spec)
            if not any(d.severity is Severity.ERROR for d in findings):
                findings += concurrent_refusals(spec)
            outcome.diagnostics.extend(findings)
        except SpecUnusable as exc:
            outcome.unusable = True
            outcome.diagnostics.extend(exc.diagnostics)
        except SpecInvalid as exc:
            outcome.diagnostics.extend(exc.diagnostics)
    return outcome
