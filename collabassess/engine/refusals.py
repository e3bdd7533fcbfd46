"""What a concurrent run would refuse, found by ``validate`` without building a chain.

A spec can be valid, and every thesis run of it fine, while
``evaluate --semantics concurrent`` refuses it: that run solves (or
simulates) one chain per strategy variant, and one machine takes at most
PER_VARIANT_CHAIN_LIMIT variants (the thesis semantics sweeps up to
LOCAL_VARIANT_LIMIT, a closed form each).  The count is the sum over task
plans of 2^k for a plan's k factors: the sweep's own count, from the plans
alone.  Too many states do not refuse a run: ``--method auto`` answers a
chain above ``--max-states`` by parts or by Monte Carlo (``--method exact``
says so when it cannot).
"""

from __future__ import annotations

import dataclasses

from collabassess.diagnostics import Diagnostic, Severity
from collabassess.markov.limits import LOCAL_VARIANT_LIMIT, PER_VARIANT_CHAIN_LIMIT
from collabassess.plan.variants import resolve_plan
from collabassess.taskspec.spec import Spec

__all__ = ["CONCURRENT_REFUSED", "concurrent_refusals"]

#: The code of the finding.
CONCURRENT_REFUSED = "concurrent-refused"


def concurrent_refusals(spec: Spec) -> list[Diagnostic]:
    """A warning when ``evaluate --semantics concurrent`` would refuse the spec on one machine.

    Counts the variants as the sweep does, sum over plans of 2^factors,
    in microseconds; it is a warning (not an error) because the thesis
    semantics, ``--where`` and ``--scheduler`` still evaluate the spec.

    Parameters
    ----------
    spec : Spec
        A spec whose checks found no error.

    Returns
    -------
    list of Diagnostic
        One ``concurrent-refused`` warning at ``task_plans``, or none.

    Examples
    --------
    >>> from collabassess.engine.check import load_spec
    >>> concurrent_refusals(load_spec("specs/pih.yaml"))
    []
    """
    counts = {
        plan_id: 1 << len(resolve_plan(spec.model, plan_id).factors)
        for plan_id in spec.model.task_plans
    }
    total = sum(counts.values())
    if not PER_VARIANT_CHAIN_LIMIT < total <= LOCAL_VARIANT_LIMIT:
        return []
    largest = max(counts, key=lambda plan_id: counts[plan_id])
    finding = spec.diagnostic(
        ("task_plans",),
        CONCURRENT_REFUSED,
        f"the task plans have {total:,} strategy variants ({largest!r}: {counts[largest]:,}); "
        "evaluate --semantics concurrent solves a chain for each and refuses more than "
        f"{PER_VARIANT_CHAIN_LIMIT:,} on one machine (the thesis semantics evaluates them all)",
        "fix some factors with --where (each halves the count), or spread the chunks over a "
        "Dask cluster with --scheduler ADDRESS",
    )
    return [dataclasses.replace(finding, severity=Severity.WARNING)]
