"""JSON Schemas (draft 2020-12) of every JSON document the tool writes, one per kind.

The schemas are written here once, in Python, and shipped as files
(``collabassess/schema/output/<kind>.schema.json``, kept current by a test);
``collabassess schema <kind>`` prints one.  Every object is closed
(``additionalProperties: false``) and lists every key as required, so a
test that validates real outputs catches a key emitted but not described
and a key described but not emitted.  Records that mirror a result type of
:mod:`collabassess.results` take their keys' types from its annotations
(:func:`record`); a float may be null (NaN and infinities become null).

To add a key: add it to the renderer and to the object here (``extra=`` of
:func:`record`, or the ``obj(...)`` literal), regenerate the shipped files
(docs/json.md says how) and list it in docs/json.md.  Adding a key keeps
``format_version``; renaming or removing one raises it.
"""

from __future__ import annotations

import dataclasses
import json
import types
import typing
from collections.abc import Callable, Iterable
from typing import Any

from collabassess.report.jsonout import FORMAT_VERSION
from collabassess.report.serialize import EXPERIMENT_KEYS
from collabassess.results import (
    AnovaTerm,
    ExperimentResult,
    GroupSummary,
    MeasuredSubPlan,
    RankedVariant,
    StrategyWhatIf,
    TTestResult,
    VariantResult,
    VariantWhatIf,
    WhatIf,
)

__all__ = [
    "GENERATED_MARKER",
    "OUTPUT_KINDS",
    "SCHEMA_BASE",
    "json_reference_markdown",
    "obj",
    "output_schema",
    "output_schema_text",
    "record",
    "schema_file_name",
    "write_json_reference",
]

#: Where the schemas say they live (their ``$id``), one file per kind.
SCHEMA_BASE = f"https://collabassess.dev/schema/output/v{FORMAT_VERSION}/"

Schema = dict[str, Any]

NUMBER: Schema = {"type": ["number", "null"]}
INTEGER: Schema = {"type": "integer"}
STRING: Schema = {"type": "string"}
BOOLEAN: Schema = {"type": "boolean"}
ANYTHING: Schema = {}
NULL: Schema = {"type": "null"}


def nullable(schema: Schema) -> Schema:
    """``schema`` or null."""
    kinds = schema.get("type")
    if isinstance(kinds, str):
        return schema | {"type": [kinds, "null"]}
    if isinstance(kinds, list):
        return schema | {"type": list(dict.fromkeys([*kinds, "null"]))}
    return {"anyOf": [schema, NULL]} if schema else schema


def array(items: Schema) -> Schema:
    """A list of ``items``."""
    return {"type": "array", "items": items}


def pair(items: Schema) -> Schema:
    """A list of exactly two ``items`` (an interval)."""
    return {"type": "array", "items": items, "minItems": 2, "maxItems": 2}


def mapping(values: Schema) -> Schema:
    """An object with any keys (ids, names) and values of one schema."""
    return {"type": "object", "additionalProperties": values}


def obj(properties: dict[str, Schema], *, description: str | None = None) -> Schema:
    """A closed object: exactly these keys, every one required."""
    out: Schema = {
        "type": "object",
        "properties": properties,
        "required": list(properties),
        "additionalProperties": False,
    }
    return out | ({"description": description} if description else {})


def _from_type(hint: Any) -> Schema:
    """The schema of a value annotated ``hint`` once it is JSON (tuples are lists)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        inner = _from_type(options[0]) if len(options) == 1 else {}
        return nullable(inner) if len(options) < len(args) else inner
    if origin in (list, tuple) or hint in (list, tuple):
        if origin is tuple and len(args) == 2 and args[1] is not Ellipsis:
            return pair(_from_type(args[0]))
        return array(_from_type(args[0]) if args else {})
    if origin is dict or hint is dict:
        return mapping(_from_type(args[1]) if args else {})
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return record(hint)
    simple = {bool: BOOLEAN, int: INTEGER, float: NUMBER, str: STRING, type(None): NULL}
    return simple.get(hint, ANYTHING)


def record(
    cls: type, keys: Iterable[str] | None = None, *, extra: dict[str, Schema] | None = None
) -> Schema:
    """The closed object of a result dataclass: ``keys`` (default every field) then ``extra``.

    Each key's schema comes from the field's annotation (``float`` may be
    null: JSON has no NaN); ``extra`` adds keys the renderer computes.

    Examples
    --------
    >>> from collabassess.results import MonteCarloSummary
    >>> record(MonteCarloSummary)["properties"]["episodes"]
    {'type': 'integer'}
    """
    hints = typing.get_type_hints(cls)
    names = list(keys) if keys is not None else [f.name for f in dataclasses.fields(cls)]
    return obj({name: _from_type(hints[name]) for name in names} | (extra or {}))


DIAGNOSTIC = obj(
    {
        "file": STRING,
        "line": nullable(INTEGER),
        "column": nullable(INTEGER),
        "path": nullable(STRING),
        "severity": {"enum": ["error", "warning", "info"]},
        "code": STRING,
        "message": STRING,
        "hint": nullable(STRING),
    },
    description="A finding of validate: where, how bad, what and the fix.",
)

_VARIANT_KEYS = (
    "task_plan",
    "variant",
    "applied",
    "pattern",
    "systems",
    "subplans",
    "setup_time",
    "troubleshooting_time",
    "states",
    "state_meanings",
    "stationary",
    "stationary_method",
    "apr",
    "economics",
    "generator",
    "apr_per_hour",
    "success",
    "total_time",
    "semantics",
    "method",
    "method_detail",
    "apr_ci",
    "state_count",
    "phase_notes",
    "failure_flows",
    "monte_carlo",
)

_HORIZON = obj(
    {
        "seconds": NUMBER,
        "from": STRING,
        "expected": NUMBER,
        "sd": NUMBER,
        "p_at_least": nullable(obj({"n": INTEGER, "p": NUMBER})),
        "first_product_time": NUMBER,
        "method": STRING,
        "steps": nullable(INTEGER),
        "neglected": NUMBER,
        "renewal": obj({"expected": NUMBER, "sd": NUMBER}),
    }
)

_DECISION = {
    "horizon": nullable(_HORIZON),
    "time_shares": nullable(
        obj({k: NUMBER for k in ("setup", "troubleshooting", "productive", "wasted")})
    ),
    "oee": nullable(
        obj({k: NUMBER for k in ("availability", "performance", "quality", "oee", "ideal_rate")})
    ),
    "agents": nullable(mapping(obj({"busy": NUMBER, "idle": NUMBER}))),
}

#: What ``--horizon``/``--shares`` asked for (``decision`` of evaluate and evaluate --data).
_DECISION_REQUEST = obj(
    {
        "horizon_seconds": NUMBER,
        "from": nullable(STRING),
        "target": nullable(INTEGER),
        "shares": BOOLEAN,
        "truncation": NUMBER,
    }
)

_BEST = obj({"apr": NUMBER, "variant": mapping(BOOLEAN)})

# The verdict's and the levers' objects are written out rather than read from their
# dataclasses (engine.verdict, engine.sensitivity): importing the engine would cost
# ``collabassess schema`` and the shell completion a second (numpy, scipy, pydantic).
_LEVER = obj(
    {
        "action": STRING,
        "parameter": {"enum": ["time", "success"]},
        "value": NUMBER,
        "d_apr": NUMBER,
        "elasticity": NUMBER,
        "gain": NUMBER,
        "d_npv": NUMBER,
        "npv_gain": NUMBER,
    }
)

#: What ``evaluate --sensitivity`` adds to each result (null without the flag).
_SENSITIVITY_KEYS: dict[str, Schema] = {
    "method": {"enum": ["closed-form", "adjoint", "finite-differences", "unavailable"]},
    "detail": STRING,
    "rank_by": STRING,
    "levers": array(_LEVER),
}

_CONTENDER = obj(
    {
        "rank": INTEGER,
        "task_plan": STRING,
        "variant": mapping(BOOLEAN),
        "label": STRING,
        "experiment": nullable(STRING),
        "apr": NUMBER,
        "npv": NUMBER,
        "payback_periods": NUMBER,
        "cost_per_part": NUMBER,
        "investment": NUMBER,
        "apr_interval": nullable(pair(NUMBER)),
        "p_best": NUMBER,
    }
)

#: The decision in one object (``verdict`` of evaluate and evaluate --data; docs/model.md).
_VERDICT = obj(
    {
        "source": {"enum": ["nominal", "measured"]},
        "semantics": {"enum": ["thesis", "concurrent"]},
        "rank_by": STRING,
        "ranked": INTEGER,
        "best": _CONTENDER,
        "runner_up": nullable(_CONTENDER),
        "margin": nullable(
            obj({"apr": NUMBER, "apr_percent": NUMBER, "npv": NUMBER, "npv_percent": NUMBER})
        ),
        "certainty": {"enum": ["exact", "monte-carlo", "bootstrap", "input-draws"]},
        "how_sure": STRING,
        "level": NUMBER,
        "separated": nullable(BOOLEAN),
        "currency": STRING,
        "extra_investment": NUMBER,
        "extra_payback_periods": NUMBER,
        "top_lever": nullable(_LEVER),
        "warnings": array(DIAGNOSTIC),
        "kept_top": nullable(INTEGER),
    },
    description="The decision: the best, the runner-up, the margin and how sure it is.",
)


#: What ``evaluate --input-draws`` adds: the ranged inputs, each variant's spread, P(best).
_INPUT_UNCERTAINTY = obj(
    {
        "draws": INTEGER,
        "level": NUMBER,
        "seed": nullable(INTEGER),
        "best_by": {"enum": ["apr", "npv"]},
        "horizon": nullable(obj({"seconds": NUMBER, "from": {"enum": ["cold", "steady"]}})),
        "inputs": array(
            obj(
                {
                    "input": STRING,
                    "value": NUMBER,
                    "low": NUMBER,
                    "high": NUMBER,
                    "distribution": {"enum": ["triangular", "uniform", "beta-pert"]},
                }
            )
        ),
        "variants": array(
            obj(
                {
                    "task_plan": STRING,
                    "variant": mapping(BOOLEAN),
                    "label": STRING,
                    "apr_nominal": NUMBER,
                    "apr_median": NUMBER,
                    "apr_low": NUMBER,
                    "apr_high": NUMBER,
                    "npv_median": NUMBER,
                    "npv_low": NUMBER,
                    "npv_high": NUMBER,
                    "probability_best": NUMBER,
                    "parts_nominal": NUMBER,
                    "parts_median": NUMBER,
                    "parts_low": NUMBER,
                    "parts_high": NUMBER,
                }
            )
        ),
        "better": nullable(
            obj(
                {
                    "a": STRING,
                    "b": STRING,
                    "probability": NUMBER,
                    "difference_median": NUMBER,
                    "difference_low": NUMBER,
                    "difference_high": NUMBER,
                }
            )
        ),
    }
)


def _evaluation() -> dict[str, Schema]:
    """The keys of an evaluation (``evaluate``; ``evaluation`` of ``report``)."""
    return {
        "spec": STRING,
        "task": obj({k: STRING for k in ("name", "goal", "initial_state", "final_state")}),
        "units": obj(
            {k: STRING for k in ("time", "apr", "apr_per_hour", "money", "cash_flow_per_second")}
        ),
        "semantics": {"enum": ["thesis", "concurrent"]},
        "rank_by": {"enum": ["apr", "npv", "cost-per-part", "payback"]},
        "detail": STRING,
        "results": array(
            record(
                VariantResult,
                _VARIANT_KEYS,
                extra=_DECISION | {"sensitivity": nullable(obj(_SENSITIVITY_KEYS))},
            )
        ),
        "ranking": array(record(RankedVariant)),
        "dominance": obj(
            {
                "rank_by": STRING,
                "best": mapping(obj({"apr": NUMBER, "npv": NUMBER, "variant": mapping(BOOLEAN)})),
                "leader": nullable(STRING),
                "ratio_to_best": mapping(NUMBER),
            }
        ),
        "summary": mapping(
            obj(
                {
                    "variants": INTEGER,
                    "shown": INTEGER,
                    "best": _BEST,
                    "worst": _BEST,
                    "apr_quartiles": array(NUMBER),
                    "quartiles_exact": BOOLEAN,
                    "quartiles_relative_error": NUMBER,
                }
            )
        ),
        "decision": nullable(_DECISION_REQUEST),
        "verdict": nullable(_VERDICT),
        "input_uncertainty": nullable(_INPUT_UNCERTAINTY),
    }


_TTEST = record(
    TTestResult,
    [f.name for f in dataclasses.fields(TTestResult) if f.name != "significant"],
    extra={"difference": NUMBER, "significant": BOOLEAN},
)

#: One post-hoc comparison (Tukey's HSD or Dunnett's test) of two levels of a factor.
_POSTHOC = obj(
    {
        "test": {"enum": ["tukey", "dunnett"]},
        "factor": STRING,
        "within": mapping(STRING),
        "a": STRING,
        "b": STRING,
        "mean_a": NUMBER,
        "mean_b": NUMBER,
        "mean_difference": NUMBER,
        "se": NUMBER,
        "p_adjusted": NUMBER,
        "ci": pair(NUMBER),
        "differs": BOOLEAN,
        "ms_error": NUMBER,
        "df_error": INTEGER,
    }
)

#: A special row of the ANOVA table (blocks, curvature, lack of fit).
_SPECIAL_ROW = obj({"df": INTEGER, "sum_sq": NUMBER, "F": NUMBER, "p": NUMBER})

#: Lenth's method for an unreplicated two-level design (no error degrees of freedom).
_LENTH = obj(
    {
        "pse": NUMBER,
        "margin_of_error": NUMBER,
        "simultaneous_margin_of_error": NUMBER,
        "df": NUMBER,
        "effects": mapping(obj({"effect": NUMBER, "t": NUMBER, "p": NUMBER})),
        "method": STRING,
    }
)

#: How one factor was read (least squares): two-level, categorical or continuous.
_CODING = obj(
    {
        "levels": array(STRING),
        "read_as": STRING,
        "kind": {"enum": ["two-level", "categorical", "continuous"]},
        "low": nullable(STRING),
        "high": nullable(STRING),
        "midpoint": NUMBER,
        "half_range": NUMBER,
    }
)

_ANOVA = obj(
    {
        "response": STRING,
        "factors": array(STRING),
        "replicates": INTEGER,
        "runs": INTEGER,
        "terms": array(record(AnovaTerm)),
        "error": mapping(NUMBER),
        "total": mapping(NUMBER),
        "alpha": NUMBER,
        "f_critical": NUMBER,
        "pooled_into_error": array(STRING),
        "error_source": STRING,
        "lenth": nullable(_LENTH),
        "notes": array(STRING),
        "rounded_to": nullable(INTEGER),
        "method": STRING,
        "ss_type": nullable(INTEGER),
        "block": nullable(_SPECIAL_ROW),
        "confounded": array(STRING),
        "defining_relation": array(STRING),
        "aliases": array(array(STRING)),
        "curvature": nullable(_SPECIAL_ROW),
        "lack_of_fit": nullable(_SPECIAL_ROW),
        "pure_error": nullable(obj({"df": INTEGER, "sum_sq": NUMBER})),
        "coefficients": mapping(NUMBER),
        "natural_coefficients": nullable(mapping(NUMBER)),
        "coding": mapping(_CODING),
        "level_means": mapping(mapping(NUMBER)),
        "posthoc": array(_POSTHOC),
        "cells": array(
            obj({"levels": mapping(STRING), "n": INTEGER, "mean": NUMBER, "fitted": NUMBER})
        ),
        "centre_points": INTEGER,
        "averaged_by": nullable(STRING),
    }
)

_COMPARISON = obj(
    {
        "response": STRING,
        "by": STRING,
        "reference": STRING,
        "groups": array(record(GroupSummary)),
        "percent_difference": mapping(NUMBER),
        "best_ratio": mapping(NUMBER),
        "cost_ratio": NUMBER,
        "verdicts": mapping(STRING),
        "probability_best": mapping(NUMBER),
        "row_probability_best": mapping(NUMBER),
        "winner": nullable(STRING),
        "level": NUMBER,
        "group_value": {"enum": ["best", "mean", None]},
        "notes": array(STRING),
    }
)

_EXPERIMENT = record(ExperimentResult, EXPERIMENT_KEYS)
_EXPERIMENT["properties"]["subplans"] = array(record(MeasuredSubPlan))
#: evaluate --data's experiments: also the decision keys (null unless --horizon/--shares asked).
_MEASURED = record(ExperimentResult, EXPERIMENT_KEYS, extra=_DECISION)
_MEASURED["properties"]["subplans"] = array(record(MeasuredSubPlan))

_CHANGES = {"apr_change": NUMBER, "npv_change": NUMBER}


def _study() -> dict[str, Schema]:
    """``report``'s results.json (and ``simulate pih``'s study.json)."""
    return {
        "evaluation": obj(_evaluation()),
        "experiments": nullable(array(_EXPERIMENT)),
        "anova": mapping(_ANOVA),
        "anova_skipped": mapping(STRING),
        "ttests": mapping(_TTEST),
        "whatif": mapping(record(WhatIf)),
        "strategy_effects": mapping(mapping(NUMBER)),
        "configuration": nullable(_COMPARISON),
        "notes": array(STRING),
        "levers": array(
            obj({"task_plan": STRING, "variant": mapping(BOOLEAN)} | _SENSITIVITY_KEYS)
        ),
        "measured_verdict": nullable(_VERDICT),
        "probability_best": mapping(NUMBER),
    }


def _simulate_pih() -> dict[str, Schema]:
    experiment = obj(
        {
            "id": INTEGER,
            "configuration": STRING,
            "task": STRING,
            "SA": BOOLEAN,
            "SB": BOOLEAN,
            "SC": BOOLEAN,
            "total_time": NUMBER,
            "success": NUMBER,
            "apr": NUMBER,
            "apr_ci": pair(NUMBER),
            "episodes": INTEGER,
        }
    )
    agreement = obj(
        {
            "id": INTEGER,
            "apr_ctmc": NUMBER,
            "apr_mc": NUMBER,
            "ci_low": NUMBER,
            "ci_high": NUMBER,
            "agrees": BOOLEAN,
        }
    )
    return {
        "simulated": {"const": True},
        "seed": INTEGER,
        "replicates": INTEGER,
        "experiments": array(experiment),
        "anova": mapping(_ANOVA),
        "ttests": mapping(_TTEST),
        "whatif": record(WhatIf),
        "dominance": mapping(NUMBER),
        "monte_carlo": array(agreement),
        "conclusions": obj(
            {
                "rd_best_beats_rs_best": obj({"T1": BOOLEAN, "T2": BOOLEAN}),
                "sc_lowers_mean_apr": BOOLEAN,
                "sa_gain_percent": obj({"T1": NUMBER, "T2": NUMBER}),
                "sa_helps_more_on_t2": BOOLEAN,
                "sb_change_percent": NUMBER,
                "sb_below_5_percent": BOOLEAN,
            }
        ),
        # How often each yes-or-no conclusion holds over the bootstrap draws.
        "probabilities": obj(
            {
                "rd_best_beats_rs_best": obj({"T1": NUMBER, "T2": NUMBER}),
                "sc_lowers_mean_apr": NUMBER,
                "sa_helps_more_on_t2": NUMBER,
                "sb_below_5_percent": NUMBER,
            }
        ),
    }


def _simulate_masking() -> dict[str, Schema]:
    return {
        "simulated": {"const": True},
        "seed": INTEGER,
        "rms": array(NUMBER),
        "rms_reduction": NUMBER,
        "recognition": obj({"svc_accuracy": NUMBER, "corrected_accuracy": NUMBER}),
        "waypoints": INTEGER,
        "taping_waypoints": INTEGER,
        "tape_attached": NUMBER,
        "segments": INTEGER,
        "published": obj({"rms": array(NUMBER)}),
        "user_study": mapping(_TTEST),
    }


def _trials() -> dict[str, Schema]:
    """``trials``: how many more episodes per contender until the goal is met."""
    return {
        "goal": obj(
            {
                "kind": {"enum": ["p-best", "half-width"]},
                "level": NUMBER,
                "ci_level": NUMBER,
                "margin": NUMBER,
            }
        ),
        "assurance_target": NUMBER,
        "simulations": INTEGER,
        "draws": INTEGER,
        "max_extra": INTEGER,
        "probability_best_now": mapping(NUMBER),
        "contenders": array(STRING),
        "extra_episodes": nullable(INTEGER),
        "points": array(obj({"extra": INTEGER, "assurance": NUMBER, "leads": mapping(NUMBER)})),
    }


#: Every kind of JSON document: (what writes it, its own keys).
OUTPUT_KINDS: dict[str, tuple[str, Callable[[], dict[str, Schema]]]] = {
    "validate": (
        "validate --format json",
        lambda: {
            "files": array(STRING),
            "valid": BOOLEAN,
            "counts": obj({"errors": INTEGER, "warnings": INTEGER, "infos": INTEGER}),
            "diagnostics": array(DIAGNOSTIC),
        },
    ),
    "evaluate": ("evaluate --format json (with --all, --horizon, --shares too)", _evaluation),
    "evaluate-data": (
        "evaluate --data CSV --format json",
        lambda: {
            "spec": STRING,
            "data": STRING,
            "results": array(_MEASURED),
            "decision": nullable(_DECISION_REQUEST),
            "verdict": nullable(_VERDICT),
        },
    ),
    "whatif": ("whatif --subplan SPj --success R --format json", lambda: _fields(WhatIf)),
    "whatif-strategy": (
        "whatif --strategy ID --format json",
        lambda: _fields(StrategyWhatIf) | _CHANGES,
    ),
    "whatif-action": (
        "whatif --action ID --time T | --success R --format json",
        lambda: _fields(VariantWhatIf) | _CHANGES,
    ),
    "ttest": ("ttest --format json", lambda: dict(_TTEST["properties"])),
    "anova": ("anova --format json (one table)", lambda: dict(_ANOVA["properties"])),
    "anova-by": ("anova --by COLUMN --format json", lambda: {"groups": mapping(_ANOVA)}),
    "compare": ("compare --format json", lambda: dict(_COMPARISON["properties"])),
    "report": ("report's results.json; simulate pih's study.json", _study),
    "simulate-pih": ("simulate pih's results.json", _simulate_pih),
    "simulate-masking": ("simulate masking's results.json", _simulate_masking),
    "trials": ("trials --format json", _trials),
}


def _fields(cls: type) -> dict[str, Schema]:
    return dict(record(cls)["properties"])


def output_schema(kind: str) -> Schema:
    """The JSON Schema of one kind of output document (envelope keys first).

    Examples
    --------
    >>> output_schema("ttest")["properties"]["format"]
    {'const': 'collabassess/ttest'}
    """
    written_by, keys = OUTPUT_KINDS[kind]
    envelope: dict[str, Schema] = {
        "format": {"const": f"collabassess/{kind}"},
        "format_version": {"const": FORMAT_VERSION},
        "warnings": array(DIAGNOSTIC),
    }
    body = obj(envelope | keys(), description=f"Written by: collabassess {written_by}.")
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_BASE + schema_file_name(kind),
        "title": f"collabassess/{kind} output, format version {FORMAT_VERSION}",
    } | body


def schema_file_name(kind: str) -> str:
    """The shipped file of a kind's schema, e.g. ``evaluate.schema.json``."""
    return f"{kind}.schema.json"


def output_schema_text(kind: str) -> str:
    """:func:`output_schema` as indented JSON text with a final newline."""
    return json.dumps(output_schema(kind), indent=2) + "\n"


def _type_words(schema: Schema) -> str:
    """A schema in a few words for the key tables of docs/json.md."""
    if "const" in schema:
        return f"`{json.dumps(schema['const'])}`"
    if "enum" in schema:
        return " \\| ".join(f"`{v}`" for v in schema["enum"])
    if "anyOf" in schema:
        return " or ".join(_type_words(s) for s in schema["anyOf"])
    kinds = schema.get("type")
    if kinds is None:
        return "any"
    names = [kinds] if isinstance(kinds, str) else list(kinds)
    words = []
    for name in names:
        if name == "array":
            words.append(f"list of {_grouped(schema.get('items', {}))}")
        elif name == "object" and "properties" in schema:
            words.append("object (below)" if schema["properties"] else "object")
        elif name == "object" and isinstance(schema.get("additionalProperties"), dict):
            words.append(f"map to {_grouped(schema['additionalProperties'])}")
        else:
            words.append(name)
    return " or ".join(words)


def _grouped(schema: Schema) -> str:
    words = _type_words(schema)
    return f"({words})" if " or " in words else words


def _key_rows(schema: Schema, prefix: str, skip: Iterable[str] = ()) -> list[str]:
    """One table row per key, nested objects (and lists or maps of them) flattened."""
    rows: list[str] = []
    for key, sub in schema.get("properties", {}).items():
        if key in skip:
            continue
        path = f"{prefix}{key}"
        rows.append(f"| `{path}` | {_type_words(sub)} |")
        inner = sub.get("items", sub) if "array" in str(sub.get("type")) else sub
        values = inner.get("additionalProperties")
        if isinstance(values, dict) and "properties" in values:
            rows += _key_rows(values, f"{path}.<key>.")
        elif "properties" in inner:
            rows += _key_rows(inner, f"{path}[]." if inner is not sub else f"{path}.")
    return rows


def json_reference_markdown() -> str:
    """The key tables of docs/json.md, generated from the schemas (a test keeps them current)."""
    lines = [
        "## Every kind and its keys (generated)",
        "",
        "| kind | written by | schema file |",
        "|---|---|---|",
    ]
    for kind, (written_by, _) in OUTPUT_KINDS.items():
        lines.append(
            f"| `{kind}` | collabassess {written_by.replace('|', chr(92) + '|')} | "
            f"`collabassess/schema/output/{schema_file_name(kind)}` |"
        )
    lines += ["", "### The envelope (every kind)", "", "| key | type |", "|---|---|"]
    lines += _key_rows(output_schema("validate"), "", skip=set(OUTPUT_KINDS["validate"][1]()))
    for kind in OUTPUT_KINDS:
        lines += ["", f"### {kind}", "", "| key | type |", "|---|---|"]
        lines += _key_rows(output_schema(kind), "", skip=("format", "format_version", "warnings"))
    return "\n".join(lines) + "\n"


#: The line of docs/json.md after which its key tables are generated.
GENERATED_MARKER = "<!-- generated below by collabassess.report.schemas; do not edit by hand -->"


def write_json_reference(path: str) -> None:
    """Replace everything after :data:`GENERATED_MARKER` in ``path`` with the key tables."""
    from pathlib import Path

    target = Path(path)
    head = target.read_text(encoding="utf-8").split(GENERATED_MARKER)[0]
    target.write_text(f"{head}{GENERATED_MARKER}\n\n{json_reference_markdown()}", encoding="utf-8")
