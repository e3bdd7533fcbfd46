"""The significance level that every test of the analysis layer takes."""

from __future__ import annotations

import math

from collabassess.exception import AnalysisError

__all__ = ["check_alpha"]


def check_alpha(alpha: float) -> None:
    """Refuse a significance level outside the open interval (0, 1).

    Parameters
    ----------
    alpha : float
        The significance level of a test: the chance, under the null
        hypothesis, of calling a difference significant.

    Returns
    -------
    None
        It returns when 0 < alpha < 1.

    Raises
    ------
    AnalysisError
        alpha <= 0, alpha >= 1 or NaN; its ``parameter`` is ``"alpha"``.

    Examples
    --------
    >>> check_alpha(0.05)
    >>> check_alpha(1.0)
    Traceback (most recent call last):
    ...
    collabassess.exception.AnalysisError: alpha=1.0 must lie in (0, 1), e.g. 0.05
    """
    if not (math.isfinite(alpha) and 0 < alpha < 1):
        raise AnalysisError(f"alpha={alpha!r} must lie in (0, 1), e.g. 0.05", parameter="alpha")
