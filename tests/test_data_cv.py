"""evaluate --data under the concurrent semantics: each action's cv measured from its times.

Oracles: the cvs are worked out with :mod:`statistics` from the rows the test
writes; the APR is that of an action network built here by hand from
thesis Figure 3.4 (specs/rrc-internal.yaml) with those means and cvs, solved
by the concurrent chain.
"""

from __future__ import annotations

import csv
import io
import json
import statistics
from pathlib import Path

import numpy as np
import pytest

from collabassess.data.experiments import Uncertainty, measure_experiments
from collabassess.engine.check import load_spec
from collabassess.engine.concurrent import EvaluationOptions, action_cv
from collabassess.engine.select import variant_model
from collabassess.engine.uncertainty import EpisodeTally, apr_draws, experiment_generator
from collabassess.exception import DataError, ExactUnavailable
from collabassess.markov.concurrent import build_chain, network_from_lists, solve_chain
from collabassess.results import ActionCv, ExperimentResult
from tests.conftest import SPECS, run_cli

SPEC = SPECS / "rrc-internal.yaml"
CONCURRENT = EvaluationOptions(semantics="concurrent")
FEW = Uncertainty(draws=100)

#: Figure 3.4 as an action network (tests/test_concurrent.py): order, predecessors, checks.
FIG34 = ["A1", "A2", "A3", "A4", "A5", "A6", "A7", "A8", "A9", "A10"]
FIG34_PREDS = [(), (0,), (1,), (0,), (2, 3), (4,), (5,), (4,), (7,), (6, 8)]
FIG34_DET = [False, False, True, False, True, False, False, False, False, False]
NOMINAL = {"A1": 1.0, "A2": 2.0, "A3": 1.5, "A4": 3.0, "A5": 0.8}
NOMINAL |= {"A6": 1.1, "A7": 1.3, "A8": 0.7, "A9": 1.4, "A10": 0.9}
#: Per action the relative spread d / t of its three times t - d, t, t + d (sample sd d).
#: (Large spreads: few Erlang phases, small chains for the 100 bootstrap draws.)
SPREAD = {"A1": 0.7, "A2": 0.8, "A3": 0.9, "A4": 0.75, "A5": 1.0}
SPREAD |= {"A6": 0.85, "A7": 0.7, "A8": 1.0, "A9": 0.8, "A10": 0.95}


def _rows(spread: dict[str, float]) -> list[tuple[str, str, float]]:
    """Setup once, then three good episodes; action a takes t (1 - s), t, t (1 + s)."""
    rows = [("1", "A0", 1.0)]
    for rep, k in (("1", -1), ("2", 0), ("3", 1)):
        rows += [(rep, a, t * (1 + k * spread[a])) for a, t in NOMINAL.items()]
    return rows


def _write(path: Path, rows: list[tuple[str, str, float]]) -> Path:
    text = "experiment,replicate,action,time,success,task_plan\n"
    text += "".join(f"e1,{rep},{a},{t!r},1,R2\n" for rep, a, t in rows)
    path.write_text(text)
    return path


def _by_hand(rows: list[tuple[str, str, float]], cv: dict[str, float]) -> float:
    times = {a: statistics.mean(t for _, x, t in rows if x == a) for a in FIG34}
    net = network_from_lists(
        FIG34,
        FIG34_PREDS,
        [times[a] for a in FIG34],
        [1.0] * len(FIG34),  # every check passed in all three episodes
        FIG34_DET,
        [cv[a] for a in FIG34],
        1.0,
        6.0,
    )
    return solve_chain(build_chain(net)).apr


@pytest.fixture(scope="module")
def measured(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ExperimentResult]:
    path = _write(tmp_path_factory.mktemp("cv") / "r.csv", _rows(SPREAD))
    spec = load_spec(SPEC)
    (result,) = measure_experiments(spec, path, options=CONCURRENT, uncertainty=FEW).experiments
    return path, result


def test_measured_cvs_are_sample_sd_over_mean(measured: tuple[Path, ExperimentResult]) -> None:
    rows = _rows(SPREAD)
    _, result = measured
    for a in FIG34:
        times = [t for _, x, t in rows if x == a]
        expected = statistics.stdev(times) / statistics.mean(times)
        assert expected == pytest.approx(SPREAD[a], rel=1e-12)  # sd d of t - d, t, t + d
        measured = result.action_cv[a]
        assert (measured.source, measured.observations) == ("measured", 3)
        assert measured.cv == pytest.approx(expected, rel=1e-12)
    # Setup ran once, troubleshooting never: the spec's cv (1, none given).
    assert result.action_cv["A0"].source == "spec" and result.action_cv["A0"].observations == 1
    assert result.action_cv["A11"].source == "spec" and result.action_cv["A11"].observations == 0
    assert result.action_cv["A0"].cv == result.action_cv["A11"].cv == 1.0


def test_measured_concurrent_apr_equals_the_network_built_by_hand(
    measured: tuple[Path, ExperimentResult],
) -> None:
    rows = _rows(SPREAD)
    _, result = measured
    assert result.apr == pytest.approx(_by_hand(rows, SPREAD), rel=1e-12)
    # The spec's cv 1 everywhere gives another APR: the measured cvs were used.
    assert abs(result.apr - _by_hand(rows, dict.fromkeys(FIG34, 1.0))) > 1e-3 * result.apr


def test_cv_option_overrides_the_measured_cvs(tmp_path: Path) -> None:
    rows = _rows(SPREAD)
    spec = load_spec(SPEC)
    path = _write(tmp_path / "r.csv", rows)
    options = EvaluationOptions(semantics="concurrent", cv=0.5)
    (result,) = measure_experiments(spec, path, options=options, uncertainty=FEW).experiments
    assert {c.source for c in result.action_cv.values()} == {"override"}
    assert {c.cv for c in result.action_cv.values()} == {0.5}
    assert result.apr == pytest.approx(_by_hand(rows, dict.fromkeys(FIG34, 0.5)), rel=1e-12)


def test_the_bootstrap_draws_use_the_measured_cvs(tmp_path: Path) -> None:
    # Measured here, not by the module's fixture: a mutation run credits a function to
    # the first test that calls it, and the fixture runs once for the whole module.
    path = _write(tmp_path / "r.csv", _rows(SPREAD))
    spec = load_spec(SPEC)
    (result,) = measure_experiments(spec, path, options=CONCURRENT, uncertainty=FEW).experiments
    chosen = variant_model(spec, "R2", {})

    def draws(cvs: dict[str, float] | None) -> list[float]:
        return list(
            apr_draws(
                spec.model,
                chosen.reduction,
                "A0",
                "A11",
                _tally_of(path),
                chosen.times,
                chosen.successes,
                draws=100,
                rng=experiment_generator(FEW.seed, "e1"),
                options=CONCURRENT,
                cvs=cvs,
            )
        )

    assert draws({a: c.cv for a, c in result.action_cv.items()}) == list(result.apr_draws)
    assert draws(None) != list(result.apr_draws)  # the spec's cv 1 would give other draws


def _tally_of(path: Path) -> EpisodeTally:
    """The episode tally the data path builds, rebuilt from the rows by hand."""
    table = list(csv.DictReader(io.StringIO(path.read_text())))
    episodes = sorted({r["replicate"] for r in table})
    actions = list(dict.fromkeys(r["action"] for r in table))

    def column(key: str, dtype: type) -> dict[str, np.ndarray]:
        out = {}
        for a in actions:
            values = []
            for e in episodes:
                mine = [r for r in table if r["replicate"] == e and r["action"] == a]
                if key == "time":
                    values.append(sum(float(r["time"]) for r in mine))
                elif key == "attempts":
                    values.append(len(mine))
                else:
                    values.append(sum(r["success"] == "1" for r in mine))
            out[a] = np.array(values, dtype=dtype)
        return out

    return EpisodeTally(column("time", float), column("attempts", np.int64), column("ok", np.int64))


def test_a_deterministic_column_is_refused_with_the_fix(tmp_path: Path) -> None:
    spread = SPREAD | {"A4": 0.0}  # A4 takes 3 s in every episode
    spec = load_spec(SPEC)
    path = _write(tmp_path / "r.csv", _rows(spread))
    with pytest.raises(DataError) as info:
        measure_experiments(spec, path, options=CONCURRENT, uncertainty=FEW)
    (finding,) = info.value.diagnostics
    assert finding.code == "measured-cv-zero"
    assert finding.message == (
        "action 'A4' took 3 s in each of its 3 runs in experiment 'e1': its measured cv is 0, "
        "a deterministic time, which the concurrent chain cannot hold"
    )
    assert finding.line == 6 and finding.path == ("time",)  # header, A0, then A1 A2 A3 A4
    assert finding.file == str(path) and finding.column == 4
    assert finding.hint == (
        "fix every cv with cv=..., record the times at their real resolution, "
        "or evaluate with semantics='thesis'"
    )
    # The thesis semantics does not use cvs, and --cv fixes them all.
    (thesis,) = measure_experiments(spec, path, uncertainty=FEW).experiments
    assert thesis.action_cv == {}
    fixed = EvaluationOptions(semantics="concurrent", cv=1.0)
    (overridden,) = measure_experiments(spec, path, options=fixed, uncertainty=FEW).experiments
    assert overridden.action_cv["A4"] == ActionCv(1.0, "override", 3)
    assert overridden.action_cv["A0"] == ActionCv(1.0, "override", 1)


def test_a_deterministic_setup_is_kept_as_measured(tmp_path: Path) -> None:
    # Setup and troubleshooting run alone, as single states: a cv of 0 does not matter there.
    rows = [*_rows(SPREAD), ("3", "A0", 1.0)]
    spec = load_spec(SPEC)
    path = _write(tmp_path / "r.csv", rows)
    (result,) = measure_experiments(spec, path, options=CONCURRENT, uncertainty=FEW).experiments
    assert result.action_cv["A0"].cv == 0.0 and result.action_cv["A0"].source == "measured"
    assert result.apr == pytest.approx(_by_hand(rows, SPREAD), rel=1e-12)


def test_json_and_csv_report_the_cv_of_each_action(tmp_path: Path) -> None:
    path = _write(tmp_path / "r.csv", _rows(SPREAD))
    args = ["evaluate", str(SPEC), "--data", str(path), "--semantics", "concurrent"]
    args += ["--draws", "100"]
    doc = json.loads(run_cli(*args, "-f", "json").stdout)
    (first,) = doc["results"]
    assert first["action_cv"]["A4"]["source"] == "measured"
    assert first["action_cv"]["A4"]["observations"] == 3
    assert first["action_cv"]["A4"]["cv"] == pytest.approx(0.75, rel=1e-12)
    assert first["action_cv"]["A0"] == {"cv": 1.0, "source": "spec", "observations": 1}
    table = list(csv.DictReader(io.StringIO(run_cli(*args, "-f", "csv").stdout)))
    assert float(table[0]["A10_cv"]) == pytest.approx(0.95, rel=1e-12)
    assert table[0]["A10_cv_source"] == "measured" and table[0]["A11_cv_source"] == "spec"
    thesis = json.loads(
        run_cli("evaluate", str(SPEC), "--data", str(path), "--draws", "100", "-f", "json").stdout
    )
    assert thesis["results"][0]["action_cv"] == {}
    plain = run_cli("evaluate", str(SPEC), "--data", str(path), "--draws", "100", "-f", "csv")
    assert "_cv" not in plain.stdout.splitlines()[0]


def test_text_and_markdown_show_the_cvs_and_what_the_sub_plan_columns_are(
    tmp_path: Path,
) -> None:
    """The cvs the concurrent APR used, worked out here with :mod:`statistics`, in both forms.

    The thesis semantics shows neither (it uses no cv).
    """
    rows = _rows(SPREAD)
    path = _write(tmp_path / "r.csv", rows)
    args = ["evaluate", str(SPEC), "--data", str(path), "--semantics", "concurrent"]
    args += ["--draws", "100"]
    text = run_cli(*args).stdout
    flat = " ".join(text.split())
    a4 = [t for _, x, t in rows if x == "A4"]
    a4_cv = statistics.stdev(a4) / statistics.mean(a4)
    assert f"e1: A1 {SPREAD['A1']:.3g}, A2 {SPREAD['A2']:.3g}," in flat
    assert f"A4 {a4_cv:.3g}," in flat and "A0 1 (spec), A11 1 (spec)" in flat
    assert "note: sum t and prod r are the thesis structure's" in flat
    added = "  note:" + text.split("  note:")[1].split("\n\n")[0]
    assert max(len(line) for line in added.splitlines()) <= 100
    markdown = run_cli(*args, "-f", "markdown").stdout
    assert f"| e1 | A4 | {a4_cv:.3g} | measured | 3 |" in markdown
    assert "| e1 | A11 | 1 | spec | 0 |" in markdown
    assert "The table's Σt and Πr are the thesis structure's" in markdown
    thesis = run_cli("evaluate", str(SPEC), "--data", str(path), "--draws", "100")
    assert "cv (" not in thesis.stdout and "note: sum t" not in thesis.stdout


def test_an_action_measured_at_zero_seconds_keeps_the_specs_cv(tmp_path: Path) -> None:
    # A mean time of 0 has no cv (sd / mean is 0 / 0): the spec's cv stands in.
    rows = [(rep, a, 0.0 if a == "A5" else t) for rep, a, t in _rows(SPREAD)]
    spec = load_spec(SPEC)
    path = _write(tmp_path / "r.csv", rows)
    (result,) = measure_experiments(spec, path, options=CONCURRENT, uncertainty=FEW).experiments
    assert result.action_cv["A5"] == ActionCv(action_cv(spec.model, "A5"), "spec", 3)
    assert result.action_cv["A4"].source == "measured"


def test_an_exact_answer_out_of_reach_names_the_experiment(tmp_path: Path) -> None:
    spec = load_spec(SPEC)
    path = _write(tmp_path / "r.csv", _rows(SPREAD))
    options = EvaluationOptions(semantics="concurrent", method="exact", distribution="lognormal")
    with pytest.raises(
        ExactUnavailable, match=r"^no exact answer for experiment 'e1': its times are lognormal"
    ):
        measure_experiments(spec, path, options=options, uncertainty=FEW)
