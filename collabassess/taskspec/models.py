"""Pydantic models of spec format v1; unknown keys are errors."""

from __future__ import annotations

import functools
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from collabassess.units import SECONDS_PER_HOUR

__all__ = [
    "DISTRIBUTIONS",
    "EFFECT_KINDS",
    "MAX_CV",
    "MAX_INVESTMENT",
    "MAX_MONEY",
    "MAX_SECONDS_PER_PERIOD",
    "MAX_TIME",
    "MIN_CV",
    "MIN_TIME",
    "PATTERNS",
    "RANGE_SUFFIX",
    "Action",
    "Agent",
    "ChangeEffect",
    "Cv",
    "Defaults",
    "Economics",
    "Effect",
    "InputRange",
    "InsertEffect",
    "Investment",
    "InvestmentRange",
    "Money",
    "MoneyRange",
    "Name",
    "NonNegative",
    "Pattern",
    "Positive",
    "Probability",
    "ProbabilityRange",
    "ProfitRange",
    "RemoveEffect",
    "ReplaceEffect",
    "ScaleRange",
    "SpecModel",
    "Strategy",
    "Task",
    "TaskPlan",
    "Time",
    "TimeRange",
    "field_of_twin",
    "ranged_fields",
    "spec_mapping",
]

#: Bounds that keep every sum, product and present value finite in float64: times up
#: to about 31.7 years, money up to 10^12 (10^15 for an investment).
MAX_TIME = 1e9
MAX_MONEY = 1e12
MAX_INVESTMENT = 1e15
MAX_SECONDS_PER_PERIOD = 1e9
NonNegative = Annotated[float, Field(ge=0)]
Time = Annotated[float, Field(ge=0, le=MAX_TIME)]
Money = Annotated[float, Field(ge=0, le=MAX_MONEY)]
Investment = Annotated[float, Field(ge=0, le=MAX_INVESTMENT)]
#: Positive times below this (s) would make rates 1/t overflow.
MIN_TIME = 1e-9
Probability = Annotated[float, Field(ge=0, le=1)]
Positive = Annotated[float, Field(gt=0)]
#: The coefficients of variation of a time a spec (or --cv) may give.  Below MIN_CV
#: the exact fit needs ceil(1 / cv^2) > 10^6 Erlang phases (and cv^2 leaves float64's
#: range below about 1e-154 and above 1.4e154).  Above MAX_CV the fit is a time that
#: is almost always short but, with probability below 5e-5 (about 1 / (2 cv^2)), lasts
#: about cv^2 mean times: the APR then rests on events rarer than a simulation sees.
#: Times measured in practice lie well inside (a repeated robot path about 0.01-0.05, people
#: 0.2-0.5).
MIN_CV = 1e-3
MAX_CV = 100.0
Cv = Annotated[float, Field(ge=MIN_CV, le=MAX_CV)]
Name = Annotated[str, Field(min_length=1)]

PATTERNS = ("non-collaboration", "rrc-internal", "rrc-external", "hrc-direct", "hrc-indirect")
Pattern = Literal["non-collaboration", "rrc-internal", "rrc-external", "hrc-direct", "hrc-indirect"]


class _Strict(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        allow_inf_nan=False,
        frozen=True,
        populate_by_name=True,
        # Built on first use: a spec is validated through SpecModel, which then
        # builds its nested models inline instead of each one at import.
        defer_build=True,
    )


DISTRIBUTIONS = ("triangular", "uniform", "beta-pert")


class InputRange(_Strict):
    """How sure an input is: its nominal ``value`` and the ``low``..``high`` it may take.

    Every command uses ``value``; ``evaluate --input-draws`` draws the input from
    ``distribution`` on [low, high]: triangular(low, value, high) by default,
    uniform(low, high), or beta-PERT (a Beta on [low, high] with mode ``value``
    and shape 1 + 4 (value - low)/(high - low), 1 + 4 (high - value)/(high - low)).
    """

    value: float = Field(description="the nominal value, used by every command")
    low: float = Field(description="the smallest value the input may take")
    high: float = Field(description="the largest value the input may take")
    distribution: Literal["triangular", "uniform", "beta-pert"] = Field(
        "triangular", description="how --input-draws draws the input on [low, high]"
    )

    @model_validator(mode="after")
    def _ordered(self) -> InputRange:
        if not self.low <= self.value <= self.high:
            # A plain ValueError on purpose (so in _resolvable_time): pydantic's validator
            # protocol catches it and makes it a located finding of the spec, so a family
            # class would never reach a caller as itself.
            raise ValueError(
                f"a range needs low <= value <= high, got low {self.low:g}, value "
                f"{self.value:g}, high {self.high:g}: put the nominal value between "
                "the bounds"
            )
        return self


class TimeRange(InputRange):
    """A range of a mean action time, s (all > 0)."""

    value: Annotated[float, Field(ge=MIN_TIME, le=MAX_TIME)]
    low: Annotated[float, Field(ge=MIN_TIME, le=MAX_TIME)]
    high: Annotated[float, Field(ge=MIN_TIME, le=MAX_TIME)]


class ProbabilityRange(InputRange):
    """A range of a success rate (all in [0, 1])."""

    value: Probability
    low: Probability
    high: Probability


class ScaleRange(InputRange):
    """A range of a scale factor of a change effect (all in [0, 10^6])."""

    value: Annotated[float, Field(ge=0, le=1e6)]
    low: Annotated[float, Field(ge=0, le=1e6)]
    high: Annotated[float, Field(ge=0, le=1e6)]


class MoneyRange(InputRange):
    """A range of a cost, currency (all >= 0)."""

    value: Money
    low: Money
    high: Money


class InvestmentRange(InputRange):
    """A range of an investment, currency (all >= 0)."""

    value: Investment
    low: Investment
    high: Investment


class ProfitRange(InputRange):
    """A range of a profit per product, currency."""

    value: Annotated[float, Field(ge=-MAX_MONEY, le=MAX_MONEY)]
    low: Annotated[float, Field(ge=-MAX_MONEY, le=MAX_MONEY)]
    high: Annotated[float, Field(ge=-MAX_MONEY, le=MAX_MONEY)]


#: The suffix of the hidden field that keeps a ranged input's range.
RANGE_SUFFIX = "_range"


class _Ranged(_Strict):
    """A model some of whose numbers may be given as an :class:`InputRange` mapping.

    ``time: {value: 2, low: 1.8, high: 2.5}`` is read as ``time: 2`` (what every
    command uses) plus ``time_range`` (what ``--input-draws`` draws from), so
    code that reads ``time`` keeps seeing a float.
    """

    @model_validator(mode="before")
    @classmethod
    def _split_ranges(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        # The twin is filled from the mapping form only: written by hand beside a plain
        # value it would be drawn from while every other command used the plain value.
        for key in data:
            field = field_of_twin(key)
            if field in ranged_fields(cls):
                raise PydanticCustomError(
                    "hidden_range_key",
                    "unknown key '{key}': a range is given as the value of '{field}'",
                    {"key": key, "field": field},
                )
        # A mapping, or a range model built in Python (Action(time=TimeRange(...))).
        ranged = [k for k in ranged_fields(cls) if isinstance(data.get(k), dict | InputRange)]
        if not ranged:
            return data
        data = dict(data)
        for key in ranged:
            given = data.pop(key)
            if isinstance(given, InputRange):
                given = given.model_dump(exclude_none=True)
            data[key + RANGE_SUFFIX] = given
            # Without a usable value the range's own finding says so; the plain
            # field takes a bound so that it does not report the same gap twice.
            nominal = next((given[k] for k in ("value", "low", "high") if k in given), None)
            if nominal is not None:
                data[key] = nominal
        return data


def field_of_twin(key: Any) -> str | None:
    """``time_range`` -> ``time``; None for a key that is not a range's twin."""
    if isinstance(key, str) and key.endswith(RANGE_SUFFIX):
        return key[: -len(RANGE_SUFFIX)]
    return None


def spec_mapping(model: BaseModel) -> dict[str, Any]:
    """``model`` as the mapping a spec gives, so that validating it again gives ``model``.

    Keys under their aliases (``with``), None left out, and every range folded
    back into its field (``time: {value, low, high}``), the only form a spec may
    give it in.

    Examples
    --------
    >>> action = Action.model_validate({"time": {"value": 2.0, "low": 1.5, "high": 3.0}})
    >>> action.time, action.time_range.high
    (2.0, 3.0)
    >>> spec_mapping(action)["time"]
    {'value': 2.0, 'low': 1.5, 'high': 3.0}
    >>> Action.model_validate(spec_mapping(action)) == action
    True
    """
    # exclude_unset: a default written out would count as given (cost_per_second: 0.0
    # beside cost_per_hour is refused); model_copy(update=...) marks what it sets.
    data = model.model_dump(by_alias=True, exclude_unset=True, exclude_none=True)
    _fold_ranges(model, data)
    return data


def _fold_ranged(value: _Ranged, data: dict[str, Any]) -> None:
    """Each range of ``value`` back into its field's place in ``data``."""
    for field in ranged_fields(type(value)):
        given = data.pop(field + RANGE_SUFFIX, None)
        current = getattr(value, field)
        if given is None or current is None:
            continue
        # A value edited after validation (model_copy) wins over the range's stale
        # one: the range keeps its bounds around it, or is dropped outside them.
        if given["low"] <= current <= given["high"]:
            data[field] = {**given, "value": current}
        else:
            data[field] = current


def _fold_ranges(value: Any, data: Any) -> None:
    if isinstance(value, _Ranged):
        _fold_ranged(value, data)
    if isinstance(value, BaseModel):
        for name, info in type(value).model_fields.items():
            key = info.alias or name
            if key in data:
                _fold_ranges(getattr(value, name), data[key])
    elif isinstance(value, dict):
        for key, item in value.items():
            if key in data:
                _fold_ranges(item, data[key])
    elif isinstance(value, list):
        for item, dumped in zip(value, data, strict=True):
            _fold_ranges(item, dumped)


@functools.cache  # asked once per action mapping validated; a class's fields never change
def ranged_fields(model: type[BaseModel]) -> tuple[str, ...]:
    """The fields of ``model`` that may be given as a range (they have a ``*_range`` twin)."""
    return tuple(
        name[: -len(RANGE_SUFFIX)]
        for name in model.model_fields
        if name.endswith(RANGE_SUFFIX) and name[: -len(RANGE_SUFFIX)] in model.model_fields
    )


def _range_field(kind: type[InputRange]) -> Any:
    return Field(None, description=f"set by giving the input as a mapping ({kind.__name__})")


class Task(_Strict):
    """What the task is for; text shown in reports."""

    name: Name
    goal: str = ""
    initial_state: str = ""
    final_state: str = ""


class Agent(_Ranged):
    """A robotic agent (manipulators and equipment) or a human agent (a person and tools)."""

    type: Literal["robot", "human"]
    name: str = ""
    manipulators: list[Name] = Field(default_factory=list)
    sensors: list[Name] = Field(default_factory=list)
    end_effectors: list[Name] = Field(default_factory=list)
    peripherals: list[Name] = Field(default_factory=list)
    tools: list[Name] = Field(default_factory=list)
    cost_per_second: Money = Field(0.0, description="running cost, currency per second")
    cost_per_hour: Money | None = Field(
        None, description="running cost, currency per hour (instead of cost_per_second)"
    )
    investment: Investment = Field(0.0, description="one-time cost, currency")
    cost_per_second_range: MoneyRange | None = _range_field(MoneyRange)
    cost_per_hour_range: MoneyRange | None = _range_field(MoneyRange)
    investment_range: InvestmentRange | None = _range_field(InvestmentRange)

    @property
    def running_cost_per_second(self) -> float:
        """The running cost in currency/s, converted here and nowhere else.

        ``cost_per_hour`` / 3600 when given, else ``cost_per_second`` (a spec
        giving both is refused by the checks).
        """
        if self.cost_per_hour is not None:
            return self.cost_per_hour / SECONDS_PER_HOUR
        return self.cost_per_second


class Action(_Ranged):
    """An action with its information I = (t, r): mean time in seconds, success rate."""

    name: str = ""
    kind: Literal["manipulation", "setup", "troubleshooting"] = "manipulation"
    time: Time = Field(description="mean execution time, s")
    success: Probability = Field(1.0, description="success rate; < 1 only on detection actions")
    detection: bool = False
    bonded_to: Name | None = Field(None, description="human agent this robot action depends on")
    rework_cost_per_second: Money = 0.0
    rework_cost_per_failure: Money = 0.0
    time_sd: Time | None = Field(None, description="spread of the time, s (simulation)")
    cv: Cv | None = Field(
        None,
        description="coefficient of variation of the time (concurrent semantics, Monte "
        "Carlo); default time_sd / time, else defaults.cv",
    )
    time_range: TimeRange | None = _range_field(TimeRange)
    success_range: ProbabilityRange | None = _range_field(ProbabilityRange)

    @field_validator("time")
    @classmethod
    def _resolvable_time(cls, value: float) -> float:
        if 0 < value < MIN_TIME:
            # A plain ValueError: pydantic's validator protocol (see _ordered).
            raise ValueError(
                f"a time of {value:g} s is below {MIN_TIME:g} s; the chain's rates "
                "(1/t) would overflow: use 0 for an instantaneous action, or "
                "express the times in a larger unit"
            )
        return value


class TaskPlan(_Strict):
    """A task plan: one lane per executor, coordination products and strategy factors."""

    name: str = ""
    agent: Name | None = None
    agents: list[Name] | None = None
    lanes: dict[str, list[Name]] | None = None
    sequence: list[Name] | None = None
    setup: Name | None = None
    troubleshooting: Name | None = None
    coordination: list[list[Name]] = Field(default_factory=list)
    factors: list[Name] = Field(default_factory=list)
    apply: list[Name] = Field(default_factory=list)
    pattern: Pattern | None = None


class ChangeEffect(_Ranged):
    """Change an action's information: time or time_scale then time_delta; success, failure_scale.

    ``time`` sets the time and excludes the other two; ``failure_scale``
    multiplies the failure probability 1 - r after ``success`` sets r.
    """

    change: Name
    time: Time | None = None
    time_delta: Annotated[float, Field(ge=-MAX_TIME, le=MAX_TIME)] | None = None
    time_scale: Annotated[float, Field(ge=0, le=1e6)] | None = None
    success: Probability | None = None
    failure_scale: NonNegative | None = Field(
        None, description="multiply the failure probability 1 - r (applied after success)"
    )
    time_range: TimeRange | None = _range_field(TimeRange)
    time_scale_range: ScaleRange | None = _range_field(ScaleRange)
    success_range: ProbabilityRange | None = _range_field(ProbabilityRange)
    failure_scale_range: ScaleRange | None = _range_field(ScaleRange)


class InsertEffect(_Strict):
    """Insert an action after another one (``lane`` picks one lane of a joint action)."""

    insert: Name
    after: Name
    lane: Name | None = None


class RemoveEffect(_Strict):
    """Remove an action from every lane."""

    remove: Name


class ReplaceEffect(_Strict):
    """Replace an action by another one wherever it stands."""

    replace: Name
    with_: Name = Field(alias="with")


EFFECT_KINDS = ("change", "insert", "remove", "replace")


def _effect_kind(value: Any) -> str | None:
    if isinstance(value, dict):
        for kind in EFFECT_KINDS:
            if kind in value:
                return kind
        return None
    return next((k for k in EFFECT_KINDS if hasattr(value, k)), None)


Effect = Annotated[
    Annotated[ChangeEffect, Tag("change")]
    | Annotated[InsertEffect, Tag("insert")]
    | Annotated[RemoveEffect, Tag("remove")]
    | Annotated[ReplaceEffect, Tag("replace")],
    Discriminator(
        _effect_kind,
        custom_error_type="effect_kind",
        custom_error_message="an effect needs one of the keys change, insert, remove or replace",
    ),
]


class Strategy(_Ranged):
    """An on/off factor that changes actions' information or the plan."""

    name: str = ""
    effects: list[Effect] = Field(default_factory=list)
    investment: Investment = Field(
        0.0, description="one-time cost of the strategy, currency (paid at t = 0 when it is on)"
    )
    cost_per_second: Money = Field(
        0.0, description="running cost of the strategy while it is on, currency per second"
    )
    cost_per_period: Money = Field(
        0.0,
        description="running cost of the strategy while it is on, currency per period "
        "(economics.seconds_per_period)",
    )
    investment_range: InvestmentRange | None = _range_field(InvestmentRange)
    cost_per_second_range: MoneyRange | None = _range_field(MoneyRange)
    cost_per_period_range: MoneyRange | None = _range_field(MoneyRange)


class Economics(_Ranged):
    """Money side of the assessment (thesis eq. 3.51-3.52)."""

    profit_per_product: Annotated[float, Field(ge=-MAX_MONEY, le=MAX_MONEY)] = Field(
        description="profit per good product, currency"
    )
    interest_rate: Annotated[float, Field(ge=0, lt=10)] = Field(
        0.0, description="fractional interest rate per period"
    )
    periods: Annotated[int, Field(ge=0, le=100_000)] = Field(
        12, description="N: the present value sums periods 0..N"
    )
    seconds_per_period: Annotated[float, Field(gt=0, le=MAX_SECONDS_PER_PERIOD)] = Field(
        576_000.0, description="operating seconds per period"
    )
    currency: str = ""
    profit_per_product_range: ProfitRange | None = _range_field(ProfitRange)


class Defaults(_Strict):
    """Values that apply to every action that does not give its own."""

    cv: Cv = Field(1.0, description="coefficient of variation of action times (1: exponential)")


class SpecModel(_Strict):
    """A collabassess spec, format version 1."""

    version: Literal[1]
    task: Task
    agents: dict[str, Agent] = Field(min_length=1)
    actions: dict[str, Action] = Field(min_length=1)
    task_plans: dict[str, TaskPlan] = Field(min_length=1)
    strategies: dict[str, Strategy] = Field(default_factory=dict)
    economics: Economics | None = None
    defaults: Defaults | None = None

    @field_validator("version", mode="before")
    @classmethod
    def _integer_version(cls, value: object) -> object:
        # True == 1 in Python, so a Literal[1] alone would take ``version: true``.
        if isinstance(value, bool):
            raise PydanticCustomError("literal_error", "Input should be the integer 1")
        return value
