"""ANOVA of 2^k factorial designs by orthogonal contrasts.

With factors coded x = -1 (off) / +1 (on), n replicates per cell and N = n 2^k
runs, a term T (a main effect or an interaction) has

    contrast_T = sum_runs y * prod_{f in T} x_f
    effect_T   = contrast_T / (n 2^(k-1))
    SS_T       = contrast_T^2 / (n 2^k)            (1 degree of freedom)

Terms left out of the model are pooled into the error together with the
pure replication error: SS_E = SS_total - sum of model SS_T,
df_E = N - 1 - (model terms).  An unreplicated design has no pure error, so by
default its highest-order interaction is pooled (the thesis pools the
three-way term of its 2^3).  F0 = SS_T / MS_E; p = P(F(1, df_E) > F0).
For balanced complete 2^k designs these equal type I, II and III sums of squares.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from decimal import ROUND_HALF_UP, Decimal

import numpy as np

from collabassess.analysis.significance import check_alpha
from collabassess.exception import AnalysisError
from collabassess.results import (
    AnovaResult,
    AnovaTerm,
    ErrorRow,
    LenthEffect,
    LenthSummary,
    SumOfSquares,
)

__all__ = [
    "LENTH_MIN_EFFECTS",
    "all_terms",
    "factorial_anova",
    "lenth_if_enough",
    "lenth_summary",
    "parse_terms",
    "round_half_up",
    "term_name",
    "too_few_for_lenth",
    "two_way_means",
]


def term_name(factors: Sequence[str]) -> str:
    """The name of a model term: its factors joined by ``:``.

    Parameters
    ----------
    factors : sequence of str
        The term's factors.

    Returns
    -------
    str
        ``"SA:SB"`` for ``("SA", "SB")``.

    Examples
    --------
    >>> term_name(("SA", "SB")), term_name(("SC",))
    ('SA:SB', 'SC')
    """
    return ":".join(factors)


def all_terms(factors: Sequence[str]) -> list[tuple[str, ...]]:
    """Main effects first, then two-way, three-way ... interactions, in factor order.

    Parameters
    ----------
    factors : sequence of str
        The k factors.

    Returns
    -------
    list of tuple of str
        The :math:`2^k - 1` terms.

    Examples
    --------
    >>> all_terms(["A", "B", "C"])
    [('A',), ('B',), ('C',), ('A', 'B'), ('A', 'C'), ('B', 'C'), ('A', 'B', 'C')]
    """
    return [
        combo
        for order in range(1, len(factors) + 1)
        for combo in itertools.combinations(factors, order)
    ]


def round_half_up(value: float, digits: int) -> float:
    """Round as a person rounds the printed number (0.0315 -> 0.032 at 3 digits).

    The decimal text of the float is rounded half away from zero, so a value
    printed as 2.675 rounds to 2.68 (Python's ``round`` sees the binary
    2.67499... and gives 2.67).

    Parameters
    ----------
    value : float
        The number.
    digits : int
        Decimals to keep.

    Returns
    -------
    float
        The rounded number.

    Examples
    --------
    >>> round_half_up(2.675, 2), round(2.675, 2)
    (2.68, 2.67)
    """
    quantum = Decimal(1).scaleb(-digits)
    return float(Decimal(repr(float(value))).quantize(quantum, rounding=ROUND_HALF_UP))


def parse_terms(text: str, factors: Sequence[str]) -> list[tuple[str, ...]]:
    """Model terms from text such as ``SA,SB,SA:SB`` (``*`` works as ``:``), in factor order.

    Parameters
    ----------
    text : str
        Comma-separated terms.
    factors : sequence of str
        The design's factors.

    Returns
    -------
    list of tuple of str
        Each term's factors, in the order of ``factors``.

    Raises
    ------
    AnalysisError
        An unknown factor, a factor named twice in one term, or no term at
        all; ``parameter`` is ``"terms"``.

    Examples
    --------
    >>> parse_terms("B*A,A", ["A", "B"])
    [('A', 'B'), ('A',)]
    """
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        names = tuple(n.strip() for n in part.replace("*", ":").split(":"))
        unknown = [n for n in names if n not in factors]
        if unknown:
            raise AnalysisError(
                f"terms={text!r} names {unknown[0]!r}, which is not one of the factors "
                f"{', '.join(factors)}",
                parameter="terms",
            )
        if len(set(names)) != len(names):
            raise AnalysisError(
                f"terms={text!r} repeats a factor in the term {part!r}; name each factor "
                "of a term once",
                parameter="terms",
            )
        ordered = tuple(f for f in factors if f in names)
        if ordered not in out:
            out.append(ordered)
    if not out:
        raise AnalysisError(f"terms={text!r} names no term", parameter="terms")
    return out


def factorial_anova(
    y: np.ndarray,
    levels: np.ndarray,
    factors: Sequence[str],
    *,
    response: str = "response",
    terms: Sequence[tuple[str, ...]] | None = None,
    alpha: float = 0.05,
    rounded_to: int | None = None,
) -> AnovaResult:
    r"""ANOVA of a balanced, complete 2^k design.

    With x = -1 / +1 and n replicates per cell (N = n 2^k runs), a term T has
    :math:`C_T = \sum_i y_i \prod_{f \in T} x_{if}`, effect
    :math:`C_T / (n 2^{k-1})` and :math:`SS_T = C_T^2 / (n 2^k)` on 1 df;
    terms left out are pooled into the error,
    :math:`SS_E = SS_{total} - \sum_T SS_T`; :math:`F_0 = SS_T / MS_E` and
    :math:`p = P(F_{1, df_E} > F_0)`.

    Parameters
    ----------
    y : ndarray, shape (N,)
        Response of each run.
    levels : ndarray of bool, shape (N, k)
        Factor levels of each run, True = on (+1).
    factors : sequence of str
        The k factor names.
    response : str, default "response"
        The response's name in the result.
    terms : sequence of tuple of str, or None
        The model; default all terms (replicated) or all but the k-way
        interaction (unreplicated).
    alpha : float, default 0.05
        Significance level of the F tests.
    rounded_to : int or None
        The decimals the response was rounded to (recorded in the result).

    Returns
    -------
    AnovaResult
        One row per model term, the error and the total.

    Raises
    ------
    AnalysisError
        The design is not a balanced, complete 2^k, or alpha is not in (0, 1).

    Examples
    --------
    The same table as statsmodels' ``anova_lm`` of ``y ~ A + B`` (F = 110.25 /
    6.25 = 17.64, p = 0.148806):

    >>> import numpy as np
    >>> y = np.array([28.0, 36.0, 18.0, 31.0])
    >>> levels = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=bool)
    >>> table = factorial_anova(y, levels, ["A", "B"], terms=[("A",), ("B",)])
    >>> a = table.terms[0]
    >>> a.effect, a.sum_sq, a.F, round(a.p, 6)
    (10.5, 110.25, 17.64, 0.148806)
    >>> from scipy import stats
    >>> round(float(stats.f.sf(110.25 / 6.25, 1, 1)), 6)
    0.148806
    """
    check_alpha(alpha)
    y = np.asarray(y, dtype=float)
    levels = np.asarray(levels, dtype=bool)
    n = _replicates(y, levels, factors)
    every = all_terms(factors)
    model = _model(every, n, terms)
    pooled = [term_name(t) for t in every if t not in model]
    contrasts = _contrasts(y, levels, factors)
    effects_all = {t: c / (n * 2 ** (len(factors) - 1)) for t, (c, _) in contrasts.items()}
    ss_total = float(((y - y.mean()) ** 2).sum())
    in_model = [t for t in every if t in model]  # table order: main effects, then interactions
    ss_model = sum(contrasts[t][0] ** 2 / (n * 2 ** len(factors)) for t in in_model)
    df_error = len(y) - 1 - len(model)
    ss_error = max(ss_total - ss_model, 0.0)
    notes = _error_notes(n, pooled)
    zero_error = _zero_error(ss_error, ss_total, notes, n)
    # df_E >= 1 always: an unreplicated model must leave a term out (refused in
    # _model), and n >= 2 replicates leave at least 2^k degrees of freedom.
    ms_error = ss_error / df_error
    table = [
        _term(
            y,
            term,
            contrasts[term],
            effects_all[term],
            n,
            len(factors),
            ss_total,
            None if zero_error else ms_error,
            df_error,
            alpha,
        )
        for term in in_model
    ]
    fitted = _fitted(y, {t: (effects_all[t], contrasts[t][1]) for t in in_model})
    # Unreplicated, a 2^k design (k >= 2: one factor alone is refused) has 2^k - 1 >= 3
    # effects, as many as Lenth's method needs.
    lenth = (
        lenth_summary({term_name(t): e for t, e in effects_all.items()}, alpha) if n == 1 else None
    )
    return AnovaResult(
        fitted=[float(v) for v in fitted],
        residuals=[float(v) for v in y - fitted],
        two_way_means=two_way_means(y, np.where(levels, 1.0, -1.0), factors),
        response=response,
        factors=list(factors),
        replicates=n,
        runs=len(y),
        terms=table,
        error=ErrorRow(df=df_error, sum_sq=ss_error, mean_sq=ms_error),
        total=SumOfSquares(df=len(y) - 1, sum_sq=ss_total),
        alpha=alpha,
        f_critical=_f_quantile(1 - alpha, df_error),
        pooled=pooled,
        error_source=_error_source(n, pooled),
        lenth=lenth,
        notes=notes,
        rounded_to=rounded_to,
    )


def _fitted(
    y: np.ndarray, effect_and_sign: Mapping[tuple[str, ...], tuple[float, np.ndarray]]
) -> np.ndarray:
    """The model's fitted value per run: ybar + sum of effect / 2 * (+-1 of the term)."""
    return float(y.mean()) + sum(e / 2 * sign for e, sign in effect_and_sign.values()) * np.ones(
        len(y)
    )


def _error_source(n: int, pooled: list[str]) -> str:
    """What the error row is: pooled interactions (unreplicated) or the residual."""
    return "pooled interactions" if n == 1 else "residual" + (" + pooled terms" if pooled else "")


def _zero_error(ss_error: float, ss_total: float, notes: list[str], replicates: int) -> bool:
    """Whether SS_E is zero against SS_T (then F and p are undefined: noted).

    Unreplicated, the error is the pooled terms (which then fit exactly);
    replicated, it is the spread of the replicates (which then agree exactly).
    """
    zero = ss_error <= 1e-12 * max(ss_total, np.finfo(float).tiny)
    if zero and replicates == 1:
        notes.append(
            "the error sum of squares is zero: F and p are undefined (the pooled "
            "terms fit exactly); judge the effects by size or Lenth's margin"
        )
    elif zero:
        notes.append(
            "the error sum of squares is zero: F and p are undefined (the replicates of "
            "every run agree exactly, so there is no spread to test the effects against); "
            "judge the effects by size"
        )
    return zero


def _model(
    every: list[tuple[str, ...]], n: int, terms: Sequence[tuple[str, ...]] | None
) -> list[tuple[str, ...]]:
    """The model's terms; an unreplicated model of every term, or of none, is refused.

    By default every term when replicated, all but the k-way interaction when
    not (it is the error), which leaves no term at all for one factor.
    """
    model = (every if n > 1 else every[:-1]) if terms is None else list(terms)
    if not model:  # 2^1 with one run per level: the one effect is all the variation
        raise AnalysisError(
            "one run per level of a single factor leaves nothing to test: its one effect "
            "is all the variation there is, with no error to test it against; replicate "
            "the runs (two or more per level)"
        )
    if n == 1 and len(model) >= len(every):
        raise AnalysisError(
            "an unreplicated design has no degrees of freedom left for error "
            "with every term in the model: leave at least one term out of terms='...' "
            "(it is pooled as error)",
            parameter="terms",
        )
    return model


def _replicates(y: np.ndarray, levels: np.ndarray, factors: Sequence[str]) -> int:
    """The replicates per cell of a complete, balanced 2^k design; refuse any other."""
    k = len(factors)
    if k == 0:
        raise AnalysisError("name at least one factor")
    if levels.shape != (len(y), k):
        raise AnalysisError(f"levels must have shape ({len(y)}, {k}), got {levels.shape}")
    for j, name in enumerate(factors):
        if levels[:, j].all() or not levels[:, j].any():
            raise AnalysisError(
                f"factor {name!r} takes only one level in the data: a 2^k "
                "design needs both on and off"
            )
    cells = levels @ (1 << np.arange(k - 1, -1, -1))
    counts = np.bincount(cells, minlength=1 << k)
    if counts.min() == 0:
        missing = int(np.flatnonzero(counts == 0)[0])
        raise AnalysisError(
            f"incomplete design: no run has {_cell_words(missing, factors)}; "
            f"a 2^{k} factorial needs every combination"
        )
    if counts.min() != counts.max():
        raise AnalysisError(
            f"unbalanced design: cells have between {counts.min()} and "
            f"{counts.max()} runs; this analysis needs the same number of "
            "replicates in every cell (type I/II/III sums of squares differ "
            "otherwise)"
        )
    return int(counts[0])


def _contrasts(
    y: np.ndarray, levels: np.ndarray, factors: Sequence[str]
) -> dict[tuple[str, ...], tuple[float, np.ndarray]]:
    """Per term: its contrast sum(y * sign) and the sign column of the runs."""
    x = np.where(levels, 1.0, -1.0)
    index = {f: j for j, f in enumerate(factors)}
    out = {}
    for term in all_terms(factors):
        sign = np.prod(x[:, [index[f] for f in term]], axis=1)
        out[term] = (float((y * sign).sum()), sign)
    return out


def _error_notes(replicates: int, pooled: list[str]) -> list[str]:
    if replicates == 1:
        return [
            "unreplicated design: the error term is the pooled "
            + ", ".join(pooled)  # never empty: an unreplicated model must leave a term out
            + " (no pure error)"
        ]
    if pooled:
        return [f"replicated design: residual error plus the pooled {', '.join(pooled)}"]
    return []


def _f_quantile(level: float, df_error: int) -> float:
    from scipy import stats

    return float(stats.f.ppf(level, 1, df_error))


def _term(
    y: np.ndarray,
    term: tuple[str, ...],
    contrast: tuple[float, np.ndarray],
    effect: float,
    n: int,
    k: int,
    ss_total: float,
    ms_error: float | None,
    df_error: int,
    alpha: float,
) -> AnovaTerm:
    """One row of the table: SS = contrast^2 / (n 2^k), F0 = SS / MS_E on (1, df_E)."""
    from scipy import stats

    value, sign = contrast
    ss = value**2 / (n * 2**k)
    on, off = float(y[sign > 0].mean()), float(y[sign < 0].mean())
    f_value = p_value = None
    significant = None
    if ms_error is not None:
        f_value = ss / ms_error
        p_value = float(stats.f.sf(f_value, 1, df_error))
        significant = p_value <= alpha
    return AnovaTerm(
        term=term_name(term),
        df=1,
        sum_sq=ss,
        mean_sq=ss,
        F=f_value,
        p=p_value,
        effect=effect,
        percent_contribution=100 * ss / ss_total if ss_total > 0 else 0.0,
        mean_on=on,
        mean_off=off,
        percent_change=100 * (on - off) / off if off != 0 else None,
        significant=significant,
        f_critical=_f_quantile(1 - alpha, df_error),
    )


def _cell_words(cell: int, factors: Sequence[str]) -> str:
    k = len(factors)
    return ", ".join(
        f"{f}={'on' if cell >> (k - 1 - j) & 1 else 'off'}" for j, f in enumerate(factors)
    )


def two_way_means(
    y: np.ndarray, coded: np.ndarray, factors: Sequence[str]
) -> dict[str, dict[str, float]]:
    """Per pair of two-level factors, the mean response at each of the four level pairs.

    Pairs that lack one of the four cells are left out.

    Parameters
    ----------
    y : ndarray, shape (N,)
        Response of each run.
    coded : ndarray, shape (N, k)
        -1 / +1 per factor (other values, such as centre points, are left out).
    factors : sequence of str
        The k factor names.

    Returns
    -------
    dict of str to dict of str to float
        ``{"A:B": {"low,low": mean, "low,high": ..., ...}}``.

    Examples
    --------
    >>> import numpy as np
    >>> coded = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], dtype=float)
    >>> two_way_means(np.array([28.0, 36.0, 18.0, 31.0]), coded, ["A", "B"])["A:B"]["high,low"]
    36.0
    """
    out = {}
    for i, j in itertools.combinations(range(len(factors)), 2):
        cells = {}
        for a, b in itertools.product((-1.0, 1.0), repeat=2):
            mask = (coded[:, i] == a) & (coded[:, j] == b)
            if mask.any():
                cells[f"{'high' if a > 0 else 'low'},{'high' if b > 0 else 'low'}"] = float(
                    y[mask].mean()
                )
        if len(cells) == 4:
            out[f"{factors[i]}:{factors[j]}"] = cells
    return out


#: Lenth's reference t has m/3 degrees of freedom: fewer than 3 effects leave less than one.
LENTH_MIN_EFFECTS = 3


def too_few_for_lenth(count: int) -> str:
    """The note where the effects are too few for Lenth's method.

    Parameters
    ----------
    count : int
        How many effects there are.

    Returns
    -------
    str
        The note, with the fix.

    Examples
    --------
    >>> too_few_for_lenth(2).split(" (")[0]
    "2 effect(s) are too few for Lenth's method"
    """
    return (
        f"{count} effect(s) are too few for Lenth's method (it needs {LENTH_MIN_EFFECTS}: "
        "its reference t has m/3 degrees of freedom), so the effects are not judged: "
        "add runs"
    )


def lenth_if_enough(
    effects: Mapping[str, float], alpha: float, notes: list[str]
) -> LenthSummary | None:
    """:func:`lenth_summary` of at least LENTH_MIN_EFFECTS effects; else None, and a note.

    Parameters
    ----------
    effects : mapping of str to float
        The effects by term.
    alpha : float
        Significance level.
    notes : list of str
        Where the note is appended when the effects are too few.

    Returns
    -------
    LenthSummary or None
        Lenth's summary, or None for fewer than LENTH_MIN_EFFECTS effects.

    Examples
    --------
    >>> notes = []
    >>> lenth_if_enough({"A": 1.0}, 0.05, notes) is None, len(notes)
    (True, 1)
    """
    if len(effects) >= LENTH_MIN_EFFECTS:
        return lenth_summary(effects, alpha)
    notes.append(too_few_for_lenth(len(effects)))
    return None


def lenth_summary(effects: Mapping[str, float], alpha: float) -> LenthSummary:
    r"""Lenth's method for the m effects of an unreplicated two-level design.

    :math:`s_0 = 1.5\,\mathrm{median}|e|`;
    :math:`PSE = 1.5\,\mathrm{median}\{|e| : |e| < 2.5 s_0\}`; with d = m/3
    degrees of freedom, the margin of error :math:`ME = t_{1 - \alpha/2; d} PSE`,
    the simultaneous margin :math:`SME = t_{\gamma; d} PSE` with
    :math:`\gamma = (1 + (1 - \alpha)^{1/m}) / 2`, and each effect's p-value
    :math:`2 P(T_d > |e| / PSE)` (Lenth 1989; t reference distribution,
    nothing simulated).

    Parameters
    ----------
    effects : mapping of str to float
        The effects by term.
    alpha : float
        Significance level.

    Returns
    -------
    LenthSummary
        ``pse``, ``margin_of_error``, ``simultaneous_margin_of_error``, ``df``
        and per effect its ``t`` and ``p``.

    Examples
    --------
    |e| = 0.2, 0.5, 0.8, 1, 7.5, 10.5, 12: s0 = 1.5; the four below 3.75 have
    median 0.65, so PSE = 0.975, on 7/3 df:

    >>> effects = {"A": 10.5, "B": -7.5, "C": 1.0, "D": 0.5, "E": -0.8, "F": 0.2, "G": 12.0}
    >>> s = lenth_summary(effects, 0.05)
    >>> round(s.pse, 12), round(s.df, 6), round(s.effects["A"].t, 6)
    (0.975, 2.333333, 10.769231)
    >>> from scipy import stats
    >>> round(float(stats.t.ppf(0.975, 7 / 3) * 0.975), 6) == round(s.margin_of_error, 6)
    True
    """
    from scipy import stats

    names = list(effects)
    magnitude = np.abs(np.array([float(effects[n]) for n in names], dtype=float))
    m = len(names)
    s0 = 1.5 * float(np.median(magnitude)) if m else 0.0
    trimmed = magnitude[magnitude < 2.5 * s0]
    pse = 1.5 * float(np.median(trimmed)) if trimmed.size else 0.0
    d = m / 3.0
    gamma = (1 + (1 - alpha) ** (1 / m)) / 2 if m else math.nan
    per_effect: dict[str, LenthEffect] = {}
    for name, size in zip(names, magnitude.tolist(), strict=True):
        t = size / pse if pse > 0 else None
        per_effect[name] = LenthEffect(
            effect=float(effects[name]),
            t=t,
            p=float(2 * stats.t.sf(t, d)) if t is not None else None,
        )
    return LenthSummary(
        pse=pse,
        margin_of_error=float(stats.t.ppf(1 - alpha / 2, d)) * pse if m else math.nan,
        simultaneous_margin_of_error=float(stats.t.ppf(gamma, d)) * pse if m else math.nan,
        df=d,
        effects=per_effect,
        method="Lenth (1989): PSE from the effects, t reference on m/3 df",
    )
