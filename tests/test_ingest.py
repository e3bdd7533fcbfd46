"""ROS bags -> the experiment CSV: real bags written with rosbags' own writers.

Each scenario is a list of runs (action, start ns, end ns, success) laid out by
the test; the test writes it as a ROS 1 bag (actionlib status topics), a ROS 2
sqlite3 bag and a ROS 2 MCAP bag (action_msgs status topics), and writes the
experiment CSV of the same runs by hand.  ``ingest`` must give that CSV, and
``evaluate --data BAG --map`` the same output as ``evaluate --data CSV``.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore

from collabassess.engine.check import load_spec
from collabassess.simulate.episodes import simulate_episodes
from collabassess.taskspec.spec import Spec
from tests.conftest import SPECS, run_cli

PIH = SPECS / "pih.yaml"
ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
#: Actions told by an event (the rest by an action server named after the action).
EVENT_ACTIONS = {"setup": "setup", "recover": "troubleshoot", "S_LD_P": "peg_seen"}
BOUNDARY = "part_ready"
FORMATS = ("ros1", "sqlite3", "mcap")

MAP = """\
experiment:
  name: e7
  task_plan: RS-T2
  factors: {SB: on, SC: off}
episode_start: {event: part_ready}
actions:
  setup: {event: setup}
  recover: {event: troubleshoot}
  S_LD_P: {event: peg_seen}
  GD: {server: /gd}
  S_LD_H: {server: /s_ld_h}
  S_Pic_H: {server: /s_pic_h}
  S_Pla_H: {server: /s_pla_h}
  S_Pic_P: {server: /s_pic_p}
  AD: {server: /ad}
  S_Ins_T2: {server: /s_ins_t2}
  S_Res: {server: /s_res}
"""


@dataclass(frozen=True)
class Run:
    action: str
    episode: int
    start: int
    end: int
    success: int
    outcome: str = ""  # "canceled", "unfinished" for the edge cases


@functools.cache
def pih() -> Spec:
    return load_spec(PIH)


def server(action: str) -> str:
    return "/" + action.lower()


def scenario(episodes: int = 6, seed: int = 13) -> list[Run]:
    """Simulated episodes of RS-T2 (one with a failed insertion), laid out in time."""
    rows = simulate_episodes(
        pih(), "RS-T2", {"SB": True, "SC": False}, episodes, np.random.default_rng(seed)
    )
    assert any(r.success == 0 for r in rows), "the seed must give a failure"
    t, runs = 1_000_000_000, []
    for r in rows:
        duration = max(1, round(r.time * 1e9))
        runs.append(Run(r.action, r.replicate, t, t + duration, r.success))
        t += duration + 10_000_000
    return runs


def expected_csv(runs: list[Run]) -> str:
    lines = ["experiment,replicate,action,time,success,SB,SC,task_plan"]
    for r in runs:
        lines.append(
            f"e7,{r.episode},{r.action},{(r.end - r.start) / 1e9!r},{r.success},on,off,RS-T2"
        )
    return "\n".join(lines) + "\n"


@dataclass
class Message:
    topic: str
    kind: str  # "status" or "event"
    time: int
    payload: object


def messages(runs: list[Run], boundaries: bool = True) -> list[Message]:
    """The status and event messages a recorder would have seen, in time order."""
    out: list[Message] = []
    first: dict[int, int] = {}
    for r in runs:
        first.setdefault(r.episode, r.start)
    if boundaries:
        for start in first.values():
            out.append(
                Message("/collabassess/events", "event", start - 1_000_000, {"event": BOUNDARY})
            )
    history: dict[str, list[tuple[str, int]]] = {}
    for i, r in enumerate(runs):
        if r.action in EVENT_ACTIONS:
            name = EVENT_ACTIONS[r.action]
            out.append(
                Message("/collabassess/events", "event", r.start, {"event": name, "phase": "start"})
            )
            if r.outcome != "unfinished":
                end = {"event": name, "phase": "end", "success": bool(r.success)}
                out.append(Message("/collabassess/events", "event", r.end, end))
            continue
        goal = f"goal-{i}"
        seen = history.setdefault(server(r.action), [])
        # Servers list every goal they keep: finished ones reappear in later messages.
        out.append(Message(server(r.action), "status", r.start - 500_000, [*seen, (goal, 1)]))
        out.append(Message(server(r.action), "status", r.start, [*seen, (goal, 2)]))
        if r.outcome == "unfinished":
            continue
        final = {"canceled": 5, "": 4 if r.success else 6}[r.outcome]
        seen.append((goal, final))
        out.append(Message(server(r.action), "status", r.end, list(seen)))
    return sorted(out, key=lambda m: m.time)


#: ROS 2 code -> actionlib's; a negative code is an actionlib code of its own (-8: RECALLED).
ROS1_CODES = {1: 0, 2: 1, 4: 3, 5: 2, 6: 4}


def _uuid(goal: str) -> np.ndarray:
    return np.frombuffer(goal.encode().ljust(16, b"\0")[:16], dtype=np.uint8).copy()


def _ros2_status(entries: list[tuple[str, int]]) -> object:
    t = ROS2.types
    return t["action_msgs/msg/GoalStatusArray"](
        status_list=[
            t["action_msgs/msg/GoalStatus"](
                goal_info=t["action_msgs/msg/GoalInfo"](
                    goal_id=t["unique_identifier_msgs/msg/UUID"](uuid=_uuid(goal)),
                    stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                ),
                status=code,
            )
            for goal, code in entries
        ]
    )


def _ros1_status(entries: list[tuple[str, int]], when: int) -> object:
    t = ROS1.types
    stamp = t["builtin_interfaces/msg/Time"](sec=when // 10**9, nanosec=when % 10**9)
    return t["actionlib_msgs/msg/GoalStatusArray"](
        header=t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=""),
        status_list=[
            t["actionlib_msgs/msg/GoalStatus"](
                goal_id=t["actionlib_msgs/msg/GoalID"](stamp=stamp, id=goal),
                status=-code if code < 0 else ROS1_CODES[code],
                text="",
            )
            for goal, code in entries
        ],
    )


def write_bag(
    path: Path,
    fmt: str,
    msgs: list[Message],
    extra_topics: dict[str, str] | None = None,
    declare_all: bool = False,
) -> Path:
    """Write the messages with rosbags' own writer: ROS 1, or ROS 2 sqlite3 / MCAP."""
    ros1 = fmt == "ros1"
    store = ROS1 if ros1 else ROS2
    status_type = (
        "actionlib_msgs/msg/GoalStatusArray" if ros1 else "action_msgs/msg/GoalStatusArray"
    )
    suffix = "/status" if ros1 else "/_action/status"
    string = store.types["std_msgs/msg/String"]
    writer = (
        Ros1Writer(path)
        if ros1
        else Ros2Writer(
            path,
            version=9,
            storage_plugin=StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3,
        )
    )
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    with writer:
        connections: dict[str, object] = {}

        def connection(topic: str, msgtype: str) -> object:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
            return connections[topic]

        if declare_all:  # a recorder lists every topic it subscribed to, used or not
            connection("/collabassess/events", "std_msgs/msg/String")
            for action in PLAN_ACTIONS:
                if action not in EVENT_ACTIONS:
                    connection(server(action) + suffix, status_type)
        for m in msgs:
            if m.kind == "event":
                text = m.payload if isinstance(m.payload, str) else json.dumps(m.payload)
                data = serialize(string(data=text), "std_msgs/msg/String")
                writer.write(connection(m.topic, "std_msgs/msg/String"), m.time, data)
            else:
                assert isinstance(m.payload, list)
                msg = _ros1_status(m.payload, m.time) if ros1 else _ros2_status(m.payload)
                writer.write(
                    connection(m.topic + suffix, status_type), m.time, serialize(msg, status_type)
                )
    return path


def bag_path(tmp: Path, fmt: str, name: str = "run") -> Path:
    return tmp / {"ros1": f"{name}.bag", "sqlite3": f"{name}_db3", "mcap": f"{name}_mcap"}[fmt]


def write_map(tmp: Path, text: str = MAP) -> Path:
    path = tmp / "map.yaml"
    path.write_text(text)
    return path


def evaluate(data: Path, *extra: str, fmt: str = "csv") -> tuple[int, str, str]:
    result = run_cli("evaluate", str(PIH), "--data", str(data), "--draws", "100", "-f", fmt, *extra)
    return result.returncode, result.stdout, result.stderr


@pytest.mark.parametrize("fmt", FORMATS)
def test_bag_ingests_to_its_csv_and_evaluates_byte_for_byte(tmp_path: Path, fmt: str) -> None:
    runs = scenario()
    bag = write_bag(bag_path(tmp_path, fmt), fmt, messages(runs))
    bag_map = write_map(tmp_path)
    csv = tmp_path / "runs.csv"
    result = run_cli("ingest", str(bag), "--map", str(bag_map), "--spec", str(PIH), "-o", str(csv))
    assert result.returncode == 0, result.stderr
    assert csv.read_text() == expected_csv(runs)
    from_bag = evaluate(bag, "--map", str(bag_map))
    from_csv = evaluate(csv)
    assert from_bag[0] == from_csv[0] == 0, from_bag[2] + from_csv[2]
    assert from_bag[1] == from_csv[1]
    assert "Traceback" not in from_bag[2]
    assert from_bag[1].splitlines()[1].startswith("e7,")  # one experiment row, from the bag


@pytest.mark.slow
def test_json_text_and_markdown_of_a_bag_differ_only_in_the_data_source(tmp_path: Path) -> None:
    """One format (MCAP) is enough: every format reaches the same CSV text in memory."""
    runs = scenario()
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(runs))
    bag_map = write_map(tmp_path)
    csv = tmp_path / "runs.csv"
    csv.write_text(expected_csv(runs))
    as_json = [
        json.loads(evaluate(p, *m, fmt="json")[1])
        for p, m in ((bag, ("--map", str(bag_map))), (csv, ()))
    ]
    assert as_json[0].pop("data") == str(bag) and as_json[1].pop("data") == str(csv)
    assert as_json[0] == as_json[1]
    assert as_json[0]["results"][0]["episodes"] == max(r.episode for r in runs)
    for text_format in ("text", "markdown"):
        told = evaluate(bag, "--map", str(bag_map), fmt=text_format)[1]
        assert told.replace(str(bag), str(csv)) == evaluate(csv, fmt=text_format)[1]
        assert str(bag) in told


def test_a_single_mcap_or_db3_file_is_a_bag_too(tmp_path: Path) -> None:
    runs = scenario()
    bag_map = write_map(tmp_path)
    for fmt, suffix in (("mcap", ".mcap"), ("sqlite3", ".db3")):
        folder = write_bag(bag_path(tmp_path, fmt), fmt, messages(runs))
        (single,) = folder.glob("*" + suffix)
        result = run_cli("ingest", str(single), "--map", str(bag_map))
        assert result.returncode == 0, result.stderr
        assert result.stdout == expected_csv(runs)


def _small(outcome: str = "", action: str = "S_Ins_T2") -> list[Run]:
    """Two short episodes; the second one's ``action`` ends with ``outcome``."""
    plan = [
        "setup",
        "GD",
        "S_LD_H",
        "S_Pic_H",
        "S_Pla_H",
        "S_LD_P",
        "S_Pic_P",
        "AD",
        "S_Ins_T2",
        "S_Res",
    ]
    runs, t = [], 10**9
    for episode in (1, 2):
        for name in plan if episode == 1 else plan[1:]:
            special = episode == 2 and name == action
            runs.append(
                Run(
                    name,
                    episode,
                    t,
                    t + 2 * 10**9,
                    0 if special and outcome else 1,
                    outcome if special else "",
                )
            )
            t += 3 * 10**9
            if special:
                break
    return runs


def ingest(
    tmp: Path, runs: list[Run], map_text: str = MAP, fmt: str = "mcap", **kw: object
) -> tuple[int, str, str]:
    bag = write_bag(bag_path(tmp, fmt), fmt, messages(runs, **kw))  # type: ignore[arg-type]
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp, map_text)), "--spec", str(PIH))
    assert "Traceback" not in result.stderr
    return result.returncode, result.stdout, result.stderr


def test_canceled_goal_is_a_failure_or_left_out(tmp_path: Path) -> None:
    runs = _small("canceled")
    code, out, err = ingest(tmp_path, runs)
    assert code == 0, err
    assert out == expected_csv(runs)
    assert out.splitlines()[-1].startswith("e7,2,S_Ins_T2,2.0,0,")
    (tmp_path / "skip").mkdir()
    code, out, err = ingest(tmp_path / "skip", runs, MAP + "canceled: skip\n")
    assert code == 0, err
    assert out == expected_csv(runs[:-1])


def test_unfinished_last_episode_is_left_out_with_a_warning(tmp_path: Path) -> None:
    runs = _small("unfinished", "S_Pic_H")
    code, out, err = ingest(tmp_path, runs)
    assert code == 0, err
    assert out == expected_csv([r for r in runs if r.episode == 1])
    assert "warning[unfinished-episode]" in err and "/s_pic_h/_action/status" in err


def test_unfinished_goal_before_later_episodes_is_an_error(tmp_path: Path) -> None:
    runs = _small()
    broken = [
        Run(
            r.action,
            r.episode,
            r.start,
            r.end,
            r.success,
            "unfinished" if r.episode == 1 and r.action == "AD" else "",
        )
        for r in runs
    ]
    code, _, err = ingest(tmp_path, broken)
    assert code == 2
    assert "error[unfinished-goal]" in err and "goal" in err and "/ad" in err


def test_experiment_finding_is_told_at_the_bag_topic_and_time(tmp_path: Path) -> None:
    runs = _small("", "S_Res")
    runs[-1] = Run("S_Res", 2, runs[-1].start, runs[-1].end, 0)  # a release cannot fail visibly
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(runs))
    code, _, err = evaluate(bag, "--map", str(write_map(tmp_path)))
    seconds = (runs[-1].end - 10**9 + 1_000_000) / 1e9  # the recording starts at the first boundary
    assert code == 2 and "Traceback" not in err
    assert f"{bag}: /s_res/_action/status: error[failure-not-detection]" in err
    assert f"{seconds:.3f} s into the recording" in err


def test_a_cut_off_episode_is_told_at_the_bag_topic_and_time(tmp_path: Path) -> None:
    """A good episode that lost its last run, with episodes after it: the warning names
    the bag's topic and time of its last recorded run, not a line of the converted CSV."""
    runs = scenario()
    episodes = sorted({r.episode for r in runs})
    good = next(e for e in episodes[:-1] if all(r.success for r in runs if r.episode == e))
    lost = [r for r in runs if r.episode == good][-1]
    kept = [r for r in runs if r is not lost]
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(kept))
    code, out, err = evaluate(bag, "--map", str(write_map(tmp_path)), fmt="text")
    assert code == 0, err
    (said,) = [line for line in err.splitlines() if "cut-off-episode" in line]
    assert said.startswith(f"{bag}: /") and "s into the recording)" in said, said
    verdict = " ".join(out.split())  # the verdict's, at the bag too
    assert "warning[cut-off-episode]" in verdict and "run_mcap: episode" in verdict


@pytest.mark.parametrize(
    ("content", "name"),
    [(b"not a bag at all", "junk.mcap"), (b"", "empty.bag"), (b"SQLite format 3\0junk", "x.db3")],
)
def test_malformed_bag_is_a_located_error(tmp_path: Path, content: bytes, name: str) -> None:
    bag = tmp_path / name
    bag.write_bytes(content)
    evaluating = ("evaluate", str(PIH), "--data", str(bag))
    for args in (("ingest", str(bag)), *([evaluating] if name.endswith(".mcap") else [])):
        result = run_cli(*args, "--map", str(write_map(tmp_path)))
        assert result.returncode == 2
        assert f"{bag}: error[unreadable-bag]: cannot read the bag" in result.stderr
        assert "Traceback" not in result.stderr


def test_folder_without_metadata_and_truncated_bag(tmp_path: Path) -> None:
    folder = tmp_path / "bagdir"
    folder.mkdir()
    result = run_cli("ingest", str(folder), "--map", str(write_map(tmp_path)))
    assert result.returncode == 2 and "error[unreadable-bag]" in result.stderr
    assert "metadata" in result.stderr
    bag = write_bag(bag_path(tmp_path, "ros1"), "ros1", messages(_small()))
    truncated = tmp_path / "cut.bag"
    truncated.write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    result = run_cli("ingest", str(truncated), "--map", str(write_map(tmp_path)))
    assert result.returncode == 2 and "error[unreadable-bag]" in result.stderr
    assert "Traceback" not in result.stderr


def _line_of(text: str, needle: str) -> int:
    return next(i + 1 for i, line in enumerate(text.splitlines()) if needle in line)


def test_map_naming_a_server_the_bag_lacks_is_located_in_the_map(tmp_path: Path) -> None:
    text = MAP.replace("/s_res", "/s_release")
    code, _, err = ingest(tmp_path, _small(), text)
    line = _line_of(text, "/s_release")
    assert code == 2
    assert f"map.yaml:{line}:" in err and "actions.S_Res.server: error[topic-not-in-bag]" in err
    assert "/s_release/_action/status" in err and "/s_res" in err  # what the bag has


def test_unmapped_action_server_in_the_bag_is_refused_unless_ignored(tmp_path: Path) -> None:
    msgs = [*messages(_small()), Message("/navigate", "status", 2 * 10**9, [("nav", 2)])]
    bag = write_bag(bag_path(tmp_path, "sqlite3"), "sqlite3", sorted(msgs, key=lambda m: m.time))
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)))
    assert result.returncode == 2
    assert f"{bag}: /navigate/_action/status: error[unmapped-action-server]" in result.stderr
    ignoring = write_map(tmp_path, MAP + "ignore: {servers: [/navigate]}\n")
    result = run_cli("ingest", str(bag), "--map", str(ignoring))
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected_csv(_small())


def test_unmapped_and_unreadable_events_are_located_at_the_bag_message(tmp_path: Path) -> None:
    for payload, code in (
        ({"event": "coffee"}, "unmapped-event"),
        ("{not json", "bad-event"),
        ({"event": "setup", "phase": "later"}, "bad-event"),
    ):
        where = tmp_path / code / str(len(str(payload)))
        where.mkdir(parents=True)
        msgs = sorted(
            [*messages(_small()), Message("/collabassess/events", "event", 4 * 10**9, payload)],
            key=lambda m: m.time,
        )
        bag = write_bag(bag_path(where, "mcap"), "mcap", msgs)
        result = run_cli("ingest", str(bag), "--map", str(write_map(where)))
        assert result.returncode == 2, payload
        assert f"{bag}: /collabassess/events: error[{code}]" in result.stderr
        assert "3.001 s into the recording" in result.stderr  # the first message is at 0.999 s
        assert "Traceback" not in result.stderr


def test_map_naming_an_action_the_spec_lacks(tmp_path: Path) -> None:
    text = MAP.replace("  AD: {server: /ad}", "  ADX: {server: /ad}")
    code, _, err = ingest(tmp_path, _small(), text)
    assert code == 2
    assert f"map.yaml:{_line_of(text, 'ADX')}:" in err and "error[unknown-action]" in err
    assert "spec actions:" in err
    # evaluate checks the map against its spec as well.
    bag = bag_path(tmp_path, "mcap")
    result = evaluate(bag, "--map", str(tmp_path / "map.yaml"))
    assert result[0] == 2 and "error[unknown-action]" in result[2]


@pytest.mark.parametrize(
    ("edit", "code", "needle"),
    [
        (
            lambda m: m.replace("factors: {SB: on, SC: off}", "factors: {SB: maybe, SC: off}"),
            "bad-level",
            "maybe",
        ),
        (
            lambda m: m.replace("factors: {SB: on, SC: off}", "factors: {SB: on}"),
            "missing-factor",
            "factors:",
        ),
        (
            lambda m: m.replace("factors: {SB: on, SC: off}", "factors: {SB: on, SC: off, SZ: on}"),
            "unknown-factor",
            "SZ",
        ),
        (lambda m: m.replace("task_plan: RS-T2", "task_plan: RS-T9"), "unknown-task-plan", "RS-T9"),
        (lambda m: m + "colour: blue\n", "unknown-key", "colour"),
        (
            lambda m: m.replace(
                "episode_start: {event: part_ready}", "episode_start: {action: L_Res}"
            ),
            "unmapped-action",
            "L_Res",
        ),
        (lambda m: m.replace("GD: {server: /gd}", "GD: {topic: /gd}"), "bad-source", "GD:"),
        (lambda m: m.replace("AD: {server: /ad}", "AD: {server: /gd}"), "source-twice", "AD:"),
        (lambda m: m.replace("  name: e7\n", "  name: [e7\n"), "yaml-syntax", None),
    ],
)
def test_map_findings_are_located(
    tmp_path: Path, edit: Callable[[str], str], code: str, needle: str | None
) -> None:
    text = edit(MAP)
    # The map is checked before the bag is opened (so no bag is needed here), against
    # the spec where the finding is about the spec's names.
    against = ("--spec", str(PIH)) if code.startswith(("unknown-", "missing-factor")) else ()
    result = run_cli(
        "ingest", str(tmp_path / "run.mcap"), "--map", str(write_map(tmp_path, text)), *against
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"error[{code}]" in result.stderr
    if needle is not None:
        assert f"map.yaml:{_line_of(text, needle)}:" in result.stderr


def test_goal_that_ends_without_running_first(tmp_path: Path) -> None:
    msgs = [
        m
        for m in messages(_small())
        if not (m.topic == "/ad" and any(c == 2 for _, c in m.payload))
    ]  # type: ignore[union-attr]
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", msgs)
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)))
    assert result.returncode == 2 and "error[missing-start]" in result.stderr
    assert "/ad/_action/status" in result.stderr


def test_episode_start_may_be_an_action_start(tmp_path: Path) -> None:
    runs = _small("", "S_Res")
    code, out, err = ingest(
        tmp_path,
        runs,
        MAP.replace("{event: part_ready}", "{action: GD}") + "ignore: {events: [part_ready]}\n",
    )
    assert code == 0, err
    assert out == expected_csv(runs)


def test_usage_errors(tmp_path: Path) -> None:
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(_small()))
    csv = tmp_path / "runs.csv"
    csv.write_text(expected_csv(_small()))
    for args, needle in (
        (("evaluate", str(PIH), "--data", str(bag)), "give --map MAP"),
        (("evaluate", str(PIH), "--data", str(csv), "--map", str(write_map(tmp_path))), "is a CSV"),
        (("evaluate", str(PIH), "--map", str(write_map(tmp_path))), "add --data BAG"),
        (("ingest", str(bag)), "ingest needs --map"),
    ):
        result = run_cli(*args)
        assert result.returncode == 2 and needle in result.stderr, result.stderr
    out = tmp_path / "out.csv"
    out.write_text("mine")
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)), "-o", str(out))
    assert result.returncode == 2 and out.read_text() == "mine"  # never overwritten without --force


def test_without_rosbags_the_message_names_the_extra(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from collabassess.data.bagmap import load_map
    from collabassess.data.rosbag import read_bag
    from collabassess.exception import BagError

    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(_small()))
    bag_map = load_map(write_map(tmp_path))
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(BagError, match=r"rosbags-missing.*\n.*\[ros\]"):
        read_bag(bag, bag_map)


def test_rosbags_is_imported_only_when_a_bag_is_read() -> None:
    import subprocess

    code = (
        "import sys\n"
        "from collabassess.cli.app import app\n"
        "import collabassess.data.rosbag\n"
        "for argv in (['--help'], ['ingest', '--help'], ['evaluate', '--help']):\n"
        "    try:\n"
        "        app(argv, standalone_mode=False)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print('ROSBAGS=' + ','.join(m for m in sys.modules if m.startswith('rosbags')))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "ROSBAGS="


DOC = (Path(__file__).resolve().parents[1] / "docs" / "ros.md").read_text()


def _block(language: str) -> str:
    start = DOC.index(f"```{language}\n", DOC.index("## The map")) + len(language) + 4
    return DOC[start : DOC.index("```", start)]


def test_the_docs_map_is_the_tested_map() -> None:
    assert _block("yaml") == MAP


def _as_documented(text: str, where: Path) -> str:
    """The first line of a finding, with the test's paths as the docs name them."""
    first = text.splitlines()[0]
    return first.replace(str(where / "map.yaml"), "map.yaml").replace(
        str(bag_path(where, "mcap")), "run.mcap"
    )


def test_the_docs_example_findings_are_what_the_commands_say(tmp_path: Path) -> None:
    documented = [line for line in _block("text").splitlines() if not line.startswith(" ")]
    said = []
    for name, edit, extra in (
        ("a", MAP.replace("/s_res", "/s_release"), []),
        ("b", MAP, [Message("/navigate", "status", 2 * 10**9, [("nav", 2)])]),
    ):
        where = tmp_path / name
        where.mkdir()
        msgs = sorted([*messages(_small()), *extra], key=lambda m: m.time)
        bag = write_bag(bag_path(where, "mcap"), "mcap", msgs)
        result = run_cli("ingest", str(bag), "--map", str(write_map(where, edit)))
        said.append(_as_documented(result.stderr, where))
    runs = _small("", "S_Res")
    runs[-1] = Run("S_Res", 2, runs[-1].start, runs[-1].end, 0)
    bag = write_bag(bag_path(tmp_path, "mcap"), "mcap", messages(runs))
    said.append(_as_documented(evaluate(bag, "--map", str(write_map(tmp_path)))[2], tmp_path))
    assert said == documented


@pytest.mark.parametrize(("fmt", "codes"), [("mcap", (1, 5)), ("ros1", (1, -8)), ("ros1", (-5,))])
def test_goal_that_never_ran_is_no_attempt(
    tmp_path: Path, fmt: str, codes: tuple[int, ...]
) -> None:
    """Canceled while queued (ROS 2), RECALLED or REJECTED (ROS 1): no row, no error."""
    runs = _small()
    queued = [Message("/gd", "status", 2 * 10**9 + i, [("queued", c)]) for i, c in enumerate(codes)]
    msgs = sorted([*messages(runs), *queued], key=lambda m: m.time)
    bag = write_bag(bag_path(tmp_path, fmt), fmt, msgs)
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)))
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected_csv(runs)


def test_an_episode_start_with_nothing_after_it_adds_no_episode(tmp_path: Path) -> None:
    runs = _small()
    second = min(r.start for r in runs if r.episode == 2)
    again = Message("/collabassess/events", "event", second - 500_000, {"event": BOUNDARY})
    bag = write_bag(
        bag_path(tmp_path, "mcap"), "mcap", sorted([*messages(runs), again], key=lambda m: m.time)
    )
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)))
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected_csv(runs)


PLAN_ACTIONS = [
    "setup",
    "GD",
    "S_LD_H",
    "S_Pic_H",
    "S_Pla_H",
    "S_LD_P",
    "S_Pic_P",
    "AD",
    "S_Ins_T2",
    "S_Res",
    "recover",
]


@st.composite
def timelines(draw: st.DrawFn) -> list[Run]:
    """Episodes of runs that may overlap (parallel lanes), each action once per episode."""
    runs, t = [], 10**9
    for episode in range(1, draw(st.integers(1, 3)) + 1):
        actions = draw(st.lists(st.sampled_from(PLAN_ACTIONS), min_size=1, max_size=6, unique=True))
        offsets = draw(
            st.lists(
                st.integers(0, 3 * 10**9), min_size=len(actions), max_size=len(actions), unique=True
            )
        )
        ends = []
        for action, offset in zip(actions, offsets, strict=True):
            duration = draw(st.integers(1, 2 * 10**9))
            success = draw(st.sampled_from([0, 1]))
            runs.append(Run(action, episode, t + offset, t + offset + duration, success))
            ends.append(t + offset + duration)
        t = max(ends) + 10_000_000
    return sorted(runs, key=lambda r: (r.start, r.end))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(runs=timelines(), fmt=st.sampled_from(FORMATS))
def test_any_timeline_comes_back_as_its_csv(runs: list[Run], fmt: str) -> None:
    """Whatever the overlaps, outcomes and durations: one row per run, in start order."""
    import tempfile

    from collabassess.data.bagmap import load_map
    from collabassess.data.rosbag import read_bag

    with tempfile.TemporaryDirectory() as folder:
        where = Path(folder)
        bag = write_bag(bag_path(where, fmt), fmt, messages(runs), declare_all=True)
        ingested = read_bag(bag, load_map(write_map(where)))
    assert ingested.csv.text == expected_csv(runs)
    assert len(ingested.origins) == len(runs) and not ingested.notes


def test_status_type_without_its_definition_in_the_bag(tmp_path: Path) -> None:
    """A recorder that stored the other definitions but not the hidden status topic's."""
    import sqlite3

    runs = _small()
    folder = write_bag(bag_path(tmp_path, "sqlite3"), "sqlite3", messages(runs))
    (db,) = folder.glob("*.db3")
    with sqlite3.connect(db) as connection:
        connection.execute(
            "DELETE FROM message_definitions WHERE topic_type = 'action_msgs/msg/GoalStatusArray'"
        )
    result = run_cli("ingest", str(folder), "--map", str(write_map(tmp_path)))
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected_csv(runs)


def test_ros1_topic_with_two_publishers_is_read_whole(tmp_path: Path) -> None:
    """ROS 1 bags keep one connection per publisher of a topic: both are read."""
    runs = _small()
    bag = tmp_path / "two.bag"
    status, string = "actionlib_msgs/msg/GoalStatusArray", "std_msgs/msg/String"
    with Ros1Writer(bag) as writer:
        connections: dict[tuple[str, int], object] = {}
        for i, m in enumerate(messages(runs)):
            topic = m.topic + ("" if m.kind == "event" else "/status")
            key = (topic, i % 2 if m.kind == "status" else 0)
            if key not in connections:
                kind = string if m.kind == "event" else status
                connections[key] = writer.add_connection(
                    topic, kind, typestore=ROS1, callerid=f"/node{key[1]}"
                )
            if m.kind == "event":
                data = ROS1.serialize_ros1(ROS1.types[string](data=json.dumps(m.payload)), string)
            else:
                assert isinstance(m.payload, list)
                data = ROS1.serialize_ros1(_ros1_status(m.payload, m.time), status)
            writer.write(connections[key], m.time, data)
    assert len({t for t, n in connections if n == 1}) > 1  # several topics have two connections
    result = run_cli("ingest", str(bag), "--map", str(write_map(tmp_path)))
    assert result.returncode == 0, result.stderr
    assert result.stdout == expected_csv(runs)


def test_validate_leaves_a_topic_map_in_a_spec_folder_alone(tmp_path: Path) -> None:
    import shutil

    shutil.copy(PIH, tmp_path / "pih.yaml")
    write_map(tmp_path)
    result = run_cli("validate", str(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "map.yaml" not in result.stdout + result.stderr
    assert result.stdout == "ok: 1 file(s) valid\n"  # the spec, not the map
