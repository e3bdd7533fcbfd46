"""The crash classes, hangs and unsafe paths a fuzz round found, each kept gone by a test.

Every file these tests write goes into pytest's temporary folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collabassess.fileio import STEM_LIMIT, OutputRefused, file_stem, file_stems
from tests.conftest import SPECS, run_cli

# -- a data value never chooses where a file goes --------------------------------------------


@pytest.fixture
def quick_plots(monkeypatch: pytest.MonkeyPatch) -> None:
    """Plots drawn but not rendered: where the files go is under test, not their pixels."""
    from collabassess.fileio import write_bytes
    from collabassess.report import plots

    def save(plt, fig, path: Path, force: bool = True) -> None:
        plt.close(fig)
        write_bytes(path, b"PNG", force=force)

    monkeypatch.setattr(plots, "_save", save)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=120))
def test_a_file_stem_is_one_plain_name(value: str) -> None:
    stem = file_stem(value)
    assert stem and len(stem) <= STEM_LIMIT
    assert set(stem) <= set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")
    assert ".." not in stem and not stem.startswith((".", "-"))
    assert Path(stem).name == stem


def test_stems_that_would_share_a_file_are_refused() -> None:
    assert file_stems(["RD T1", "RD-T2"], what="cell") == {"RD T1": "RD_T1", "RD-T2": "RD-T2"}
    with pytest.raises(OutputRefused, match=r"'a/b' and 'a b'.*'a_b'"):
        file_stems(["a/b", "a b"], what="cell")
    with pytest.raises(OutputRefused, match="rename one"):
        file_stems(["Ab", "aB"], what="cell")  # one file on a case-insensitive file system


def _grouped_csv(path: Path, values: list[str]) -> Path:
    rng = np.random.default_rng(3)
    lines = ["g,A,B,y"]
    for value in values:
        for a, b in np.ndindex(2, 2):
            for _ in range(2):
                lines.append(f'"{value}",{a},{b},{1 + a + 2 * b + rng.normal(0, 0.1):.4f}')
    path.write_text("\n".join(lines) + "\n")
    return path


def _files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.is_file()}


@pytest.mark.usefixtures("quick_plots")
def test_anova_plots_named_after_data_values_stay_in_the_plot_folder(tmp_path: Path) -> None:
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    data = _grouped_csv(tmp_path / "d.csv", ["../../X", str(tmp_path / "abs")])
    before = _files_under(tmp_path)
    result = run_cli(
        "anova", str(data), "--factors", "A,B", "--response", "y", "--by", "g", "--plot", "p",
        cwd=work,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    new = _files_under(tmp_path) - before
    assert new and all(p.parent == work / "p" for p in new)
    assert {p.name for p in new} >= {"X_pareto.png", f"{file_stem(tmp_path / 'abs')}_pareto.png"}


def test_anova_plot_names_that_collide_are_refused_before_any_plot(tmp_path: Path) -> None:
    data = _grouped_csv(tmp_path / "d.csv", ["a/b", "a b"])
    result = run_cli(
        "anova", str(data), "--factors", "A,B", "--response", "y", "--by", "g",
        "--plot", str(tmp_path / "p"),
    )  # fmt: skip
    assert result.returncode == 2 and "rename one" in result.stderr, result.stderr
    assert not list((tmp_path / "p").glob("*.png"))


@pytest.mark.usefixtures("quick_plots")
def test_report_plots_named_after_data_values_stay_in_the_folder(tmp_path: Path) -> None:
    from collabassess.analysis.anova import factorial_anova
    from collabassess.analysis.study import assess_study
    from collabassess.engine.check import load_spec
    from collabassess.report.study import write_study

    study = assess_study(load_spec(SPECS / "rrc-external.yaml"), None)
    levels = np.array(list(np.ndindex(2, 2)) * 2, dtype=bool)
    y = 1.0 + levels @ np.array([1.0, 2.0]) + np.linspace(-0.1, 0.1, 8)
    one = factorial_anova(y, levels, ["A", "B"], response="apr")
    study.anova = {"../../X": one, "/abs/path": one}
    work = tmp_path / "w" / "a"
    work.mkdir(parents=True)
    precious = work / "X_half_normal.png"
    precious.write_text("precious")
    written = write_study(study, work / "rep", force=False)
    assert precious.read_text() == "precious"
    assert all(work / "rep" in p.parents for p in written)
    assert {p.parent for p in _files_under(tmp_path) - {precious}} == {
        work / "rep",
        work / "rep" / "plots",
    }
    assert (work / "rep" / "plots" / "abs_path_pareto.png").exists()


# -- parallel zero-time lanes: counted in linear work, not 2^lanes --------------------------


def _zero_time_lanes(lanes: int, timed_tail: bool, cv: float = 1.0):
    """Parallel lanes, each a zero-time action (then a timed one), and one timed action."""
    from collabassess.markov.concurrent import network_from_lists

    names, preds, time = [], [], []
    for i in range(lanes):
        names.append(f"Z{i}")
        preds.append(())
        time.append(0.0)
        if timed_tail:
            names.append(f"T{i}")
            preds.append((len(names) - 2,))
            time.append(1.0 + 0.1 * i)
    names.append("W")
    preds.append(())
    time.append(1.0)
    n = len(names)
    return network_from_lists(names, preds, time, [1.0] * n, [False] * n, [cv] * n, 1.0, 5.0)


@pytest.mark.parametrize(("lanes", "tail"), [(3, False), (6, False), (3, True), (6, True)])
def test_state_count_of_zero_time_lanes_is_the_built_chains(lanes: int, tail: bool) -> None:
    from collabassess.markov.concurrent import build_chain, count_states

    net = _zero_time_lanes(lanes, tail)
    assert count_states(net) == build_chain(net).state_count


def test_counting_22_zero_time_lanes_visits_a_handful_of_done_sets(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """It used to visit all 2^22 subsets of the lanes (48 s, 2.4 GB in ``validate``)."""
    from collabassess.markov import concurrent

    visited = []
    enabled = concurrent._Builder.enabled

    def counted(self, done: int) -> list[int]:
        visited.append(done)
        return enabled(self, done)

    monkeypatch.setattr(concurrent._Builder, "enabled", counted)
    # Every lane's zero-time action completes at the start: W alone runs (1 state + 2).
    assert concurrent.count_states(_zero_time_lanes(22, False)) == 3
    assert len(visited) <= 2 * 23


def test_validate_and_evaluate_a_spec_of_22_zero_time_lanes(tmp_path: Path) -> None:
    import yaml

    agents = {
        f"R{i}": {"type": "robot", "manipulators": ["arm"], "cost_per_second": 0.01}
        for i in range(22)
    }
    actions = {
        "setup": {"kind": "setup", "time": 1.0},
        "fix": {"kind": "troubleshooting", "time": 5},
    }
    actions |= {f"A{i}": {"time": 0.0} for i in range(22)} | {"W": {"time": 1.0, "cv": 1.0}}
    lanes = {f"R{i}": [f"A{i}"] for i in range(22)}
    lanes["R0"].append("W")
    spec = tmp_path / "lanes.yaml"
    doc = {"version": 1, "task": {"name": "lanes"}, "agents": agents, "actions": actions}
    doc["task_plans"] = {"P": {"agents": list(agents), "lanes": lanes}}
    spec.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert run_cli("validate", str(spec)).returncode == 0
    result = run_cli("evaluate", str(spec), "--semantics", "concurrent", "-f", "json")
    assert result.returncode == 0, result.stderr
    assert '"apr": 1.0' in result.stdout  # setup aside, W's 1 s is the whole cycle


# -- anova: a column in two roles, one block, --round out of range ---------------------------


@pytest.fixture
def blocked_csv(tmp_path: Path) -> Path:
    rows = [f"{a},{b},{1 + a + 2 * b + 0.1 * k},1" for k in range(2) for a, b in np.ndindex(2, 2)]
    path = tmp_path / "b.csv"
    path.write_text("A,B,y,blk\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--block", "y"], "--response y and --block y both name one column"),
        (["--block", "A"], "--factors A and --block A both name one column"),
        (["--by", "blk", "--block", "blk"], "--by blk and --block blk both name one column"),
        (["--block", "blk"], "every row is in block '1'"),
        (["--round", "30"], "--round 30: give 0 to 15 decimals"),
        (["--round", "-1"], "--round -1: give 0 to 15 decimals"),
    ],
)
def test_anova_options_that_cannot_work_exit_2(blocked_csv: Path, flags, said: str) -> None:
    result = run_cli("anova", str(blocked_csv), "--factors", "A,B", "--response", "y", *flags)
    assert result.returncode == 2, result.stderr
    assert said in result.stderr and "internal error" not in result.stderr


def test_anova_blocks_that_confound_every_effect_exit_2(tmp_path: Path) -> None:
    """A block per run (the run or experiment column), or blocks that follow the factors.

    Both left no term to fit, and the pooling of the highest interactions then
    met an empty model: exit 3.  The library refuses the second shape too.
    """
    from collabassess.analysis.design import code_design
    from collabassess.analysis.linear_anova import least_squares_anova
    from collabassess.exception import AnalysisError

    own = tmp_path / "own.csv"
    own.write_text("run,A,B,y\nr1,off,off,1.12\nr2,on,off,1.31\nr3,off,on,1.87\nr4,on,on,2.05\n")
    result = run_cli("anova", str(own), "--factors", "A,B", "--response", "y", "--block", "run")
    assert result.returncode == 2, result.stderr
    assert "--block run: every row is in a block of its own (4 blocks" in result.stderr
    assert "internal error" not in result.stderr
    levels = {"A": ["-", "+", "-", "+"] * 2, "B": ["-", "-", "+", "+"] * 2}
    design = code_design(levels, ["A", "B"])
    blocks = [f"{a}{b}" for a, b in zip(levels["A"], levels["B"], strict=True)]
    with pytest.raises(AnalysisError, match="every effect is confounded with the blocks"):
        least_squares_anova(np.arange(8.0), design, blocks=blocks)


def test_anova_round_of_a_value_with_too_many_digits_names_its_line(tmp_path: Path) -> None:
    table = tmp_path / "r.csv"
    table.write_text("A,B,y\n0,0,1\n1,0,2\n0,1,1e20\n1,1,4\n0,0,1\n1,0,2\n0,1,3\n1,1,4\n")
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y", "--round", "12")
    assert result.returncode == 2 and "r.csv:4:3:" in result.stderr, result.stderr
    ok = run_cli("anova", str(table), "--factors", "A,B", "--response", "y", "--round", "2")
    assert ok.returncode == 0, ok.stderr


# -- cv: a documented range, in the spec and on --cv ------------------------------------------


def _skeleton_spec(tmp_path: Path, **changes: Any) -> Path:
    import copy

    import yaml

    from tests.test_fuzz import SKELETON

    doc = copy.deepcopy(SKELETON)
    for where, value in changes.items():
        node = doc
        *parents, last = where.split("__")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(doc, sort_keys=False))
    return spec


@pytest.mark.parametrize("cv", [1.4e154, 1e10, 100.5, 9e-4, 1e-162, 1e-300])
@pytest.mark.parametrize("where", ["actions__A__cv", "defaults__cv"])
def test_a_cv_outside_its_range_is_a_located_finding(tmp_path: Path, cv: float, where) -> None:
    spec = _skeleton_spec(tmp_path, **{where: cv})
    result = run_cli("validate", str(spec))
    assert result.returncode == 1, result.stderr
    assert "error[out-of-range]" in result.stdout and "spec.yaml:" in result.stdout
    assert "internal error" not in result.stderr


def test_a_time_sd_that_makes_the_cv_absurd_is_a_finding(tmp_path: Path) -> None:
    spec = _skeleton_spec(tmp_path, actions__A__time_sd=1000.0)  # cv 500
    result = run_cli("validate", str(spec))
    assert result.returncode == 1 and "error[cv-range]" in result.stdout, result.stdout
    fixed = _skeleton_spec(tmp_path, actions__A__time_sd=0.0)  # a fixed time: cv 0 is fine
    assert run_cli("validate", str(fixed)).returncode == 0


@pytest.mark.parametrize("cv", ["1e10", "1.4e154", "1e-200", "0.0009"])
def test_cv_option_outside_its_range_exits_2(tmp_path: Path, cv: str) -> None:
    spec = _skeleton_spec(tmp_path)
    for extra in ([], ["--monte-carlo", "100"]):
        result = run_cli("evaluate", str(spec), "--semantics", "concurrent", "--cv", cv, *extra)
        assert result.returncode == 2, result.stderr
        assert f"--cv {float(cv)!r}: must lie in [0.001, 100]" in result.stderr


def test_the_cv_range_is_what_its_comment_says() -> None:
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.exception import ChainError
    from collabassess.markov.phasetype import fit_two_moments, phases_needed
    from collabassess.taskspec.models import MAX_CV, MIN_CV

    assert phases_needed(MIN_CV) == 10**6 and phases_needed(MIN_CV * 0.999) > 10**6
    rare = fit_two_moments(1.0, MAX_CV)  # hyperexponential: phase 2 is the rare, long branch
    assert rare.continue_probability[0] < 5e-5
    assert 1 / rare.rates[1] == pytest.approx(MAX_CV**2, rel=1e-3)
    for cv in (MIN_CV / 2, MAX_CV * 2):
        with pytest.raises(ChainError, match="cv="):
            EvaluationOptions(cv=cv)


# -- --seed must be >= 0 ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", str(SPECS / "rrc-external.yaml"), "--monte-carlo", "100"],
        ["evaluate", str(SPECS / "rrc-external.yaml"), "--data", "runs.csv"],
        ["simulate", "pih", "-o", "out"],
        ["simulate", "masking", "-o", "out"],
    ],
)
def test_a_negative_seed_exits_2_naming_the_flag(tmp_path: Path, command: list[str]) -> None:
    result = run_cli(*command, "--seed", "-1", cwd=tmp_path)
    assert result.returncode == 2 and "Invalid value for '--seed'" in result.stderr
    assert not list(tmp_path.iterdir())


def test_a_negative_seed_is_refused_by_the_library() -> None:
    from collabassess.engine.concurrent import EvaluationOptions
    from collabassess.exception import ChainError

    with pytest.raises(ChainError, match="seed=-1"):
        EvaluationOptions(seed=-1)


# -- a case study's own t-test never blames a flag the user did not give ----------------------


@pytest.mark.slow  # 24 experiments assessed: about 10 s
def test_simulate_pih_with_few_replicates_skips_its_t_test_with_a_note(tmp_path: Path) -> None:
    result = run_cli(
        "simulate", "pih", "--replicates", "5", "--seed", "7", "-o", str(tmp_path / "s"),
        "--no-plots", "-q",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "--ttest" not in result.stderr
    assert "was skipped" in (tmp_path / "s" / "report.md").read_text()


# -- Monte Carlo: a documented cap, chunks streamed -------------------------------------------


def test_monte_carlo_beyond_the_cap_is_refused_before_any_work() -> None:
    from collabassess.exception import LimitError
    from collabassess.markov.limits import MAX_SIMULATED_EPISODES
    from collabassess.markov.montecarlo import simulate_attempts
    from tests.test_montecarlo import fig34

    with pytest.raises(LimitError, match="1,000,000,000"):
        simulate_attempts(fig34(0.5), 10**18, seed=1)
    with pytest.raises(LimitError):
        simulate_attempts(fig34(0.5), MAX_SIMULATED_EPISODES + 1, seed=1)


def test_monte_carlo_chunks_add_up_to_the_episodes_asked_for() -> None:
    from collabassess.markov.montecarlo import CHUNK_EPISODES, simulate_attempts
    from tests.test_montecarlo import fig34

    told = []
    result = simulate_attempts(
        fig34(1.0), CHUNK_EPISODES + 7, seed=3, progress=lambda d, t: told.append((d, t))
    )
    assert result.episodes == CHUNK_EPISODES + 7 and told == [(1, 2), (2, 2)]


@pytest.mark.parametrize("episodes", ["1000000000000000000", "1000000001", "1"])
def test_monte_carlo_option_outside_its_range_exits_2(episodes: str) -> None:
    result = run_cli("evaluate", str(SPECS / "rrc-external.yaml"), "--monte-carlo", episodes)
    assert result.returncode == 2, result.stderr
    assert f"--monte-carlo {int(episodes):,}: takes 2 to 1,000,000,000" in result.stderr


# -- numbers too large for the arithmetic: refused, located -----------------------------------


@pytest.mark.parametrize(
    ("b", "said"),
    [
        ("1e308,1e308,1000000", "at most 1e+100"),
        ("nan,1,3", "finite"),
        ("1,1,10000000000000000", "sample sizes must be at most"),
    ],
)
def test_ttest_summaries_that_would_overflow_exit_2(b: str, said: str) -> None:
    result = run_cli("ttest", "--stats", "1,0,2", "--stats", b)
    assert result.returncode == 2 and said in result.stderr, result.stderr
    assert "Warning" not in result.stderr


@pytest.mark.parametrize("digits", [309, 5000])
def test_a_yaml_integer_with_thousands_of_digits_is_a_located_finding(
    tmp_path: Path, digits: int
) -> None:
    spec = _skeleton_spec(tmp_path)
    text = spec.read_text().replace("cost_per_second: 0.01", "cost_per_second: " + "9" * digits)
    spec.write_text(text)
    result = run_cli("validate", str(spec))
    assert result.returncode == 1 and "agents.R.cost_per_second: error[not-finite]" in result.stdout
    version = tmp_path / "v.yaml"
    version.write_text(text.replace("version: 1", "version: " + "1" * digits))
    result = run_cli("validate", str(version))
    assert result.returncode == 1 and "v.yaml:1:10: version: error" in result.stdout


def test_version_true_is_not_version_1(tmp_path: Path) -> None:
    spec = _skeleton_spec(tmp_path, version=True)
    result = run_cli("validate", str(spec))
    assert result.returncode == 1 and "version: error[bad-value]" in result.stdout


# -- output targets are checked before the work -----------------------------------------------


def _no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the work itself fail, so that a refusal that comes after it shows."""
    from collabassess.analysis import from_csv
    from collabassess.engine import check

    def boom(*args: object, **kwargs: object) -> None:
        raise AssertionError("the work ran before the output was checked")

    for module, name in ((check, "load_spec"), (from_csv, "anova_table")):
        monkeypatch.setattr(module, name, boom)
    monkeypatch.setattr(from_csv, "ttest_table", boom)
    monkeypatch.setattr(from_csv, "compare_table", boom)


@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", str(SPECS / "rrc-external.yaml"), "-f", "json"],
        ["evaluate", str(SPECS / "rrc-external.yaml"), "-f", "markdown"],
        ["evaluate", str(SPECS / "rrc-external.yaml"), "-f", "text"],
        ["anova", "d.csv", "--factors", "A"],
        ["ttest", "d.csv", "--response", "y", "--group", "g", "--a", "1", "--b", "2"],
        ["compare", "d.csv", "--by", "g"],
    ],
)
@pytest.mark.parametrize("target", ["missing/out.txt", "taken.txt", "folder"])
def test_a_bad_output_is_refused_before_the_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, command: list[str], target: str
) -> None:
    (tmp_path / "taken.txt").write_text("keep")
    (tmp_path / "folder").mkdir()
    _no_work(monkeypatch)
    result = run_cli(*command, "-o", target, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert "the work ran" not in result.stderr and target.split("/")[0] in result.stderr
    assert (tmp_path / "taken.txt").read_text() == "keep"


def test_a_bad_subplan_times_file_is_refused_before_the_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_work(monkeypatch)
    (tmp_path / "t.csv").write_text("keep")
    result = run_cli(
        "evaluate", str(SPECS / "pih.yaml"), "--data", "runs.csv", "--subplan-times", "t.csv",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 2 and "t.csv exists" in result.stderr, result.stderr


# -- CSV findings name the file's own lines; a header names each column once ------------------


def test_csv_findings_count_blank_lines_and_multi_line_fields(tmp_path: Path) -> None:
    table = tmp_path / "l.csv"
    table.write_text('A,B,y\n\n0,0,1\n1,0,"2\nmore"\n\n0,1,3\n1,1,4\n')
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y")
    assert result.returncode == 2 and "l.csv:4:3: y: error[not-a-number]" in result.stderr
    table.write_text('A,B,y,note\n\n0,0,1,\n1,0,2,"two\nlines"\n\n0,1,x,\n1,1,4,\n')
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y")
    assert "l.csv:7:3: y: error[not-a-number]" in result.stderr, result.stderr
    table.write_text('A,B,y\n0,0,1\n"0\n",1,2,9\n')
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y")
    assert result.returncode == 2 and "l.csv:3: error[csv-syntax]" in result.stderr


def test_a_duplicated_csv_header_is_refused(tmp_path: Path) -> None:
    table = tmp_path / "d.csv"
    table.write_text("A,B,A,y\n0,0,1,1\n")
    result = run_cli("anova", str(table), "--factors", "A,B", "--response", "y")
    assert result.returncode == 2 and "d.csv:1:3: A: error[duplicate-column]" in result.stderr


# -- an exact concurrent answer whose work is out of reach is refused before it starts --------


def test_a_tiny_cv_under_auto_is_simulated_not_stepped() -> None:
    """cv 1e-3 needs 10^6 phases per action: ``auto`` simulates instead of hanging."""
    result = run_cli("evaluate", str(SPECS / "pih.yaml"), "--semantics", "concurrent",
                     "--cv", "1e-3", "-f", "json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    import json

    methods = {v["method"] for v in json.loads(result.stdout)["results"]}
    assert methods == {"monte-carlo"}


@pytest.mark.parametrize(
    ("spec", "flags", "said"),
    [
        ("pih.yaml", ["--cv", "1e-3"], r"needs 1,000,000 phases .* more than the 100,000"),
        ("kitting.yaml", ["--cv", "0.01", "--max-states", "3"], r"about .* array operations"),
        ("rrc-internal.yaml", ["--cv", "0.006"], r"about .* array operations"),
    ],
)
def test_an_exact_answer_out_of_reach_exits_2_before_the_work(
    spec: str, flags: list[str], said: str
) -> None:
    import re

    result = run_cli("evaluate", str(SPECS / spec), "--semantics", "concurrent",
                     "--method", "exact", *flags)  # fmt: skip
    assert result.returncode == 2
    assert re.search(said, result.stderr), result.stderr
    assert "--method monte-carlo" in result.stderr and "max_" not in result.stderr
