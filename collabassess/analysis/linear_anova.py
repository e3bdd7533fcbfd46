"""Factorial ANOVA by least squares (statsmodels), for every design beyond the tidy 2^k.

The model is fitted with statsmodels' ``ols`` and tabled with ``anova_lm``:
two-level factors enter as coded columns (-1, +1; 0 at centre points), so
their coefficients are half-effects; factors with more levels enter as
categorical terms with sum-to-zero contrasts (what type III sums of squares
need).  What the design brings:

- **Blocks** (``block``): the block term enters first.  A term whose coded
  column is constant within every block cannot be told apart from the
  blocks: it is reported as confounded and left out.
- **Centre points**: a one-degree-of-freedom curvature term (1 at centre
  points, 0 elsewhere; its sum of squares is the pure-quadratic
  n_F n_C (ybar_F - ybar_C)^2 / (n_F + n_C)), and the residual split into pure
  error (between runs at identical settings) and lack of fit.
- **Regular fractions** 2^(k-p): the defining relation is the set of words
  whose coded product is constant over the runs; each term's alias chain is
  the term times every word.  One effect per chain is estimated (the
  lowest-order term names it); ``terms`` that alias each other are refused.
- **Unbalanced designs and missing runs**: least squares, with sums of squares
  of type 1 (sequential), 2 or 3 (adjusted, as Minitab's default); the result
  says which.
- **Unreplicated (saturated) designs**: no error degrees of freedom; effects
  are judged by Lenth's method instead of F.

Coefficients are reported in coded units and, for numeric factors, in natural
units (the coded polynomial with x = (value - midpoint) / half-range expanded).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from collabassess.analysis.anova import (
    LENTH_MIN_EFFECTS,
    all_terms,
    factorial_anova,
    lenth_if_enough,
    term_name,
    too_few_for_lenth,
    two_way_means,
)
from collabassess.analysis.design import CONTINUOUS, Design, natural_key
from collabassess.analysis.posthoc import cell_table, posthoc_rows
from collabassess.analysis.significance import check_alpha
from collabassess.exception import AnalysisError
from collabassess.results import (
    AnovaResult,
    AnovaTerm,
    ErrorRow,
    FactorCoding,
    PosthocComparison,
    SumOfSquares,
    TestedRow,
)

__all__ = [
    "alias_structure",
    "analyse_design",
    "balanced_two_level",
    "coding_table",
    "least_squares_anova",
    "natural_coefficients",
]

Term = tuple[str, ...]


def _product(design: Design, term: Term, rows: NDArray[np.bool_] | slice = slice(None)) -> Any:
    index = {f: j for j, f in enumerate(design.factors)}
    return np.prod(design.coded[rows][:, [index[f] for f in term]], axis=1)


def alias_structure(
    design: Design, terms: Sequence[Term]
) -> tuple[list[tuple[Term, int]], list[list[Term]]]:
    r"""The defining words (with their sign) and the alias chains of two-level ``terms``.

    A word is a term whose coded product :math:`\prod_{f \in W} x_f` is
    constant over the runs; each term's alias chain is the term times every
    word (factors in both cancel, :math:`x^2 = 1`).  Computed on the
    factorial runs (centre points left out).  A full factorial has no words
    and one-term chains.

    Parameters
    ----------
    design : Design
        The coded two-level design.
    terms : sequence of tuple of str
        The terms whose chains are wanted.

    Returns
    -------
    words : list of (tuple of str, int)
        The defining words and their sign (+1 or -1).
    chains : list of list of tuple of str
        One chain per term not already placed, lowest order first.

    Raises
    ------
    AnalysisError
        The runs are not a regular fraction (their number is not 2^k / 2^p, or
        the words found do not account for them).

    Examples
    --------
    The half fraction 2^(3-1) with C = AB: I = ABC, so A = BC, B = AC, C = AB.

    >>> from collabassess.analysis.design import code_design
    >>> half = code_design({"A": ["-", "+", "-", "+"], "B": ["-", "-", "+", "+"],
    ...                     "C": ["+", "-", "-", "+"]}, ["A", "B", "C"])
    >>> words, chains = alias_structure(half, [("A",), ("B",), ("C",)])
    >>> words
    [(('A', 'B', 'C'), 1)]
    >>> [[":".join(t) for t in chain] for chain in chains]
    [['A', 'B:C'], ['B', 'A:C'], ['C', 'A:B']]
    """
    rows = ~design.centre
    cells = {tuple(r) for r in design.coded[rows].tolist()}
    k = len(design.factors)
    words = []
    for term in all_terms(design.factors):
        column = _product(design, term, rows)
        if np.all(column == column[0]):
            words.append((term, int(column[0])))
    if len(cells) * (len(words) + 1) != 2**k:
        raise AnalysisError(
            f"the {len(cells)} distinct runs of the {k} two-level factors are neither a full "
            f"2^{k} factorial nor a regular fraction of it; add the missing runs, or fit "
            "fewer factors"
        )
    chains: list[list[Term]] = []
    placed: set[Term] = {w for w, _ in words}
    for term in terms:
        if term in placed:
            continue
        chain = [term] + [
            tuple(f for f in design.factors if (f in term) != (f in word)) for word, _ in words
        ]
        chain = sorted(set(chain), key=lambda t: (len(t), [design.factors.index(f) for f in t]))
        placed.update(chain)
        chains.append(chain)
    return words, chains


def _missing_cells(design: Design) -> list[str]:
    rows = ~design.centre
    seen = {tuple(r) for r in design.coded[rows].tolist()}
    missing = []
    for cell in itertools.product((-1.0, 1.0), repeat=len(design.factors)):
        if cell not in seen:
            missing.append(
                ", ".join(
                    f"{f}={c.levels[0] if v < 0 else c.levels[1]}"
                    for f, c, v in zip(design.factors, design.codings, cell, strict=True)
                )
            )
    return missing


def _estimable(design: Design, requested: Sequence[Term] | None) -> tuple[list[Term], str]:
    """The terms of an incomplete two-level design that least squares can estimate."""
    missing = _missing_cells(design)
    shown = "; ".join(missing[:3]) + (f"; ... ({len(missing)} in all)" if len(missing) > 3 else "")
    runs = len(design.coded)
    candidates = list(requested) if requested is not None else all_terms(design.factors)
    saturated: list[Term] = []  # the largest estimable set that leaves no error df
    for order in range(max(len(t) for t in candidates), 0, -1):
        terms = [t for t in candidates if len(t) <= order]
        columns = np.column_stack([np.ones(runs)] + [_product(design, t) for t in terms])
        full_rank = np.linalg.matrix_rank(columns) == columns.shape[1]
        if full_rank and (runs > columns.shape[1] or requested is not None):
            return terms, (
                f"incomplete design (0 runs at {shown}): terms up to order {order} fitted "
                "by least squares"
            )
        if full_rank and not saturated:
            saturated = terms
        if requested is not None:
            break
    if requested is not None:
        cannot = f"cannot estimate the terms given (terms={'+'.join(map(term_name, requested))!r})"
    elif saturated:
        names = ",".join(map(term_name, saturated))
        cannot = (
            f"can estimate {names} only with no run left over to judge them by "
            f"({runs} runs for {len(saturated) + 1} coefficients, the mean included; "
            f"terms={names!r} fits them so, judged by Lenth's method where there are "
            "enough effects)"
        )
    else:
        cannot = "cannot estimate even the main effects"
    raise AnalysisError(
        f"incomplete design: 0 runs at {shown}; the runs left {cannot}: add the missing runs "
        "or fit fewer terms"
    )


def _confounded(design: Design, term: Term, blocks: Sequence[str]) -> bool:
    column = _product(design, term)
    for block in set(blocks):
        mask = np.array([b == block for b in blocks])
        if not np.all(column[mask] == column[mask][0]):
            return False
    return True


def _names(design: Design) -> dict[str, str]:
    """Patsy-safe column names (factor names may have any characters)."""
    return {f: f"x{j}" for j, f in enumerate(design.factors)}


def _formula_term(design: Design, term: Term, names: dict[str, str]) -> str:
    parts = []
    for f in term:
        coding = design.codings[design.factors.index(f)]
        parts.append(names[f] if coding.column else f"C({names[f]}, Sum)")
    return ":".join(parts)


def _frame(design: Design, y: NDArray[np.float64], blocks: Sequence[str] | None) -> Any:
    import pandas as pd

    names = _names(design)
    data: dict[str, Any] = {"y": y, "curvature": design.centre.astype(float)}
    # Levels and blocks enter as neutral codes: a level written "nan" or "None" is a
    # level, and the formula library must not read it as missing.
    for j, coding in enumerate(design.codings):
        data[names[coding.name]] = (
            design.coded[:, j]
            if coding.column
            else [f"L{coding.levels.index(v)}" for v in design.labels[j]]
        )
    if blocks is not None:
        seen = list(dict.fromkeys(str(b) for b in blocks))
        data["block"] = [f"B{seen.index(str(b))}" for b in blocks]
    return pd.DataFrame(data)


def _check_cells(design: Design) -> None:
    """A general factorial with multi-level factors needs every combination of levels.

    Continuous factors (one linear column each) need no such grid.
    """
    rows = np.flatnonzero(~design.centre)
    grid = [j for j, c in enumerate(design.codings) if c.kind != CONTINUOUS]
    levels = [sorted({design.labels[j][r] for r in rows}, key=natural_key) for j in grid]
    seen = {tuple(design.labels[j][r] for j in grid) for r in rows}
    for cell in itertools.product(*levels):
        if cell not in seen:
            named = [design.factors[j] for j in grid]
            words = ", ".join(f"{f}={v}" for f, v in zip(named, cell, strict=True))
            raise AnalysisError(
                f"no run has {words} (0 runs in that cell): a general factorial with "
                "factors of more than two levels needs every combination"
            )


def _model_terms(
    design: Design,
    requested: Sequence[Term] | None,
    blocks: Sequence[str] | None,
) -> tuple[list[Term], list[str], list[str], list[list[str]], list[str]]:
    """(model terms, confounded, defining relation, alias chains, notes)."""
    notes: list[str] = []
    every = all_terms(design.factors)
    words: list[tuple[Term, int]] = []
    chains: list[list[Term]] = [[t] for t in every]
    if design.all_two_level:
        try:
            words, chains = alias_structure(design, every)
        except AnalysisError:
            # Neither complete nor a regular fraction (runs missing): least squares on
            # the terms the runs can estimate, highest orders dropped first.
            every, note = _estimable(design, requested)
            notes.append(note)
            chains = [[t] for t in every]
    else:
        _check_cells(design)
    confounded = (
        [t for t in every if design.all_two_level and _confounded(design, t, blocks)]
        if blocks is not None
        else []
    )
    representative = {t: chain[0] for chain in chains for t in chain}
    if requested is None:
        model = [chain[0] for chain in chains if chain[0] not in confounded]
    else:
        model = []
        for term in requested:
            if term in {w for w, _ in words}:
                raise AnalysisError(
                    f"{term_name(term)} is in the defining relation (aliased with the mean): "
                    "it cannot be estimated"
                )
            if term in confounded:
                raise AnalysisError(f"{term_name(term)} is confounded with the blocks")
            clash = [m for m in model if representative[m] == representative[term]]
            if clash:
                chain = next(c for c in chains if term in c)
                raise AnalysisError(
                    f"{term_name(clash[0])} and {term_name(term)} are aliased (the chain "
                    f"{' = '.join(term_name(t) for t in chain)}): keep one of them in terms='...'",
                    parameter="terms",
                )
            model.append(term)
    relation = [("-" if sign < 0 else "") + term_name(w) for w, sign in words]
    alias_text = [[term_name(t) for t in chain] for chain in chains if len(chain) > 1]
    if relation:
        notes.append(
            f"a 2^({len(design.factors)}-{int(math.log2(len(words) + 1))}) fraction with "
            f"I = {' = '.join(relation)}: each effect stands for its alias chain"
        )
    if confounded:
        notes.append(
            "confounded with blocks (not estimated): " + ", ".join(term_name(t) for t in confounded)
        )
    return model, [term_name(t) for t in confounded], relation, alias_text, notes


def _error_df(design: Design, model: Sequence[Term], blocks: Sequence[str] | None) -> int:
    runs = len(design.coded)
    df = runs - 1 - (len(set(blocks)) - 1 if blocks is not None else 0)
    df -= 1 if design.centre.any() else 0
    for term in model:
        df -= math.prod(
            1 if c.column else len(c.levels) - 1
            for c in (design.codings[design.factors.index(f)] for f in term)
        )
    return df


def _formula(pieces: Sequence[str]) -> str:
    return "y ~ " + " + ".join(pieces or ["1"])


def _fit(frame: Any, pieces: Sequence[str], ss_type: int) -> tuple[Any, Any]:
    import statsmodels.formula.api as smf
    from statsmodels.stats.anova import anova_lm

    fit = smf.ols(_formula(pieces), data=frame).fit()
    # Without error degrees of freedom the Wald tests behind types 2 and 3 do not
    # exist; the sequential sums of squares do (and equal them for orthogonal terms).
    if ss_type == 1 or fit.df_resid <= 0:
        return fit, _sequential(frame, pieces, fit)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        table = anova_lm(fit, typ=ss_type)
    return fit, table


def _sequential(frame: Any, pieces: Sequence[str], fit: Any) -> Any:
    """Type 1 sums of squares in the order of ``pieces``, whatever order the formula keeps.

    The formula library sorts a model's columns (categorical terms before
    numeric ones), so ``anova_lm(typ=1)`` would take them in its order.  Here
    each term's SS is RSS(the terms before it) - RSS(those and it), from
    nested least-squares fits in the order given; df is the rank it adds,
    F = (SS / df) / MS_E of the full model.
    """
    import pandas as pd
    import statsmodels.formula.api as smf
    from scipy import stats

    y = np.asarray(frame["y"], dtype=float)
    rss, df_resid = float(((y - y.mean()) ** 2).sum()), len(y) - 1
    ms_error = fit.ssr / fit.df_resid if fit.df_resid > 0 else math.nan
    rows = {}
    for j, piece in enumerate(pieces):
        nested = fit if j == len(pieces) - 1 else smf.ols(_formula(pieces[: j + 1]), frame).fit()
        ss, df = max(rss - float(nested.ssr), 0.0), round(df_resid - float(nested.df_resid))
        f_value = (ss / df) / ms_error if df > 0 and ms_error > 0 else math.nan
        p = float(stats.f.sf(f_value, df, fit.df_resid)) if math.isfinite(f_value) else math.nan
        rows[piece] = {"df": df, "sum_sq": ss, "F": f_value, "PR(>F)": p}
        rss, df_resid = float(nested.ssr), round(float(nested.df_resid))
    rows["Residual"] = {"df": fit.df_resid, "sum_sq": fit.ssr, "F": math.nan, "PR(>F)": math.nan}
    return pd.DataFrame.from_dict(rows, orient="index")


def _finite(value: Any) -> float | None:
    number = float(value)
    return number if math.isfinite(number) else None


def _pure_error(
    design: Design, y: NDArray[np.float64], blocks: Sequence[str] | None
) -> tuple[float, int]:
    keys = [
        (
            tuple(np.nan_to_num(design.coded[r], nan=0.0).tolist()),
            tuple(lab[r] for lab in design.labels),
            blocks[r] if blocks is not None else "",
        )
        for r in range(len(y))
    ]
    groups: dict[Any, list[int]] = {}
    for r, key in enumerate(keys):
        groups.setdefault(key, []).append(r)
    ss = sum(float(((y[rows] - y[rows].mean()) ** 2).sum()) for rows in groups.values())
    return ss, len(y) - len(groups)


def natural_coefficients(design: Design, coded: dict[Term, float]) -> dict[str, float] | None:
    r"""Expand the coded polynomial in natural units: x_f = (v_f - m_f) / h_f.

    Each coded term :math:`b_T \prod_{f \in T} x_f` becomes
    :math:`b_T \prod_{f \in T} (v_f - m_f) / h_f`, multiplied out and
    collected by the factors kept.

    Parameters
    ----------
    design : Design
        The coded design (midpoints m_f and half-ranges h_f).
    coded : dict of tuple of str to float
        Coefficients in coded units; ``()`` is the intercept.

    Returns
    -------
    dict of str to float or None
        Coefficients in natural units, the intercept as ``"Intercept"``; None
        when a factor of the model has no numeric levels (words).

    Examples
    --------
    A at 4 and 6 (m = 5, h = 1): 10 + 2 x = 10 + 2 (v - 5) = 0 + 2 v.

    >>> from collabassess.analysis.design import code_design
    >>> design = code_design({"A": ["4", "6", "4", "6"]}, ["A"])
    >>> natural_coefficients(design, {(): 10.0, ("A",): 2.0})
    {'Intercept': 0.0, 'A': 2.0}
    """
    codings = {c.name: c for c in design.codings}
    if not all(codings[f].numeric is not None for term in coded for f in term):
        return None
    natural: dict[Term, float] = {}
    for term, value in coded.items():
        for size in range(len(term) + 1):
            for kept in itertools.combinations(term, size):
                factor = value
                for f in term:
                    c = codings[f]
                    assert c.midpoint is not None and c.half_range is not None
                    factor *= 1 / c.half_range if f in kept else -c.midpoint / c.half_range
                natural[kept] = natural.get(kept, 0.0) + factor
    order = sorted(natural, key=lambda t: (len(t), [design.factors.index(f) for f in t]))
    return {(term_name(t) or "Intercept"): natural[t] for t in order}


def _term_row(
    design: Design,
    y: NDArray[np.float64],
    term: Term,
    row: Any,
    coefficient: float | None,
    ss_total: float,
    alpha: float,
    df_error: int,
) -> AnovaTerm:
    from scipy import stats

    two_level = all(design.codings[design.factors.index(f)].two_level for f in term)
    mean_on = mean_off = change = None
    if two_level:
        sign = _product(design, term)
        on, off = y[sign > 0], y[sign < 0]
        mean_on, mean_off = float(on.mean()), float(off.mean())
        change = 100 * (mean_on - mean_off) / mean_off if mean_off != 0 else None
    p = _finite(row["PR(>F)"])
    ss = float(row["sum_sq"])
    df = round(float(row["df"]))
    return AnovaTerm(
        term=term_name(term),
        df=df,
        sum_sq=ss,
        mean_sq=ss / df if df else math.nan,
        F=_finite(row["F"]),
        p=p,
        effect=2 * coefficient if coefficient is not None else None,
        percent_contribution=100 * ss / ss_total if ss_total > 0 else 0.0,
        mean_on=mean_on,
        mean_off=mean_off,
        percent_change=change,
        significant=(p <= alpha) if p is not None else None,
        f_critical=float(stats.f.ppf(1 - alpha, df, df_error)) if df > 0 < df_error else None,
    )


def _level_means(design: Design, y: NDArray[np.float64]) -> dict[str, dict[str, float]]:
    out = {}
    for j, coding in enumerate(design.codings):
        if coding.two_level:
            continue
        labels = np.array(design.labels[j])
        out[coding.name] = {level: float(y[labels == level].mean()) for level in coding.levels}
    return out


def coding_table(design: Design) -> dict[str, FactorCoding]:
    """How each factor was read: its levels, low and high, midpoint and half-range.

    Every factor has the same fields: ``low`` and ``high`` are None unless it has
    two levels, ``midpoint`` and ``half_range`` None unless its levels are numbers.

    Parameters
    ----------
    design : Design
        The coded design.

    Returns
    -------
    dict of str to FactorCoding
        Per factor: ``levels``, ``read_as``, ``kind``, ``low``, ``high``,
        ``midpoint``, ``half_range``.

    Examples
    --------
    >>> from collabassess.analysis.design import code_design
    >>> table = coding_table(code_design({"A": ["4", "6", "4", "6"]}, ["A"]))
    >>> table["A"].midpoint, table["A"].half_range, table["A"].kind
    (5.0, 1.0, 'two-level')
    """
    out = {}
    for c in design.codings:
        two = c.two_level
        out[c.name] = FactorCoding(
            levels=list(c.levels),
            read_as=c.how,
            kind=c.kind,
            low=c.levels[0] if two else None,
            high=c.levels[1] if two else None,
            midpoint=c.midpoint,
            half_range=c.half_range if c.midpoint is not None else None,
        )
    return out


def least_squares_anova(
    y: NDArray[np.float64],
    design: Design,
    *,
    response: str = "response",
    blocks: Sequence[str] | None = None,
    terms: Sequence[Term] | None = None,
    ss_type: int = 3,
    alpha: float = 0.05,
    posthoc: str | None = None,
    rounded_to: int | None = None,
    averaged_by: str | None = None,
    controls: dict[str, str] | None = None,
) -> AnovaResult:
    """ANOVA of any factorial design by least squares (see the module docstring).

    The model is fitted by statsmodels' ``ols``; a term's F is
    :math:`(SS_T / df_T) / (SS_E / df_E)` with :math:`SS_T` of type 1, 2 or 3.

    Parameters
    ----------
    y : ndarray, shape (N,)
        Response of each run.
    design : Design
        The coded factors (:func:`collabassess.analysis.design.code_design`).
    response : str, default "response"
        The response's name in the result.
    blocks : sequence of str, length N, or None
        Block of each run.
    terms : sequence of tuple of str, or None
        Model terms; default every estimable one (one per alias chain), the
        highest-order interaction pooled when nothing else is left for error.
    ss_type : {1, 2, 3}, default 3
        Type of sums of squares.
    alpha : float, default 0.05
        Significance level.
    posthoc : {"tukey", "dunnett"} or None
        Comparisons between the levels of every factor not read as continuous.
    rounded_to : int or None
        The decimals the response was rounded to (recorded).
    averaged_by : str or None
        The unit column subsamples were averaged over (recorded).
    controls : dict of str to str or None
        Dunnett's control level per factor.

    Returns
    -------
    AnovaResult
        The table, coefficients, coding, cells and, where they apply, the
        curvature, lack of fit, aliases and post-hoc rows.

    Raises
    ------
    AnalysisError
        Aliased terms asked for together, missing cells, or no error left.

    Examples
    --------
    R's ``summary(aov(breaks ~ wool + tension, data = warpbreaks))`` prints
    wool 450.7 (F 3.339, p 0.07361) and tension 2034.3 (F 7.537, p 0.00138)
    on 50 residual df:

    >>> import csv
    >>> import numpy as np
    >>> from collabassess.analysis.design import code_design
    >>> with open("tests/fixtures/anova/warpbreaks.csv") as f:
    ...     runs = list(csv.DictReader(f))
    >>> y = np.array([float(r["breaks"]) for r in runs])
    >>> design = code_design({c: [r[c] for r in runs] for c in ("wool", "tension")},
    ...                      ["wool", "tension"])
    >>> table = least_squares_anova(y, design, terms=[("wool",), ("tension",)])
    >>> [(t.term, round(t.sum_sq, 1), round(t.F, 3), round(t.p, 5)) for t in table.terms]
    [('wool', 450.7, 3.339, 0.07361), ('tension', 2034.3, 7.537, 0.00138)]
    >>> table.error.df
    50
    """
    if ss_type not in (1, 2, 3):
        raise AnalysisError(f"ss_type={ss_type} must be 1, 2 or 3", parameter="ss_type")
    check_alpha(alpha)
    if posthoc not in (None, "tukey", "dunnett"):
        raise AnalysisError(
            f"posthoc={posthoc!r}: the post-hoc tests are tukey and dunnett", parameter="posthoc"
        )
    y = np.asarray(y, dtype=float)
    model, confounded, relation, aliases, notes = _model_terms(design, terms, blocks)
    _refuse_blocks_of_everything(model, confounded, blocks)
    model, pooled = _pool_if_saturated(design, model, blocks, terms is None and not relation)
    names = _names(design)
    pieces = (["C(block, Sum)"] if blocks is not None else []) + [
        _formula_term(design, t, names) for t in model
    ]
    pieces += ["curvature"] if design.centre.any() else []
    frame = _frame(design, y, blocks)
    fit, table = _fit(frame, pieces, ss_type)
    if len(fit.fittedvalues) != len(y):  # the formula library dropped a row it read as missing
        raise AnalysisError("a factor value was read as missing: rename that level")
    ss_total = float(((y - y.mean()) ** 2).sum())
    df_error = round(float(fit.df_resid))
    ss_error = float(fit.ssr) if df_error > 0 else 0.0
    ms_error = ss_error / df_error if df_error > 0 else None
    coefficients, rows = _table_rows(design, y, model, fit, table, alpha, notes)
    notes += _opposite_signs(rows)
    result = _assemble(
        design,
        y,
        fit,
        table,
        rows,
        coefficients,
        blocks,
        response=response,
        alpha=alpha,
        df_error=df_error,
        ss_error=ss_error,
        ms_error=ms_error,
        ss_total=ss_total,
        ss_type=ss_type,
    )
    effects = {r.term: r.effect for r in rows if r.effect is not None}
    # One verdict per term: Lenth only where there is no error to test against.
    lenth = lenth_if_enough(effects, alpha, []) if effects and df_error <= 0 else None
    comparisons = _posthoc(design, y, ms_error, df_error, alpha, posthoc, notes, controls)
    return AnovaResult(
        **{
            **result,
            "pooled": pooled,
            "confounded": confounded,
            "defining_relation": relation,
            "aliases": aliases,
            "notes": design.notes + notes,
            "lenth": lenth,
            "posthoc": comparisons,
            "rounded_to": rounded_to,
            "averaged_by": averaged_by,
        }
    )


def _table_rows(
    design: Design,
    y: NDArray[np.float64],
    model: list[Term],
    fit: Any,
    table: Any,
    alpha: float,
    notes: list[str],
) -> tuple[dict[Term, float], list[AnovaTerm]]:
    """The coded coefficients of the column terms and one table row per model term."""
    names = _names(design)
    ss_total = float(((y - y.mean()) ** 2).sum())
    df_error = round(float(fit.df_resid))
    coefficients = {
        t: float(fit.params[_formula_term(design, t, names)])
        for t in model
        if all(design.codings[design.factors.index(f)].column for f in t)
    }
    rows = [
        _term_row(
            design,
            y,
            t,
            table.loc[_formula_term(design, t, names)],
            coefficients.get(t),
            ss_total,
            alpha,
            df_error,
        )
        for t in model
    ]
    if df_error <= 0:
        rows = [dataclasses.replace(r, F=None, p=None, significant=None) for r in rows]
        count = sum(1 for r in rows if r.effect is not None)
        notes.append(
            "no degrees of freedom left for error: "
            + (
                "effects are judged by Lenth's method"
                if count >= LENTH_MIN_EFFECTS
                else too_few_for_lenth(count)
            )
        )
    return coefficients, rows


def _refuse_blocks_of_everything(
    model: list[Term], confounded: list[str], blocks: Sequence[str] | None
) -> None:
    """Refuse blocks that leave no term to fit (every effect confounded with them)."""
    if model or not confounded:
        return
    assert blocks is not None  # only blocks confound
    raise AnalysisError(
        f"every effect is confounded with the blocks ({len(set(blocks))} blocks for "
        f"{len(blocks)} runs: each factor's level is the same throughout every block), "
        "so nothing can be estimated; a block groups runs made under one condition (a "
        "day, a batch, an operator) across the factors' levels: give such a column, or "
        "no blocks",
        parameter="block",
    )


def _pool_if_saturated(
    design: Design, model: list[Term], blocks: Sequence[str] | None, may_pool: bool
) -> tuple[list[Term], list[str]]:
    """Unreplicated: the interactions of the highest order left become the error."""
    if not may_pool or _error_df(design, model, blocks) > 0:
        return model, []
    order = max(len(t) for t in model)
    pooled = [term_name(t) for t in model if len(t) == order]
    return [t for t in model if len(t) < order], pooled


def _posthoc(
    design: Design,
    y: NDArray[np.float64],
    ms_error: float | None,
    df_error: int,
    alpha: float,
    posthoc: str | None,
    notes: list[str],
    controls: dict[str, str] | None,
) -> list[PosthocComparison]:
    if posthoc is None:
        return []
    if ms_error is None or ms_error <= 0:
        notes.append(f"{posthoc} needs an error term with a positive mean square: none here")
        return []
    return posthoc_rows(design, y, ms_error, df_error, alpha, posthoc, controls)


def _lack_of_fit(
    design: Design,
    y: NDArray[np.float64],
    blocks: Sequence[str] | None,
    *,
    df_error: int,
    ss_error: float,
) -> tuple[TestedRow | None, SumOfSquares | None]:
    """The lack-of-fit test and the pure error it is measured against (None where undefined).

    The residual sum of squares splits into pure error (replicates of one cell) and lack of
    fit, ``SS_lack = SS_error - SS_pure`` on ``df_error - df_pure`` degrees of freedom, tested
    by ``F = (SS_lack / df_lack) / (SS_pure / df_pure)``; it exists only when both parts have
    degrees of freedom.
    """
    from scipy import stats

    pure_ss, pure_df = _pure_error(design, y, blocks)
    pure = SumOfSquares(df=pure_df, sum_sq=pure_ss) if pure_df > 0 else None
    if not 0 < pure_df < df_error:
        return None, pure
    lack_ss, lack_df = max(ss_error - pure_ss, 0.0), df_error - pure_df
    f_lack = (lack_ss / lack_df) / (pure_ss / pure_df) if pure_ss > 0 else None
    lack = TestedRow(
        df=lack_df,
        sum_sq=lack_ss,
        F=f_lack,
        p=float(stats.f.sf(f_lack, lack_df, pure_df)) if f_lack is not None else None,
    )
    return lack, pure


def _method(ss_type: int) -> str:
    """How the table was computed, in words, for the report."""
    if ss_type == 1:
        return (
            "least squares (statsmodels ols; type 1 sums of squares from nested fits in the "
            "order given)"
        )
    return f"least squares (statsmodels ols + anova_lm, type {ss_type} sums of squares)"


def _assemble(
    design: Design,
    y: NDArray[np.float64],
    fit: Any,
    table: Any,
    rows: list[AnovaTerm],
    coefficients: dict[Term, float],
    blocks: Sequence[str] | None,
    *,
    response: str,
    alpha: float,
    df_error: int,
    ss_error: float,
    ms_error: float | None,
    ss_total: float,
    ss_type: int,
) -> dict[str, Any]:
    from scipy import stats

    def special(name: str) -> TestedRow:
        row = table.loc[name]
        return TestedRow(
            df=round(float(row["df"])),
            sum_sq=float(row["sum_sq"]),
            F=_finite(row["F"]),
            p=_finite(row["PR(>F)"]),
        )

    lack, pure = _lack_of_fit(design, y, blocks, df_error=df_error, ss_error=ss_error)
    intercept = float(fit.params["Intercept"])
    coded_coefficients = {"Intercept": intercept} | {
        term_name(t): v for t, v in coefficients.items()
    }
    cells = len({tuple(lab[r] for lab in design.labels) for r in np.flatnonzero(~design.centre)})
    return {
        "response": response,
        "factors": list(design.factors),
        "replicates": round(int((~design.centre).sum()) / max(cells, 1)),
        "runs": len(y),
        "terms": rows,
        "error": ErrorRow(df=df_error, sum_sq=ss_error, mean_sq=ms_error),
        "total": SumOfSquares(df=len(y) - 1, sum_sq=ss_total),
        "alpha": alpha,
        "f_critical": float(stats.f.ppf(1 - alpha, 1, df_error)) if df_error > 0 else None,
        "error_source": "residual" if df_error > 0 else "none (saturated design)",
        "method": _method(ss_type),
        "ss_type": ss_type,
        "block": special("C(block, Sum)") if blocks is not None else None,
        "curvature": special("curvature") if design.centre.any() else None,
        "lack_of_fit": lack,
        "pure_error": pure,
        "coefficients": coded_coefficients,
        "natural_coefficients": natural_coefficients(design, {(): intercept} | dict(coefficients))
        if coefficients and len(coefficients) == len(rows)
        else None,
        "coding": coding_table(design),
        "level_means": _level_means(design, y),
        "centre_points": int(design.centre.sum()),
        "cells": cell_table(design, y, np.asarray(fit.fittedvalues, dtype=float)),
        "fitted": [float(v) for v in fit.fittedvalues],
        "residuals": [float(v) for v in fit.resid],
        "two_way_means": two_way_means(y, np.nan_to_num(design.coded, nan=0.0), design.factors),
    }


def _opposite_signs(rows: Sequence[AnovaTerm]) -> list[str]:
    """A note where an effect and the raw change of the means point opposite ways."""
    opposite = [
        r.term
        for r in rows
        if r.effect is not None
        and r.mean_on is not None
        and r.mean_off is not None
        and r.effect * (r.mean_on - r.mean_off) < 0
    ]
    if not opposite:
        return []
    return [
        f"{', '.join(opposite)}: the effect (twice the coded coefficient, adjusted for the "
        "other terms) and the change of the raw means on vs off differ in sign; in an "
        "unbalanced design the raw means also carry the other factors' imbalance"
    ]


def analyse_design(
    y: NDArray[np.float64],
    design: Design,
    *,
    response: str = "response",
    blocks: Sequence[str] | None = None,
    terms: Sequence[Term] | None = None,
    ss_type: int = 3,
    alpha: float = 0.05,
    posthoc: str | None = None,
    rounded_to: int | None = None,
    controls: dict[str, str] | None = None,
) -> AnovaResult:
    """The ANOVA of a coded design, by the method that fits it.

    A balanced, complete 2^k design (no blocks, no centre points, no post-hoc
    asked) by orthogonal contrasts
    (:func:`collabassess.analysis.anova.factorial_anova`); every other by
    least squares (:func:`least_squares_anova`).  Both carry the coding,
    the notes on how each factor was read and the table of cells.  For the
    contrasts, a coded coefficient is half the effect.

    Parameters
    ----------
    y : ndarray, shape (N,)
        Response of each run (finite).
    design : Design
        The coded factors.
    response, blocks, terms, ss_type, alpha, posthoc, rounded_to, controls
        As :func:`least_squares_anova` takes them.

    Returns
    -------
    AnovaResult
        The table, by contrasts or by least squares (``method`` says which).

    Raises
    ------
    AnalysisError
        A run without a finite response, or as the method raises.

    Examples
    --------
    The 2^2 of :func:`collabassess.stats.anova`: effect of A 10.5, so its
    coded coefficient is 5.25 and the intercept the mean 28.25:

    >>> import numpy as np
    >>> from collabassess.analysis.design import code_design
    >>> design = code_design({"A": ["0", "1", "0", "1"], "B": ["0", "0", "1", "1"]}, ["A", "B"])
    >>> table = analyse_design(np.array([28.0, 36.0, 18.0, 31.0]), design, terms=[("A",), ("B",)])
    >>> table.method, table.coefficients
    ('contrasts', {'Intercept': 28.25, 'A': 5.25, 'B': -3.75})
    """
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)):
        run = int(np.flatnonzero(~np.isfinite(y))[0])
        raise AnalysisError(f"run {run}: the response is {y[run]}; every run needs a value")
    if blocks is not None or posthoc is not None or not balanced_two_level(design):
        return least_squares_anova(
            y,
            design,
            response=response,
            blocks=blocks,
            terms=terms,
            ss_type=ss_type,
            alpha=alpha,
            posthoc=posthoc,
            rounded_to=rounded_to,
            controls=controls,
        )
    y = np.asarray(y, dtype=float)
    result = factorial_anova(
        y,
        design.coded > 0,
        design.factors,
        response=response,
        terms=terms,
        alpha=alpha,
        rounded_to=rounded_to,
    )
    half_effects = {tuple(t.term.split(":")): (t.effect or 0.0) / 2 for t in result.terms}
    return dataclasses.replace(
        result,
        notes=design.notes + result.notes,
        coding=coding_table(design),
        coefficients={"Intercept": float(y.mean())}
        | {term_name(t): v for t, v in half_effects.items()},
        natural_coefficients=natural_coefficients(design, {(): float(y.mean())} | half_effects),
        cells=cell_table(design, y, np.asarray(result.fitted, dtype=float)),
    )


def balanced_two_level(design: Design) -> bool:
    """Whether ``design`` is a complete 2^k with equal replicates and no centre points.

    Such a design is analysed by orthogonal contrasts
    (:func:`analyse_design`); any other by least squares.

    Parameters
    ----------
    design : Design
        The coded factors.

    Returns
    -------
    bool
        Every factor two-level, every one of the 2^k cells holding the same
        number (> 0) of runs, and no run at the centre.

    Examples
    --------
    >>> from collabassess.analysis.design import code_design
    >>> balanced_two_level(code_design({"A": ["0", "1", "0", "1"]}, ["A"]))
    True
    >>> balanced_two_level(code_design({"A": ["0", "1", "1"]}, ["A"]))
    False
    """
    if not design.all_two_level or design.centre.any():
        return False
    cells = ((design.coded > 0) @ (1 << np.arange(len(design.factors) - 1, -1, -1))).astype(int)
    counts = np.bincount(cells, minlength=1 << len(design.factors))
    return bool(counts.min() > 0 and counts.min() == counts.max())
