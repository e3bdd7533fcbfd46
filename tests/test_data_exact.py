"""evaluate --data on CSVs small enough to check by hand.

Every expected value below is worked out in the test from the rows it writes,
with exact fractions and the thesis chain's renewal argument, never read back
from the code under test:

One cycle starts when sub-plan 1 starts.  It takes ``tau_1``; with probability
``r_1`` sub-plan 2 follows (``tau_2``), and so on.  A failed check before the
last sub-plan sends the cell through troubleshooting and setup (``t_R + t_0``);
the last sub-plan's outcome returns straight to sub-plan 1.  So, with
``P = r_1 ... r_m`` and ``P_(<j) = r_1 ... r_(j-1)``,

    APR = P / (sum_j P_(<j) tau_j + (1 - P_(<m)) (t_R + t_0)).
"""

from __future__ import annotations

import csv
import io
import json
import warnings
from fractions import Fraction as F
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.data.experiments import measure_experiments
from collabassess.engine.check import load_spec, load_spec_text
from collabassess.exception import DataError, DataWarning
from collabassess.results import MeasuredStudy
from collabassess.taskspec.spec import Spec
from tests.conftest import SPECS, run_cli

#: Setup S, troubleshooting T, then A, check C (r 0.9), B, check D (r 0.8), E:
#: three sub-plans, SP1 = A C, SP2 = B D and SP3 = E (a plan may not end on a check).
SERIES_SPEC = """
version: 1
task: {name: two-checks, goal: Check twice.}
agents:
  R1: {type: robot, manipulators: [arm], cost_per_second: 0.002, investment: 40000}
actions:
  S: {kind: setup, time: 2.0}
  T: {kind: troubleshooting, time: 8.0}
  A: {time: 1.0}
  C: {time: 0.5, success: 0.9, detection: true}
  B: {time: 3.0}
  D: {time: 0.25, success: 0.8, detection: true}
  E: {time: 0.5}
  U: {time: 4.0}
task_plans:
  P:
    agent: R1
    pattern: non-collaboration
    sequence: [A, C, B, D, E]
  Q:
    agent: R1
    pattern: non-collaboration
    sequence: [A, C, U, B, D, E]
"""

HEADER = "experiment,replicate,action,time,success,task_plan\n"

#: Three episodes: a good one, one failing at C (troubleshooting 8, setup 3),
#: one failing at D (troubleshooting 6).  Setup runs first, as in a real session.
THREE_EPISODES = [
    ("1", "S", "2.0", "1"),
    ("1", "A", "1.0", "1"),
    ("1", "C", "0.5", "1"),
    ("1", "B", "3.0", "1"),
    ("1", "D", "0.25", "1"),
    ("1", "E", "0.5", "1"),
    ("2", "A", "1.5", "1"),
    ("2", "C", "0.75", "0"),
    ("2", "T", "8.0", "1"),
    ("2", "S", "3.0", "1"),
    ("3", "A", "0.5", "1"),
    ("3", "C", "0.25", "1"),
    ("3", "B", "2.0", "1"),
    ("3", "D", "0.5", "0"),
    ("3", "T", "6.0", "1"),
]


def _csv(rows: list[tuple[str, str, str, str]], plan: str = "P", name: str = "e1") -> str:
    return HEADER + "".join(f"{name},{rep},{a},{t},{ok},{plan}\n" for rep, a, t, ok in rows)


def _thesis_apr(tau: list[F], r: list[F], t0: F, t_r: F) -> F:
    reached, cycle = F(1), F(0)
    for tau_j, r_j in zip(tau, r, strict=True):
        cycle += reached * tau_j
        last_reached, reached = reached, reached * r_j
    return reached / (cycle + (1 - last_reached) * (t_r + t0))


def _exact(value: float, expected: F) -> None:
    assert value == pytest.approx(float(expected), rel=1e-14, abs=0)


@pytest.fixture(scope="module")
def series_spec() -> Spec:
    return load_spec_text(SERIES_SPEC, "two-checks.yaml")


def _measure(spec: Spec, tmp_path: Path, text: str) -> MeasuredStudy:
    path = tmp_path / "runs.csv"
    path.write_text(text)
    return measure_experiments(spec, path)


def test_three_episodes_by_hand(series_spec: Spec, tmp_path: Path) -> None:
    study = _measure(series_spec, tmp_path, _csv(THREE_EPISODES))
    (result,) = study.experiments
    # Means over attempts: A (1 + 1.5 + 0.5)/3, C (0.5 + 0.75 + 0.25)/3, B (3 + 2)/2,
    # D (0.25 + 0.5)/2, E 0.5; setup (2 + 3)/2, troubleshooting (8 + 6)/2.
    a, c, b, d, e = F(1), F(1, 2), F(5, 2), F(3, 8), F(1, 2)
    t0, t_r = F(5, 2), F(7)
    # C: 2 successes of 3 attempts; D: 1 of 2 attempts (3 episodes would give 1/3).
    r1, r2 = F(2, 3), F(1, 2)
    assert result.attempts == {"S": 2, "A": 3, "C": 3, "B": 2, "D": 2, "E": 1, "T": 2}
    assert result.episodes == 3
    for action, mean in {"A": a, "C": c, "B": b, "D": d, "E": e}.items():
        _exact(result.action_times[action], mean)
    _exact(result.action_success["C"], r1)
    _exact(result.action_success["D"], r2)
    _exact(result.action_success["E"], F(1))
    _exact(result.setup_time, t0)
    _exact(result.troubleshooting_time, t_r)
    assert [s.actions for s in result.subplans] == [["A", "C"], ["B", "D"], ["E"]]
    for sub, time, success in zip(result.subplans, [a + c, b + d, e], [r1, r2, F(1)], strict=True):
        _exact(sub.time, time)
        _exact(sub.success, success)
    apr = _thesis_apr([a + c, b + d, e], [r1, r2, F(1)], t0, t_r)
    # 1/3 over 3/2 + (2/3)(23/8) + (1/3)(1/2) + (2/3)(19/2)
    assert apr == F(4, 119)
    _exact(result.apr, apr)
    _exact(result.apr_per_hour, apr * 3600)
    _exact(result.success, r1 * r2)
    _exact(result.total_time, a + c + b + d + e + t0 + t_r)
    # One good product in 7.25 + 13.25 + 9.25 s of observed time.
    assert result.good_products == 1
    assert result.episode_good == [1, 0, 0]
    assert result.episode_time == [7.25, 13.25, 9.25]
    _exact(result.observed_time, F(119, 4))
    _exact(result.throughput, F(4, 119))
    assert result.unmeasured == []
    times = [(e.replicate, e.subplan, e.time) for e in study.subplan_times]
    assert times == [
        ("1", "SP1", 1.5),
        ("1", "SP2", 3.25),
        ("1", "SP3", 0.5),
        ("2", "SP1", 2.25),
        ("3", "SP1", 0.75),
        ("3", "SP2", 2.5),
    ]


def test_stationary_distribution_by_hand(series_spec: Spec, tmp_path: Path) -> None:
    """pi of (S0 setup, S1..S3 sub-plans, S4 troubleshooting): time shares of a cycle."""
    (result,) = _measure(series_spec, tmp_path, _csv(THREE_EPISODES)).experiments
    tau1, tau2, tau3, t0, t_r, r1, r2 = F(3, 2), F(23, 8), F(1, 2), F(5, 2), F(7), F(2, 3), F(1, 2)
    failed = 1 - r1 * r2
    cycle = tau1 + r1 * tau2 + r1 * r2 * tau3 + failed * (t_r + t0)
    shares = {
        "S0": failed * t0 / cycle,
        "S1": tau1 / cycle,
        "S2": r1 * tau2 / cycle,
        "S3": r1 * r2 * tau3 / cycle,
        "S4": failed * t_r / cycle,
    }
    by_state = dict(zip(result.states, result.stationary, strict=True))
    assert set(by_state) == set(shares)
    for state, share in shares.items():
        assert by_state[state] == pytest.approx(float(share), rel=1e-12)


def test_truncated_episode_is_not_a_product(series_spec: Spec, tmp_path: Path) -> None:
    """An episode cut off before D (no failure seen) yields nothing and no SP2 time."""
    rows = [*THREE_EPISODES[:6], ("2", "A", "1.0", "1"), ("2", "C", "0.5", "1")]
    rows.append(("2", "B", "2.0", "1"))
    study = _measure(series_spec, tmp_path, _csv(rows))
    (result,) = study.experiments
    assert result.episode_good == [1, 0]
    assert result.good_products == 1
    assert [(e.replicate, e.subplan) for e in study.subplan_times] == [
        ("1", "SP1"),
        ("1", "SP2"),
        ("1", "SP3"),
        ("2", "SP1"),
    ]
    # Observed: 7.25 + (1 + 0.5 + 2); B's mean is (3 + 2)/2 over its two attempts.
    _exact(result.observed_time, F(43, 4))
    _exact(result.throughput, F(4, 43))
    _exact(result.action_times["B"], F(5, 2))
    # D was attempted once, and succeeded.
    _exact(result.action_success["D"], F(1))


def test_an_episode_cut_off_in_the_middle_is_counted_and_warned(
    series_spec: Spec, tmp_path: Path
) -> None:
    """Episode 2 stops after B with no failure, and episode 3 follows: a lost row, likely.

    It is counted as the last episode of an experiment is (an attempt that
    yielded nothing), and the warning names its last row (line 10: header,
    six rows of episode 1, then A, C and B) and the action it stopped before.
    """
    cut = [("2", "A", "1.0", "1"), ("2", "C", "0.5", "1"), ("2", "B", "2.0", "1")]
    third = [("3", "A", "1.0", "1"), ("3", "C", "0.5", "0"), ("3", "T", "8.0", "1")]
    path = tmp_path / "runs.csv"
    path.write_text(_csv([*THREE_EPISODES[:6], *cut, *third]))
    with pytest.warns(DataWarning) as caught:
        study = measure_experiments(series_spec, path)
    (warning,) = caught
    text = str(warning.message)
    assert text.startswith(f"{path}:10:3: action: warning[cut-off-episode]: ")
    assert "episode '2' of 'e1' stops after 'B' before 'D' ran" in text
    assert "\n    hint: if its last rows were lost, add them" in text
    (result,) = study.experiments
    assert result.episode_good == [1, 0, 0]
    assert result.attempts["A"] == 3 and result.attempts["B"] == 2
    assert [f.code for f in result.findings] == ["cut-off-episode"]
    # Counted as at the end: observed time 7.25 + (1 + 0.5 + 2) + (1 + 0.5 + 8).
    _exact(result.observed_time, F(81, 4))


def test_no_warning_where_a_stop_is_no_sign_of_a_lost_row(
    series_spec: Spec, tmp_path: Path
) -> None:
    """The last episode cut off, every episode of plan Q stopping before the unmeasured U,
    a stop in a plan whose check D the data never shows (it may have failed there), and
    a replicate of setup rows alone."""
    last_cut = [*THREE_EPISODES, ("4", "A", "1.0", "1"), ("4", "C", "0.5", "1")]
    q_plan = _csv(THREE_EPISODES, plan="Q")
    no_d = [r for r in THREE_EPISODES if r[1] not in {"D", "E"}]
    no_d_cut = [*no_d[:3], *no_d[3:5], ("4", "A", "1.0", "1"), *no_d[5:]]
    setup_first = _csv([("0", "S", "2.0", "1"), *THREE_EPISODES])  # the first setup on its own
    for text in (_csv(last_cut), q_plan, _csv(no_d_cut), setup_first):
        with warnings.catch_warnings():
            warnings.simplefilter("error", DataWarning)
            _measure(series_spec, tmp_path, text)


def test_the_cut_off_warning_reaches_the_command_line(tmp_path: Path) -> None:
    """``evaluate --data`` shows the finding as the errors are shown, and still answers."""
    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    cut = [("0", "A", "1.0", "1"), ("0", "C", "0.5", "1")]
    (tmp_path / "runs.csv").write_text(_csv([*cut, *THREE_EPISODES]))
    done = run_cli("evaluate", "two-checks.yaml", "--data", "runs.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "runs.csv:3:3: action: warning[cut-off-episode]: episode '0'" in done.stderr
    assert "    hint: if its last rows were lost" in done.stderr
    assert "Traceback" not in done.stderr
    document = json.loads(
        run_cli(
            "evaluate", "two-checks.yaml", "--data", "runs.csv", "-f", "json", cwd=tmp_path
        ).stdout
    )
    assert [w["code"] for w in document["warnings"]] == ["cut-off-episode"]
    assert [w["line"] for w in document["warnings"]] == [3]
    # The verdict counts it, located in the data (not sent to ``validate`` on the CSV).
    assert "warnings   1 warning(s) affect these experiments" in done.stdout
    assert "warning[cut-off-episode] runs.csv:3: episode '0'" in done.stdout
    assert "validate runs.csv" not in done.stdout
    # -q shows no warning, the data's as the spec's; the verdict still counts it.
    quiet = run_cli("evaluate", "two-checks.yaml", "--data", "runs.csv", "-q", cwd=tmp_path)
    assert quiet.returncode == 0 and "cut-off-episode" not in quiet.stderr
    assert "warnings   1 warning(s) affect these experiments" in quiet.stdout


def test_the_cut_off_warning_made_an_error_is_a_finding_not_a_crash(tmp_path: Path) -> None:
    """``-W error`` makes the library's warning an error: exit 1, the finding, no bug report."""
    import subprocess
    import sys

    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    cut = [("0", "A", "1.0", "1"), ("0", "C", "0.5", "1")]
    (tmp_path / "runs.csv").write_text(_csv([*cut, *THREE_EPISODES]))
    command = ["evaluate", "two-checks.yaml", "--data", "runs.csv"]
    done = subprocess.run(
        [sys.executable, "-W", "error::UserWarning", "-m", "collabassess", *command],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1, done.stderr
    assert "error (a warning made an error): runs.csv:3:3" in done.stderr
    assert "internal error" not in done.stderr and "Traceback" not in done.stderr
    # -q hides what is shown, not what fails: still exit 1 (it used to be 0).
    quiet = subprocess.run(
        [sys.executable, "-W", "error", "-m", "collabassess", *command, "-q"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert quiet.returncode == 1 and "runs.csv:3:3" in quiet.stderr, quiet.stderr


def test_strict_counts_the_data_s_warnings(tmp_path: Path) -> None:
    """``evaluate --strict`` exits 1 on a warning about the data's rows, as on a spec's."""
    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    cut = [("0", "A", "1.0", "1"), ("0", "C", "0.5", "1")]
    (tmp_path / "runs.csv").write_text(_csv([*cut, *THREE_EPISODES]))
    command = ["evaluate", "two-checks.yaml", "--data", "runs.csv", "--strict"]
    done = run_cli(*command, cwd=tmp_path)
    assert done.returncode == 1 and "warning[cut-off-episode]" in done.stderr
    assert done.stdout == ""  # nothing is reported, as --strict does on a spec's warning
    assert run_cli(*command, "--ignore", "cut-off-episode", cwd=tmp_path).returncode == 0
    (tmp_path / "clean.csv").write_text(_csv(THREE_EPISODES))
    clean = ["evaluate", "two-checks.yaml", "--data", "clean.csv", "--strict"]
    assert run_cli(*clean, cwd=tmp_path).returncode == 0


def test_where_the_time_goes_in_a_measured_experiment_by_hand(
    series_spec: Spec, tmp_path: Path
) -> None:
    """Shares of the measured chain by the renewal argument; E[N(T)] / T tends to its APR.

    Sub-plan j is worked on P_(<j) tau_j per cycle, and that work ends in a good
    product with G_j = r_j ... r_m; setup and troubleshooting take
    (1 - P_(<m)) t_0 and (1 - P_(<m)) t_R.
    """
    from collabassess.engine.decision import DecisionRequest, experiment_decision

    (result,) = _measure(series_spec, tmp_path, _csv(THREE_EPISODES)).experiments
    tau, r = [F(3, 2), F(23, 8), F(1, 2)], [F(2, 3), F(1, 2), F(1)]
    t0, t_r = F(5, 2), F(7)
    reach = [F(1), r[0], r[0] * r[1]]
    ends_good = [r[0] * r[1], r[1], F(1)]
    failed = 1 - reach[2]
    cycle = sum(p * t for p, t in zip(reach, tau, strict=True)) + failed * (t0 + t_r)
    work = [p * t / cycle for p, t in zip(reach, tau, strict=True)]
    decision = experiment_decision(result, DecisionRequest(horizon=1e5, shares=True))
    s = decision.time_shares
    assert s is not None and decision.agents is None
    _exact(s.setup, failed * t0 / cycle)
    _exact(s.troubleshooting, failed * t_r / cycle)
    _exact(s.productive, sum(w * g for w, g in zip(work, ends_good, strict=True)))
    _exact(s.wasted, sum(w * (1 - g) for w, g in zip(work, ends_good, strict=True)))
    assert decision.oee is not None
    _exact(decision.oee.oee, _thesis_apr(tau, r, t0, t_r) * sum(tau))
    assert decision.horizon is not None
    assert decision.horizon.expected / 1e5 == pytest.approx(result.apr, rel=1e-3)
    assert decision.label == "e1 (P)"


def test_a_report_gives_where_the_time_goes_in_the_measured_experiments(tmp_path: Path) -> None:
    """report.md and report.html carry the measured experiments' shares and parts in 8 h."""
    from collabassess.engine.decision import DecisionRequest, experiment_decision
    from tests.conftest import FIXTURES

    spec = FIXTURES / "specs" / "arm-and-person.yaml"
    runs = FIXTURES / "trials" / "arm-and-person-runs.csv"
    out = tmp_path / "report"
    flags = ("--horizon", "8h", "--target", "1700", "--html", "--no-plots", "-q")
    done = run_cli("report", str(spec), "--data", str(runs), "-o", str(out), *flags)
    assert done.returncode == 0, done.stderr
    markdown = (out / "report.md").read_text()
    assert "#### Parts in 8 h from cold, measured" in markdown
    study = measure_experiments(load_spec(spec), runs)
    request = DecisionRequest(horizon=8 * 3600.0, target=1700, shares=True)
    for experiment in study.experiments:
        d = experiment_decision(experiment, request)
        assert d.horizon is not None and d.time_shares is not None
        row = f"| {d.label} | {d.horizon.expected:.2f} | {d.horizon.sd:.2f} |"
        assert row in markdown, row
        shares = f"| {d.label} | {100 * d.time_shares.setup:.2f} |"
        assert shares in markdown, shares
    html = (out / "report.html").read_text()
    assert "<caption>Where the time goes (long-run shares), measured</caption>" in html


def test_a_horizon_table_of_experiments_computed_two_ways_says_each_way(
    series_spec: Spec, tmp_path: Path
) -> None:
    """z never passes C (no good product can come), g always passes: one note per row."""
    from collabassess.engine.decision import DecisionRequest, experiment_decision
    from collabassess.report.decision import horizon_table

    never = [
        (str(k), a, t, ok)
        for k in (1, 2, 3)
        for a, t, ok in (("A", "1.0", "1"), ("C", "0.5", "0"), ("T", "8", "1"), ("S", "2", "1"))
    ]
    always = [
        (str(k), a, t, "1")
        for k in (1, 2, 3)
        for a, t in (("A", "1.0"), ("C", "0.5"), ("B", "3"), ("D", "0.25"), ("E", "0.5"))
    ]
    study = _measure(
        series_spec, tmp_path, _csv(never, name="z") + _csv(always, name="g")[len(HEADER) :]
    )
    decisions = [
        experiment_decision(e, DecisionRequest(horizon=8 * 3600.0)) for e in study.experiments
    ]
    methods = [d.horizon.method for d in decisions if d.horizon is not None]
    assert len(set(methods)) == 2
    note = horizon_table(decisions).note
    assert note == f"Computed by: z (P): {methods[0]}; g (P): {methods[1]}."


def test_evaluate_data_gives_the_shares_and_the_horizon_in_every_format(tmp_path: Path) -> None:
    """``evaluate --data --shares --horizon 8h``: the figures of the hand-checked chain.

    The shares are those worked out by hand above (renewal argument); each
    format carries them, the JSON validates against the shipped schema, and
    the concurrent semantics is refused.
    """
    from tests.test_json_contract import check

    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    (tmp_path / "runs.csv").write_text(_csv(THREE_EPISODES))
    tau, r = [F(3, 2), F(23, 8), F(1, 2)], [F(2, 3), F(1, 2), F(1)]
    t0, t_r, failed = F(5, 2), F(7), 1 - F(2, 3) * F(1, 2)
    cycle = tau[0] + r[0] * tau[1] + r[0] * r[1] * tau[2] + failed * (t0 + t_r)
    setup = failed * t0 / cycle
    args = ["evaluate", "two-checks.yaml", "--data", "runs.csv", "--shares", "--horizon", "8h"]
    document = check(run_cli(*args, "-f", "json", cwd=tmp_path).stdout, "evaluate-data")
    (result,) = document["results"]
    _exact(result["time_shares"]["setup"], setup)
    assert result["agents"] is None and result["horizon"]["seconds"] == 8 * 3600
    assert (
        document["decision"]["shares"] is True and document["decision"]["horizon_seconds"] == 28800
    )
    plain = check(
        run_cli(
            "evaluate", "two-checks.yaml", "--data", "runs.csv", "-f", "json", cwd=tmp_path
        ).stdout,
        "evaluate-data",
    )
    assert plain["decision"] is None and plain["results"][0]["time_shares"] is None
    rows = list(csv.DictReader(io.StringIO(run_cli(*args, "-f", "csv", cwd=tmp_path).stdout)))
    _exact(float(rows[0]["share_setup"]), setup)
    assert float(rows[0]["horizon_expected"]) == result["horizon"]["expected"]
    text = run_cli(*args, cwd=tmp_path).stdout
    assert "Where the time goes (long-run shares), measured" in text
    assert f"{100 * float(setup):.2f}" in text and "Parts in 8 h from cold, measured" in text
    markdown = run_cli(*args, "-f", "markdown", cwd=tmp_path).stdout
    assert "## Where the time goes (long-run shares), measured" in markdown
    refused = run_cli(*args, "--semantics", "concurrent", cwd=tmp_path)
    assert refused.returncode == 2
    assert "--shares with --data comes from the thesis chain" in refused.stderr or (
        "--horizon with --data comes from the thesis chain" in refused.stderr
    )


def test_decision_csv_keeps_a_quoted_line_break_in_its_row(tmp_path: Path) -> None:
    """An experiment named across two lines (a quoted cell) keeps one row and its columns.

    The decision columns were appended to the text's lines, so the name's
    line break split its row in two and the columns landed in the middle.
    """
    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    rows = "".join(f'"cell\nA",{rep},{a},{t},{ok},P\n' for rep, a, t, ok in THREE_EPISODES)
    (tmp_path / "runs.csv").write_text(
        HEADER + rows + _csv(THREE_EPISODES, name="plain")[len(HEADER) :]
    )
    args = ["evaluate", "two-checks.yaml", "--data", "runs.csv", "--shares", "--horizon", "8h"]
    done = run_cli(*args, "-f", "csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = list(csv.DictReader(io.StringIO(done.stdout)))
    assert [row["experiment"] for row in table] == ["cell\nA", "plain"]
    # the same episodes under two names: the same figures, in every column
    assert table[0] == {**table[1], "experiment": "cell\nA"}
    assert float(table[0]["share_setup"]) > 0 and float(table[0]["horizon_expected"]) > 0


def test_measured_shares_refuse_the_concurrent_semantics(series_spec: Spec, tmp_path: Path) -> None:
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.engine.decision import DecisionRequest, experiment_decision
    from collabassess.exception import AnalysisError

    path = tmp_path / "runs.csv"
    path.write_text(_csv(THREE_EPISODES))
    options = EvaluationOptions(semantics="concurrent")
    (result,) = measure_experiments(series_spec, path, options=options).experiments
    with pytest.raises(AnalysisError, match="thesis chain of their measured information"):
        experiment_decision(result, DecisionRequest(shares=True))


def test_unmeasured_action_keeps_its_nominal_values(series_spec: Spec, tmp_path: Path) -> None:
    """Plan Q has U, which the data never shows: U keeps its spec time of 4 s."""
    rows = [(rep, act, t, ok) for rep, act, t, ok in THREE_EPISODES]
    (result,) = _measure(series_spec, tmp_path, _csv(rows, plan="Q")).experiments
    assert result.unmeasured == ["U"]
    assert "U" not in result.attempts
    _exact(result.action_times["U"], F(4))
    # SP2 = U B D (U is between the checks).
    _exact(result.subplans[1].time, F(4) + F(5, 2) + F(3, 8))
    tau = [F(3, 2), F(4) + F(23, 8), F(1, 2)]
    apr = _thesis_apr(tau, [F(2, 3), F(1, 2), F(1)], F(5, 2), F(7))
    _exact(result.apr, apr)
    # No episode ran U, so none of them is a good product (the plan needs U).
    assert result.episode_good == [0, 0, 0]


def test_detection_rate_of_a_nominal_detection(series_spec: Spec, tmp_path: Path) -> None:
    """A check that never appears keeps its spec success rate."""
    rows = [r for r in THREE_EPISODES if r[1] not in {"B", "D", "E"}]
    (result,) = _measure(series_spec, tmp_path, _csv(rows)).experiments
    _exact(result.action_success["D"], F(4, 5))
    _exact(result.action_times["D"], F(1, 4))
    _exact(result.action_times["B"], F(3))
    assert result.unmeasured == ["B", "D", "E"]


def test_an_action_after_the_failure_is_refused(series_spec: Spec, tmp_path: Path) -> None:
    rows = [*THREE_EPISODES[:8], ("2", "B", "3.0", "1")]
    with pytest.raises(DataError) as info:
        _measure(series_spec, tmp_path, _csv(rows))
    (d,) = info.value.diagnostics
    assert (d.code, d.line) == ("after-failure", 10)
    assert "line 9" in d.message


def test_dual_arm_critical_path_by_hand(tmp_path: Path) -> None:
    """Figure 3.4: SP1 = A1 + A5 + max(A2 + A3, A4), SP2 = max(A6 + A7, A8 + A9) + A10."""
    spec = load_spec(SPECS / "rrc-internal.yaml")
    good = [("A1", "1.0"), ("A2", "2.0"), ("A3", "1.0"), ("A4", "2.5"), ("A5", "0.5")]
    good += [("A6", "1.0"), ("A7", "1.5"), ("A8", "0.5"), ("A9", "1.0"), ("A10", "1.0")]
    # Episode 2: A3 fails; the other arm's A4 still finishes (it does not depend on A3).
    bad = [("A1", "2.0"), ("A2", "1.0"), ("A3", "2.0"), ("A4", "3.5")]
    rows = [("1", a, t, "1") for a, t in good]
    rows += [("2", a, t, "0" if a == "A3" else "1") for a, t in bad]
    rows += [("2", "A11", "6.0", "1"), ("2", "A0", "1.0", "1")]
    study = _measure(spec, tmp_path, _csv(rows, plan="R2"))
    (result,) = study.experiments
    t = {
        a: F(sum(F(v) for x, v in good + bad if x == a), sum(x == a for x, _ in good + bad))
        for a in ["A1", "A2", "A3", "A4", "A5", "A6", "A7", "A8", "A9", "A10"]
    }
    sp1 = t["A1"] + t["A5"] + max(t["A2"] + t["A3"], t["A4"])
    sp2 = max(t["A6"] + t["A7"], t["A8"] + t["A9"]) + t["A10"]
    _exact(result.subplans[0].time, sp1)
    _exact(result.subplans[1].time, sp2)
    # SP1's success is r3 * r5: A3 1 of 2, A5 1 of 1.
    _exact(result.subplans[0].success, F(1, 2))
    _exact(result.subplans[1].success, F(1))
    _exact(result.apr, _thesis_apr([sp1, sp2], [F(1, 2), F(1)], F(1), F(6)))
    # Episode 1 in wall-clock time: 1 + max(2 + 1, 2.5) + 0.5 = 4.5, then
    # max(1 + 1.5, 0.5 + 1) + 1 = 3.5.  Episode 2: A1 then max(1 + 2, 3.5) (the
    # failed sub-plan counts up to its failure), then 6 + 1 alone.
    assert result.episode_time == [8.0, 2.0 + 3.5 + 7.0]
    assert [(e.replicate, e.subplan, e.time) for e in study.subplan_times] == [
        ("1", "SP1", 4.5),
        ("1", "SP2", 3.5),
    ]
    _exact(result.throughput, F(2, 41))  # one product in 8 + 12.5 s


def test_cli_fields_by_hand(tmp_path: Path) -> None:
    """The CSV and JSON of evaluate --data carry the same hand-checked numbers."""
    spec_path = tmp_path / "two-checks.yaml"
    spec_path.write_text(SERIES_SPEC)
    data = tmp_path / "runs.csv"
    data.write_text(_csv(THREE_EPISODES))
    out = run_cli("evaluate", str(spec_path), "--data", str(data), "-f", "csv", "--draws", "100")
    assert out.returncode == 0, out.stderr
    (row,) = list(csv.DictReader(io.StringIO(out.stdout)))
    assert float(row["apr"]) == pytest.approx(4 / 119, rel=1e-14)
    assert float(row["SP2_success"]) == 0.5
    assert float(row["SP1_time"]) == 1.5
    assert float(row["total_time"]) == 14.375
    assert float(row["apr_low"]) <= 4 / 119 <= float(row["apr_high"])
    out = run_cli("evaluate", str(spec_path), "--data", str(data), "-f", "json", "--draws", "100")
    (doc,) = json.loads(out.stdout)["results"]
    assert doc["setup_time"] == 2.5 and doc["troubleshooting_time"] == 7.0
    assert doc["good_products"] == 1 and doc["episodes"] == 3
    assert doc["apr_per_hour"] == pytest.approx(3600 * 4 / 119, rel=1e-14)
    assert doc["throughput"] == pytest.approx(4 / 119, rel=1e-14)
    assert doc["observed_time"] == 29.75
    assert [s["success"] for s in doc["subplans"]] == pytest.approx([2 / 3, 0.5, 1.0], rel=1e-15)


def test_success_spellings_and_several_experiments(series_spec: Spec, tmp_path: Path) -> None:
    """true/false, 1.0/0.0 and True/False read as 1/0; experiments keep their own tallies."""
    spelled = {"1": "true", "0": "false"}
    words = [(rep, a, t, spelled[ok]) for rep, a, t, ok in THREE_EPISODES]
    floats = [(rep, a, t, ok + ".0") for rep, a, t, ok in THREE_EPISODES]
    capital = [(rep, a, t, spelled[ok].capitalize()) for rep, a, t, ok in THREE_EPISODES]
    text = _csv(words, name="w") + "".join(
        _csv(rows, name=name).split("\n", 1)[1] for rows, name in ((floats, "f"), (capital, "c"))
    )
    seen: list[tuple[int, int, str]] = []
    path = tmp_path / "runs.csv"
    path.write_text(text)
    study = measure_experiments(series_spec, path, progress=lambda *a: seen.append(a))
    assert [e.experiment for e in study.experiments] == ["w", "f", "c"]
    assert seen == [(1, 3, "w"), (2, 3, "f"), (3, 3, "c")]
    for result in study.experiments:
        _exact(result.apr, F(4, 119))
        assert result.attempts["C"] == 3 and result.episode_good == [1, 0, 0]
    assert study.metadata_columns == ["task_plan"]
    assert study.file == str(path)
    first = study.experiments[0]
    assert (first.metadata, first.task_plan, first.variant) == ({"task_plan": "P"}, "P", {})
    assert first.semantics == "thesis"
    assert len(study.subplan_times) == 3 * 6


def test_only_the_named_task_plans_are_kept(series_spec: Spec, tmp_path: Path) -> None:
    from collabassess.exception import SelectionError

    path = tmp_path / "runs.csv"
    path.write_text(
        _csv(THREE_EPISODES, name="p") + _csv(THREE_EPISODES, "Q", "q").split("\n", 1)[1]
    )
    kept = measure_experiments(series_spec, path, task_plans=["Q"])
    assert [e.experiment for e in kept.experiments] == ["q"]
    assert {e.experiment for e in kept.subplan_times} == {"q"}
    both = measure_experiments(series_spec, path)
    assert [e.experiment for e in both.experiments] == ["p", "q"]
    with pytest.raises(SelectionError, match="'R' is not a task plan of this spec; it has P, Q"):
        measure_experiments(series_spec, path, task_plans=["R"])


def test_a_file_for_several_plans_needs_a_task_plan_column(
    series_spec: Spec, tmp_path: Path
) -> None:
    path = tmp_path / "runs.csv"
    path.write_text("experiment,replicate,action,time,success\ne1,1,A,1.0,1\n")
    with pytest.raises(DataError) as info:
        measure_experiments(series_spec, path)
    (d,) = info.value.diagnostics
    assert (d.code, d.line) == ("missing-column", 1)
    assert "add a task_plan column with one of P, Q" in d.hint
    single = load_spec_text(SERIES_SPEC.split("  Q:")[0], "one.yaml")
    path.write_text(
        "experiment,replicate,action,time,success\n"
        + "".join(f"e1,{r},{a},{t},{ok}\n" for r, a, t, ok in THREE_EPISODES)
    )
    (result,) = measure_experiments(single, path).experiments
    assert result.task_plan == "P" and result.metadata == {}
    _exact(result.apr, F(4, 119))


@pytest.mark.parametrize(
    ("rows", "code", "line", "column"),
    [
        (["e1,1,A,1.0,1,P", " ,1,A,1.0,1,P"], "empty-cell", 3, "experiment"),
        (["e1,1,A,1.0,1,Z"], "unknown-task-plan", 2, "task_plan"),
        (["e1,1,A,1.0,1,P", "e1,1,A,1.0,0,P"], "failure-not-detection", 3, "success"),
        (["e1,1,A,1.0,1,P", "e1,1,Z9,1.0,1,P"], "unknown-action", 3, "action"),
        (["e1,1,A,1.0,1,P", "e1,1,A,1.0,yes,P"], "bad-success", 3, "success"),
        (["e1,1,A,1.0,1,P", "e1,1,U,1.0,1,P"], "action-not-in-variant", 3, "action"),
        (["e1,1,A,1.0,1,P", "e1,1,C,1.0,0,P", "e1,1,B,1,1,P"], "after-failure", 4, "action"),
        (["e1,1,A,1.0,1,P", "e1,1,C,1.0,1,Q"], "metadata-varies", 3, "task_plan"),
        (["e1,1,S,1.0,1,P", "e1,1,T,1.0,1,P"], "no-episodes", 2, "action"),
        (["e1,1,A,0,1,P", "e1,1,C,0,1,P", "e1,1,B,1,1,P"], "subplan-zero-time", 2, "time"),
    ],
)
def test_a_bad_row_is_located(
    series_spec: Spec, tmp_path: Path, rows: list[str], code: str, line: int, column: str
) -> None:
    """Code, line and column of every refusal; the line is the row's, not the first."""
    path = tmp_path / "runs.csv"
    path.write_text(HEADER + "".join(r + "\n" for r in rows))
    with pytest.raises(DataError) as info:
        measure_experiments(series_spec, path)
    (d,) = info.value.diagnostics
    assert (d.code, d.line, d.dotted_path) == (code, line, column)
    assert d.file == str(path) and d.hint


def test_a_sub_plan_that_takes_no_time_is_refused(series_spec: Spec, tmp_path: Path) -> None:
    rows = [(rep, a, "0" if a in {"A", "C"} else t, ok) for rep, a, t, ok in THREE_EPISODES]
    with pytest.raises(DataError) as info:
        _measure(series_spec, tmp_path, _csv(rows))
    (d,) = info.value.diagnostics
    assert d.code == "subplan-zero-time" and "SP1 of experiment 'e1'" in d.message


def test_interval_settings_and_their_defaults(series_spec: Spec, tmp_path: Path) -> None:
    import numpy as np

    from collabassess.data.experiments import Uncertainty

    assert Uncertainty() == Uncertainty(level=0.95, draws=2000, seed=2026)
    path = tmp_path / "runs.csv"
    path.write_text(_csv(THREE_EPISODES))
    (default,) = measure_experiments(series_spec, path).experiments
    assert default.ci_level == 0.95 and len(default.apr_draws) == 2000
    chosen = Uncertainty(level=0.5, draws=400, seed=7)
    (result,) = measure_experiments(series_spec, path, uncertainty=chosen).experiments
    assert result.ci_level == 0.5 and len(result.apr_draws) == 400
    low, high = np.quantile(result.apr_draws, [0.25, 0.75])
    assert result.apr_ci == (low, high)
    (again,) = measure_experiments(series_spec, path, uncertainty=chosen).experiments
    assert list(again.apr_draws) == list(result.apr_draws)
    other = Uncertainty(level=0.5, draws=400, seed=8)
    (moved,) = measure_experiments(series_spec, path, uncertainty=other).experiments
    assert list(moved.apr_draws) != list(result.apr_draws)


def test_measured_information_through_the_concurrent_chain(
    series_spec: Spec, tmp_path: Path
) -> None:
    """One lane whose last sub-plan cannot fail: both semantics give 4/119."""
    from collabassess.engine.concurrent import EvaluationOptions

    path = tmp_path / "runs.csv"
    path.write_text(_csv(THREE_EPISODES))
    from collabassess.data.experiments import Uncertainty

    options = EvaluationOptions(semantics="concurrent")
    # 100 interval draws, not the default 2000: each solves the chain; only the point is checked.
    few = Uncertainty(draws=100)
    (result,) = measure_experiments(series_spec, path, options=options, uncertainty=few).experiments
    assert result.semantics == "concurrent"
    _exact(result.apr, F(4, 119))
    assert result.states == result.state_meanings and len(result.states) == len(result.stationary)
    assert sum(result.stationary) == pytest.approx(1.0, rel=1e-12)
    assert len(result.states) > 5  # the action-level chain, not the five thesis states


def test_throughput_is_zero_when_no_time_was_observed(series_spec: Spec, tmp_path: Path) -> None:
    """Plan Q measured only by a 0 s B: the sub-plans keep their nominal times (SP2 =
    U 4 + B 0 + D 0.25), no time was observed and nothing was produced."""
    (result,) = _measure(series_spec, tmp_path, _csv([("1", "B", "0", "1")], "Q")).experiments
    assert result.observed_time == 0.0 and result.good_products == 0
    assert result.throughput == 0.0
    _exact(result.subplans[1].time, F(17, 4))
    # Setup S and troubleshooting T never ran either: they keep their nominal times too.
    assert result.unmeasured == ["A", "C", "U", "D", "E", "S", "T"]
    _exact(result.setup_time, F(2))  # the spec's S and T
    _exact(result.troubleshooting_time, F(8))


def test_cells_padded_with_spaces_read_as_written(series_spec: Spec, tmp_path: Path) -> None:
    """' e1 ', ' A ', ' true ', ' P ' are e1, A, true and P (spreadsheets pad cells)."""
    padded = HEADER + "".join(
        f" e1 , {rep} , {a} , {t} , {' true ' if ok == '1' else ' false '} , P \n"
        for rep, a, t, ok in THREE_EPISODES
    )
    study = _measure(series_spec, tmp_path, padded)
    (result,) = study.experiments
    assert result.experiment == "e1" and result.metadata == {"task_plan": "P"}
    _exact(result.apr, F(4, 119))
    assert result.episode_good == [1, 0, 0]
    assert [e.replicate for e in study.subplan_times] == ["1", "1", "1", "2", "3", "3"]


_CELL_TEXT = st.text(alphabet=st.sampled_from(list('ab,"\n\r x')), max_size=6)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.lists(_CELL_TEXT, min_size=1, max_size=4), min_size=1, max_size=6))
def test_csv_records_split_as_the_csv_module_reads(table: list[list[str]]) -> None:
    """Every record of a CSV Python's writer wrote reads back as its own row, whole."""
    from collabassess.report.decision import csv_records

    out = io.StringIO()
    csv.writer(out).writerows(table)  # CRLF records: a cell with CR or LF is quoted
    records = csv_records(out.getvalue())
    whole = list(csv.reader(io.StringIO(out.getvalue(), newline="")))
    assert [next(csv.reader([record])) for record in records] == whole == table
    assert len(records) == len(table)


ZERO_SPEC = """
version: 1
task: {name: zero, goal: A check that fails without its jig.}
agents:
  R1: {type: robot, manipulators: [arm], cost_per_second: 0.002}
actions:
  S: {kind: setup, time: 1.0}
  T: {kind: troubleshooting, time: 5.0}
  A: {time: 1.0}
  C: {time: 0.5, success: 0.5, detection: true}
  B: {time: 2.0}
strategies:
  JIG:
    effects:
      - {change: C, failure_scale: 0.5}
task_plans:
  P:
    agent: R1
    pattern: non-collaboration
    sequence: [A, C, B]
    factors: [JIG]
economics: {profit_per_product: 1.0}
"""


def test_report_data_with_a_strategy_off_that_never_produces(tmp_path: Path) -> None:
    """Without the jig every episode fails at C (APR 0): JIG's change is undefined, not +inf.

    Under ``python -W error`` the division by the zero mean used to be exit 3.
    """
    import subprocess
    import sys

    (tmp_path / "zero.yaml").write_text(ZERO_SPEC)
    header = "experiment,replicate,action,time,success,task_plan,JIG\n"
    rows = [f"off,{k},A,1.0,1,P,off\noff,{k},C,0.5,0,P,off\noff,{k},T,5,1,P,off\n" for k in (1, 2)]
    rows += [f"on,{k},A,1.0,1,P,on\non,{k},C,0.5,1,P,on\non,{k},B,2.0,1,P,on\n" for k in (1, 2)]
    (tmp_path / "runs.csv").write_text(header + "".join(rows))
    done = subprocess.run(
        [
            sys.executable,
            "-W",
            "error",
            "-m",
            "collabassess",
            "report",
            "zero.yaml",
            "--data",
            "runs.csv",
            "-o",
            "out",
            "--no-plots",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert "P: JIG undefined (its mean APR with JIG off is 0)" in markdown
    assert "inf" not in markdown.split("Strategy on vs off")[1].split("##")[0]
    document = json.loads((tmp_path / "out" / "results.json").read_text())
    assert document["strategy_effects"] == {"P": {"JIG": None}}


def test_a_row_that_ends_before_a_needed_column_is_refused(tmp_path: Path) -> None:
    """A lost field is not an empty one: ``5.58`` alone was read as group '' (a group of its own).

    Left-out trailing fields the command does not read still read as empty.
    """
    csv_file = tmp_path / "short.csv"
    csv_file.write_text("weight,group,note\n4.17,ctrl,a\n5.58\n5.1,trt1\n5.0,trt1,\n")
    done = run_cli("compare", str(csv_file), "--response", "weight", "--by", "group")
    assert done.returncode == 2
    assert f"{csv_file}:3:2: group: error[short-row]: the row ends after 1 of the header's 3" in (
        done.stderr
    )
    csv_file.write_text("weight,group,note\n4.17,ctrl,a\n5.58,ctrl\n5.1,trt1\n5.0,trt1,\n")
    read = run_cli("compare", str(csv_file), "--response", "weight", "--by", "group", "-f", "json")
    assert [g["n"] for g in json.loads(read.stdout)["groups"]] == [2, 2]
    # A short row that --where leaves out does not count (a plan without SP5 lacks SP5_*).
    csv_file.write_text("plan,weight,extra\nRS,4.17,1\nRD,5.58\nRS,5.1,2\nRS,5.0,3\n")
    kept = run_cli("compare", str(csv_file), "--response", "extra", "--by", "weight",
                   "--where", "plan=RS", "-f", "json")  # fmt: skip
    assert kept.returncode == 0, kept.stderr
    assert [g["n"] for g in json.loads(kept.stdout)["groups"]] == [1, 1, 1]
    lost_kept = run_cli("compare", str(csv_file), "--response", "extra", "--by", "weight",
                        "--where", "plan=RD")  # fmt: skip
    assert lost_kept.returncode == 2 and "error[short-row]" in lost_kept.stderr
    (tmp_path / "two-checks.yaml").write_text(SERIES_SPEC)
    (tmp_path / "runs.csv").write_text(_csv(THREE_EPISODES) + "e1,4,A\n")
    lost = run_cli("evaluate", "two-checks.yaml", "--data", "runs.csv", cwd=tmp_path)
    assert lost.returncode == 2 and "error[short-row]" in lost.stderr and "'time'" in lost.stderr
