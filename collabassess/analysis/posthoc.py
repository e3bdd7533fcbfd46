"""Comparisons after the ANOVA, on the fitted model's error: Tukey's HSD and cell tables.

Tukey's honestly significant difference compares every pair of levels of a
factor with the studentized range of the model being reported: for levels i
and j with observed means ybar_i, ybar_j over n_i, n_j runs,

    se_ij = sqrt(MS_E (1 / n_i + 1 / n_j))      (the difference's standard error)
    p_ij  = P(Q(k, df_E) > sqrt(2) |ybar_j - ybar_i| / se_ij)
    CI    = (ybar_j - ybar_i) -/+ q(1 - alpha; k, df_E) se_ij / sqrt(2)

with k the number of levels compared and MS_E, df_E the residual mean square
and degrees of freedom of the whole model (Tukey-Kramer; what R's
``TukeyHSD`` gives on an ``aov`` fit of a balanced design).  The same is done
for the levels of a factor within each level of every other factor (a
slice), still on the whole model's error -- as Montgomery compares the
materials at one temperature with the error of the full factorial.  Levels
come in their natural order (numbers by value).

Dunnett's test compares each level with one control level (the first in
natural order, or the one named) on the same error: t_i = (ybar_i - ybar_0) /
sqrt(MS_E (1/n_i + 1/n_0)), jointly multivariate t on df_E with correlations
rho_ij = 1 / sqrt((1 + n_0/n_i)(1 + n_0/n_j)); the adjusted p is
P(max_j |T_j| >= |t_i|) and the interval uses the c with P(max_j |T_j| < c) =
1 - alpha.  Those probabilities are quasi-Monte Carlo integrals (scipy's
``multivariate_t``, as ``scipy.stats.dunnett`` computes them), seeded, so
they carry an error of the order of 1e-3 or less.
"""

from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.analysis.design import CONTINUOUS, Design, natural_key
from collabassess.exception import AnalysisError
from collabassess.results import DesignCell, PosthocComparison

__all__ = ["cell_table", "dunnett", "posthoc_rows", "run_levels", "tukey_hsd"]


def run_levels(design: Design, j: int) -> list[str | None]:
    """The level of factor ``j`` in each run, as written (None at a centre point).

    A two-level factor's runs are named by its low and high levels, whatever
    spelling of the number the run used (4 and 4.0 are one level).

    Parameters
    ----------
    design : Design
        The coded design.
    j : int
        The factor's column.

    Returns
    -------
    list of str or None
        One level per run.

    Examples
    --------
    >>> from collabassess.analysis.design import code_design
    >>> design = code_design({"A": ["4", "6", "4", "6", "5"], "B": ["-", "-", "+", "+", "0"]},
    ...                      ["A", "B"])
    >>> run_levels(design, 0), run_levels(design, 1)
    (['4', '6', '4', '6', None], ['-', '-', '+', '+', None])
    """
    coding = design.codings[j]
    if not coding.two_level:
        return list(design.labels[j])
    low, high = coding.levels
    return [
        None if design.centre[r] else (low if design.coded[r, j] < 0 else high)
        for r in range(len(design.coded))
    ]


@functools.lru_cache(maxsize=64)
def _q_critical(level: float, k: int, df: int) -> float:
    """q(level; k, df), the studentized range quantile (slow to invert: kept per triple)."""
    from scipy.stats import studentized_range

    return float(studentized_range.ppf(level, k, df))


def tukey_hsd(
    means: list[float], counts: list[int], ms_error: float, df_error: int, alpha: float
) -> list[dict[str, Any]]:
    r"""Tukey-Kramer comparisons of k means on the error MS_E with df_E degrees of freedom.

    For each pair i < j: :math:`se_{ij} = \sqrt{MS_E (1/n_i + 1/n_j)}`,
    :math:`p_{ij} = P(Q_{k, df_E} > \sqrt 2 |\bar y_j - \bar y_i| / se_{ij})`
    and the interval
    :math:`(\bar y_j - \bar y_i) \mp q_{1-\alpha; k, df_E} se_{ij} / \sqrt 2`.

    Parameters
    ----------
    means : list of float
        The k level means.
    counts : list of int
        The runs behind each mean.
    ms_error : float
        The model's residual mean square.
    df_error : int
        Its degrees of freedom.
    alpha : float
        The family-wise significance level.

    Returns
    -------
    list of dict
        Per pair (i < j): ``mean_difference`` ybar_j - ybar_i, ``se``,
        ``p_adjusted``, the simultaneous 1 - alpha ``ci`` and ``differs``.

    Examples
    --------
    R's ``TukeyHSD(aov(weight ~ group, data = PlantGrowth))`` prints, for
    trt2 - trt1, diff 0.865, lwr 0.1737839, upr 1.5562161, p adj 0.0120064:

    >>> means, ms_error = [5.032, 4.661, 5.526], 10.49209 / 27
    >>> last = tukey_hsd(means, [10, 10, 10], ms_error, 27, 0.05)[2]
    >>> round(last["mean_difference"], 3), [round(v, 4) for v in last["ci"]]
    (0.865, [0.1738, 1.5562])
    >>> round(last["p_adjusted"], 5)
    0.01201
    >>> [round(v, 4) for v in tukey_hsd([10.0, 14.0], [5, 5], 4.0, 8, 0.05)[0]["ci"]]
    [1.0831, 6.9169]
    """
    from scipy.stats import studentized_range

    k = len(means)
    q_crit = _q_critical(1 - alpha, k, df_error)
    out = []
    for i, j in itertools.combinations(range(k), 2):
        difference = means[j] - means[i]
        se = float(np.sqrt(ms_error * (1 / counts[i] + 1 / counts[j])))
        scale = se / math.sqrt(2)  # the studentized range's unit
        p = float(studentized_range.sf(abs(difference) / scale, k, df_error)) if se > 0 else 0.0
        out.append(
            {
                "i": i,
                "j": j,
                "mean_difference": difference,
                "se": se,
                "p_adjusted": min(p, 1.0),
                "ci": [difference - q_crit * scale, difference + q_crit * scale],
                "differs": p <= alpha,
            }
        )
    return out


def dunnett(
    means: list[float],
    counts: list[int],
    ms_error: float,
    df_error: int,
    alpha: float,
    rng: np.random.Generator,
) -> list[dict[str, Any]]:
    r"""Dunnett's comparisons of means[1:] with the control means[0] on the error MS_E, df_E.

    :math:`t_i = (\bar y_i - \bar y_0) / \sqrt{MS_E (1/n_i + 1/n_0)}`, jointly
    multivariate t on df_E with correlations
    :math:`\rho_{ij} = 1 / \sqrt{(1 + n_0/n_i)(1 + n_0/n_j)}`; the adjusted p
    is :math:`P(\max_j |T_j| \ge |t_i|)` and the interval uses the c with
    :math:`P(\max_j |T_j| < c) = 1 - \alpha` (quasi-Monte Carlo, seeded from
    ``rng``: an error of about 1e-3).

    Parameters
    ----------
    means : list of float
        The control's mean first, then the other levels'.
    counts : list of int
        The runs behind each mean.
    ms_error : float
        The model's residual mean square.
    df_error : int
        Its degrees of freedom.
    alpha : float
        The family-wise significance level.
    rng : numpy.random.Generator
        Seeds the integrals.

    Returns
    -------
    list of dict
        Per level i >= 1: ``mean_difference`` ybar_i - ybar_0, ``se``,
        ``p_adjusted``, ``ci`` and ``differs``.

    Examples
    --------
    PlantGrowth against its control, as ``scipy.stats.dunnett`` gives it
    from the raw data (p = 0.323 and 0.153):

    >>> import csv
    >>> from scipy import stats
    >>> with open("tests/fixtures/anova/plantgrowth.csv") as f:
    ...     runs = list(csv.DictReader(f))
    >>> weight = {g: [float(r["weight"]) for r in runs if r["group"] == g]
    ...           for g in ("ctrl", "trt1", "trt2")}
    >>> reference = stats.dunnett(weight["trt1"], weight["trt2"], control=weight["ctrl"],
    ...                           random_state=0)
    >>> [round(float(p), 2) for p in reference.pvalue]
    [0.32, 0.15]
    >>> import numpy as np
    >>> rows = dunnett([5.032, 4.661, 5.526], [10, 10, 10], 10.49209 / 27, 27, 0.05,
    ...                np.random.default_rng(0))
    >>> [round(row["p_adjusted"], 2) for row in rows], [bool(row["differs"]) for row in rows]
    ([0.32, 0.15], [False, False])
    >>> rows = dunnett([10.0, 14.0, 10.5], [5, 5, 5], 4.0, 12, 0.05, np.random.default_rng(0))
    >>> [bool(row["differs"]) for row in rows], round(rows[0]["mean_difference"], 1)
    ([True, False], 4.0)
    """
    from scipy.optimize import brentq
    from scipy.stats import multivariate_t

    n0 = counts[0]
    ratio = np.array([n0 / n for n in counts[1:]])
    rho = 1 / np.sqrt(np.outer(1 + ratio, 1 + ratio))
    np.fill_diagonal(rho, 1.0)
    seed = int(rng.integers(2**32))
    law = multivariate_t(shape=rho, df=df_error)

    def inside(c: float) -> float:
        """P(max |T_j| < c), with the same quasi-random points at every c."""
        box = np.full(len(ratio), c)
        return float(law.cdf(box, lower_limit=-box, random_state=np.random.default_rng(seed)))

    c_crit = float(brentq(lambda c: inside(c) - (1 - alpha), 0.5, 50.0, xtol=1e-8))
    out = []
    for i in range(1, len(means)):
        difference = means[i] - means[0]
        se = float(np.sqrt(ms_error * (1 / counts[i] + 1 / n0)))
        p = min(max(1 - inside(abs(difference) / se), 0.0), 1.0) if se > 0 else 0.0
        out.append(
            {
                "i": 0,
                "j": i,
                "mean_difference": difference,
                "se": se,
                "p_adjusted": p,
                "ci": [difference - c_crit * se, difference + c_crit * se],
                "differs": abs(difference) / se >= c_crit if se > 0 else True,
            }
        )
    return out


def _compare(
    y: NDArray[np.float64],
    levels: list[str | None],
    order: tuple[str, ...],
    rows: NDArray[np.bool_],
    method: Any,
) -> list[dict[str, Any]]:
    present = [v for v in order if any(rows[r] and levels[r] == v for r in range(len(y)))]
    if len(present) < 2:
        return []
    masks = [np.array([rows[r] and levels[r] == v for r in range(len(y))]) for v in present]
    means = [float(y[m].mean()) for m in masks]
    counts = [int(m.sum()) for m in masks]
    out = []
    for entry in method(means, counts):
        i, j = entry.pop("i"), entry.pop("j")
        out.append(
            {"a": present[i], "b": present[j], "mean_a": means[i], "mean_b": means[j]} | entry
        )
    return out


def _check_controls(design: Design, controls: dict[str, str]) -> None:
    for name, level in controls.items():
        if name not in design.factors:
            raise AnalysisError(
                f"controls='{name}={level}' names a column that is not one of "
                f"factors={','.join(design.factors)!r}",
                parameter="controls",
            )
        levels = design.codings[design.factors.index(name)].levels
        if level not in levels:
            raise AnalysisError(
                f"controls='{name}={level}': {name}'s levels are {', '.join(levels)}",
                parameter="controls",
            )


def posthoc_rows(
    design: Design,
    y: NDArray[np.float64],
    ms_error: float,
    df_error: int,
    alpha: float,
    test: str,
    controls: dict[str, str] | None = None,
) -> list[PosthocComparison]:
    """Tukey's HSD or Dunnett's test (``test``) per factor, overall and within each slice.

    Every factor read as levels is compared, over all runs and within each
    level of every other such factor; continuous factors (one linear column)
    have no levels to compare.  ``controls`` names Dunnett's control level
    per factor (default: the first level in natural order).  Each row names
    its ``test`` and carries the error it used (``ms_error``, ``df_error``).

    Parameters
    ----------
    design : Design
        The coded design.
    y : ndarray, shape (N,)
        Response of each run.
    ms_error : float
        The whole model's residual mean square.
    df_error : int
        Its degrees of freedom.
    alpha : float
        The family-wise significance level.
    test : {"tukey", "dunnett"}
        The comparison.
    controls : dict of str to str or None
        Dunnett's control level per factor.

    Returns
    -------
    list of PosthocComparison
        One row per comparison: ``factor``, ``within`` (the slice), levels
        ``a`` and ``b`` with their means, and the figures of :func:`tukey_hsd`.

    Raises
    ------
    AnalysisError
        A control that is not a level of its factor.

    Examples
    --------
    >>> import csv
    >>> import numpy as np
    >>> from collabassess.analysis.design import code_design
    >>> with open("tests/fixtures/anova/plantgrowth.csv") as f:
    ...     runs = list(csv.DictReader(f))
    >>> y = np.array([float(r["weight"]) for r in runs])
    >>> design = code_design({"group": [r["group"] for r in runs]}, ["group"])
    >>> row = posthoc_rows(design, y, 10.49209 / 27, 27, 0.05, "tukey")[2]
    >>> row.a, row.b, round(row.p_adjusted, 5)
    ('trt1', 'trt2', 0.01201)
    """
    rng = np.random.default_rng(20)  # seeds Dunnett's quasi-Monte Carlo integrals
    controls = controls or {}
    _check_controls(design, controls)

    def method_for(name: str, order: tuple[str, ...]) -> tuple[Any, tuple[str, ...]]:
        if test == "tukey":
            return (lambda m, n: tukey_hsd(m, n, ms_error, df_error, alpha)), order
        control = controls.get(name, order[0])
        return (lambda m, n: dunnett(m, n, ms_error, df_error, alpha, rng)), (
            control,
            *[v for v in order if v != control],
        )

    factors = [j for j, c in enumerate(design.codings) if c.kind != CONTINUOUS]
    levels = {j: run_levels(design, j) for j in factors}
    everywhere = np.ones(len(y), dtype=bool)
    out: list[PosthocComparison] = []
    for j in factors:
        name = design.factors[j]
        method, order = method_for(name, design.codings[j].levels)
        slices: list[tuple[dict[str, str], NDArray[np.bool_]]] = [({}, everywhere)]
        for other in factors:
            if other != j:
                for value in design.codings[other].levels:
                    mask = np.array([v == value for v in levels[other]])
                    slices.append(({design.factors[other]: value}, mask))
        for within, rows in slices:
            for entry in _compare(y, levels[j], order, rows, method):
                out.append(
                    PosthocComparison(
                        test=test,
                        factor=name,
                        within=within,
                        **entry,
                        ms_error=ms_error,
                        df_error=df_error,
                    )
                )
    return out


def cell_table(
    design: Design, y: NDArray[np.float64], fitted: NDArray[np.float64]
) -> list[DesignCell]:
    """Per combination of factor values present: runs, observed mean and the model's fitted mean.

    Cells come in the natural order of their levels (centre points form a
    cell of their own).

    Parameters
    ----------
    design : Design
        The coded design.
    y : ndarray, shape (N,)
        Response of each run.
    fitted : ndarray, shape (N,)
        The model's fitted value of each run.

    Returns
    -------
    list of DesignCell
        Per cell: ``levels``, ``n``, ``mean`` and ``fitted``.

    Examples
    --------
    >>> import numpy as np
    >>> from collabassess.analysis.design import code_design
    >>> design = code_design({"m": ["2", "1", "2", "1"]}, ["m"])
    >>> y, fitted = np.array([5.0, 1.0, 7.0, 3.0]), np.array([6.0, 2.0, 6.0, 2.0])
    >>> for cell in cell_table(design, y, fitted):
    ...     print(cell)
    DesignCell(levels={'m': '1'}, n=2, mean=2.0, fitted=2.0)
    DesignCell(levels={'m': '2'}, n=2, mean=6.0, fitted=6.0)
    """
    groups: dict[tuple[str, ...], list[int]] = {}
    for r in range(len(y)):
        groups.setdefault(tuple(labels[r] for labels in design.labels), []).append(r)
    ranks = [c.levels for c in design.codings]
    order = sorted(
        groups,
        key=lambda cell: [
            (ranks[j].index(v) if v in ranks[j] else len(ranks[j]), natural_key(v))
            for j, v in enumerate(cell)
        ],
    )
    return [
        DesignCell(
            levels=dict(zip(design.factors, cell, strict=True)),
            n=len(groups[cell]),
            mean=float(y[groups[cell]].mean()),
            fitted=float(fitted[groups[cell]].mean()),
        )
        for cell in order
    ]
