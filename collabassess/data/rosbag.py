"""Experiment data straight from ROS bags: action status and events -> the experiment CSV.

A bag (ROS 1 ``.bag``; ROS 2 folder with ``metadata.yaml``, or one ``.mcap`` or
``.db3`` file) is read with the ``rosbags`` library, imported only here and only
when a bag is read, so that start-up stays light.  Two kinds of topic tell what
ran:

- the status topic of an action server: ``<server>/_action/status``
  (``action_msgs/msg/GoalStatusArray``, ROS 2) or ``<server>/status``
  (``actionlib_msgs/msg/GoalStatusArray``, ROS 1).  A goal's first status
  EXECUTING (ROS 1: ACTIVE) is its start; its first SUCCEEDED, ABORTED or
  CANCELED (ROS 1: PREEMPTED) its end and outcome: success 1, 0, and for a
  canceled goal 0 (the map's ``canceled: skip`` leaves it out).  A goal that
  ends without having run (canceled while queued, ROS 1 REJECTED or RECALLED)
  is no attempt.
- the event topic (``/collabassess/events`` by default): ``std_msgs/msg/String``
  messages whose text is a JSON object ``{"event": NAME, "phase": "start" |
  "end", "success": true | false}``.  A start and the next end of the same
  name are one run of the action mapped to that event (success defaults to
  true); an event without a phase is an instant (an episode boundary).

Every time is the bag's own timestamp of the message (the time it was
recorded), in ns; an action's time is end - start in seconds.  Episodes: what
comes before the second start of the map's ``episode_start`` belongs to episode
1, each later start begins the next episode (a run belongs to the episode in
which it started); episodes are numbered 1, 2, ... in the order they ran.  A goal
still running when the recording stops leaves its episode out (a warning), if
that is the last one; earlier, it is an error.
"""

from __future__ import annotations

import json
from bisect import bisect_right
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from collabassess.data.bagmap import BagMap, Source, load_map
from collabassess.data.experiments import Uncertainty, measure_experiments
from collabassess.data.table import CsvText
from collabassess.diagnostics import Diagnostic, Severity
from collabassess.exception import BagError, DataError, DataWarning
from collabassess.simulate.episodes import EpisodeRow, rows_to_csv

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

    from collabassess.engine.options import EvaluationOptions
    from collabassess.parallel import Runner
    from collabassess.results import MeasuredStudy
    from collabassess.taskspec.spec import Spec

__all__ = [
    "BAG_SUFFIXES",
    "EVENT_TYPE",
    "ROS1_STATUS",
    "ROS2_STATUS",
    "Ingested",
    "Origin",
    "ingest_bag",
    "is_bag",
    "measure_bag",
    "read_bag",
    "relocate",
]

BAG_SUFFIXES = (".bag", ".mcap", ".db3")
ROS2_STATUS = "action_msgs/msg/GoalStatusArray"
ROS1_STATUS = "actionlib_msgs/msg/GoalStatusArray"
EVENT_TYPE = "std_msgs/msg/String"
_STATUS_SUFFIX = {ROS2_STATUS: "/_action/status", ROS1_STATUS: "/status"}
#: Status code -> what it says of the goal, per message type (the codes differ).
_PHASES = {
    ROS2_STATUS: {2: "running", 3: "running", 4: "succeeded", 5: "canceled", 6: "aborted"},
    ROS1_STATUS: {
        1: "running",
        6: "running",
        3: "succeeded",
        2: "canceled",
        4: "aborted",
        5: "dropped",
        8: "dropped",
    },
}
_NS = 1e9
_READ_TYPES = (ROS2_STATUS, ROS1_STATUS, EVENT_TYPE)


@dataclass(frozen=True)
class Origin:
    """Where a row of the converted CSV came from: a topic, and when in the recording."""

    topic: str
    seconds: float
    what: str

    def phrase(self) -> str:
        """``the goal ... of /pick, 12.500 s into the recording``."""
        return f"{self.what}, {self.seconds:.3f} s into the recording"


@dataclass(frozen=True)
class Ingested:
    """A bag turned into the experiment CSV, each row's origin and the notes on the way."""

    csv: CsvText
    origins: list[Origin]
    notes: list[Diagnostic] = field(default_factory=list)


@dataclass(frozen=True)
class _Run:
    action: str
    start: int
    end: int
    success: int
    origin: Origin


@dataclass
class _Collected:
    """What the messages said: finished runs, episode boundaries, runs left unfinished."""

    runs: list[_Run] = field(default_factory=list)
    boundaries: list[int] = field(default_factory=list)
    unfinished: list[tuple[int, Origin]] = field(default_factory=list)


def is_bag(path: str | Path) -> bool:
    """True for a path that names a ROS bag rather than a CSV (by suffix, or a folder).

    Examples
    --------
    >>> is_bag("run.mcap"), is_bag("run.bag"), is_bag("runs.csv")
    (True, True, False)
    """
    path = Path(path)
    return path.suffix in BAG_SUFFIXES or path.is_dir()


def _error(bag: str, topic: str, code: str, message: str, hint: str = "") -> BagError:
    return BagError([Diagnostic(bag, 0, 0, (topic,) if topic else (), code, message, hint)])


@contextmanager
def _reading(bag: Path) -> Iterator[AnyReader]:
    """The open reader; every failure of rosbags becomes a located ``unreadable-bag``."""
    name = str(bag)
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.rosbag1 import ReaderError as Ros1Error
        from rosbags.rosbag2 import ReaderError as Ros2Error
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise _error(
            name,
            "",
            "rosbags-missing",
            "reading ROS bags needs the rosbags package",
            "install the ros extra: pip install -e '.[ros]' (or pip install rosbags)",
        ) from None
    hint = (
        "a ROS 2 bag is a folder with metadata.yaml (or one .mcap or .db3 file), "
        "a ROS 1 bag one .bag file"
    )
    if not bag.exists():
        raise _error(name, "", "unreadable-bag", "the bag does not exist", "check the path")
    try:
        # Bags without embedded definitions (older sqlite3 ones) use the Humble types.
        humble = get_typestore(Stores.ROS2_HUMBLE)
        with AnyReader([bag], default_typestore=humble) as reader:
            _complete_types(reader, humble)
            yield reader
    except (AnyReaderError, Ros1Error, Ros2Error, OSError) as exc:
        raise _error(name, "", "unreadable-bag", f"cannot read the bag: {exc}", hint) from None


def _complete_types(reader: AnyReader, store: Typestore) -> None:
    """Add the types this module reads where the bag lacks their definitions.

    rosbags uses its default type store only for a bag with no definitions at
    all; a ROS 2 recorder that stored the other topics' definitions but could not
    resolve the hidden action topics' (older rosbag2 did so) would leave the status
    type unknown.  The ROS 2 Humble definitions fill the gap.
    """
    known = reader.typestore.fielddefs
    if any(c.msgtype in _READ_TYPES and c.msgtype not in known for c in reader.connections):
        reader.typestore.register({k: v for k, v in store.fielddefs.items() if k not in known})


def _server_of(connection: Connection) -> str:
    suffix = _STATUS_SUFFIX[connection.msgtype]
    topic = connection.topic
    return topic[: -len(suffix)] if topic.endswith(suffix) else topic


def _server_findings(
    bag_map: BagMap,
    bag: str,
    statuses: dict[str, list[Connection]],
    mapped: set[str],
    ignored: set[str],
) -> list[Diagnostic]:
    """A mapped action server with no status topic, and a server in the bag nobody mapped."""
    found: list[Diagnostic] = []
    for name in sorted(mapped - set(statuses)):
        source = Source("server", name)
        found.append(
            bag_map.doc.diagnostic(
                bag_map.path_of(source),
                "topic-not-in-bag",
                f"{bag} has no status topic of action server {name} (looked for "
                f"{name}/_action/status and {name}/status)",
                "action servers in the bag: " + (", ".join(sorted(statuses)) or "none"),
                at_value=True,
            )
        )
    for name in sorted(set(statuses) - mapped - ignored):
        found.append(
            Diagnostic(
                bag,
                0,
                0,
                (statuses[name][0].topic,),
                "unmapped-action-server",
                f"action server {name} is in the bag but not in the map {bag_map.file}",
                f"map it under actions: (ACTION: {{server: {name}}}), or list it under "
                "ignore: {servers: [...]}",
            )
        )
    return found


def _event_findings(
    reader: AnyReader, bag_map: BagMap, bag: str, events: list[Connection]
) -> list[Diagnostic]:
    """An event topic the map needs but the bag lacks, or one of the wrong message type."""
    found: list[Diagnostic] = []
    wants_events = any(s.kind == "event" for s in [*bag_map.actions, bag_map.episode_start])
    if wants_events and not events:
        first = next(s for s in [*bag_map.actions, bag_map.episode_start] if s.kind == "event")
        found.append(
            bag_map.doc.diagnostic(
                bag_map.path_of(first) or ("episode_start",),
                "topic-not-in-bag",
                f"{bag} has no event topic {bag_map.event_topic}, which {first} needs",
                "topics in the bag: " + ", ".join(sorted({c.topic for c in reader.connections})),
                at_value=True,
            )
        )
    for c in events:
        if c.msgtype != EVENT_TYPE:
            found.append(
                Diagnostic(
                    bag,
                    0,
                    0,
                    (c.topic,),
                    "wrong-type",
                    f"the event topic holds {c.msgtype}, not {EVENT_TYPE}",
                    "publish events as std_msgs/msg/String with a JSON object (docs/ros.md)",
                )
            )
    return found


def _topics(
    reader: AnyReader, bag_map: BagMap, bag: str
) -> tuple[list[Connection], dict[str, str]]:
    """The connections to read and the server of each status topic; refuses what does not fit.

    A topic may have several connections (ROS 1: one per publisher); all are read.
    """
    statuses: dict[str, list[Connection]] = {}
    for c in reader.connections:
        if c.msgtype in _STATUS_SUFFIX:
            statuses.setdefault(_server_of(c), []).append(c)
    mapped = {s.name for s in [*bag_map.actions, bag_map.episode_start] if s.kind == "server"}
    ignored = {s.name for s in bag_map.ignored if s.kind == "server"}
    events = [c for c in reader.connections if c.topic == bag_map.event_topic]
    found = _server_findings(bag_map, bag, statuses, mapped, ignored)
    found += _event_findings(reader, bag_map, bag, events)
    if found:
        raise BagError(found)
    wanted = [c for n in sorted(mapped) for c in statuses[n]]
    return wanted + events, {c.topic: _server_of(c) for c in wanted}


class _Reading:
    """The state of one pass over the messages (goals in flight, open events)."""

    def __init__(self, bag: str, bag_map: BagMap, start: int):
        self.bag, self.map, self.start = bag, bag_map, start
        self.out = _Collected()
        #: (server, goal id) -> (start ns or None, ended)
        self.goals: dict[tuple[str, str], tuple[int | None, bool]] = {}
        self.open_events: dict[str, int] = {}
        self.status_topics: dict[str, str] = {}

    def origin(self, topic: str, when: int, what: str) -> Origin:
        return Origin(topic, (when - self.start) / _NS, what)

    def fail(self, topic: str, when: int, code: str, message: str, hint: str = "") -> BagError:
        seconds = (when - self.start) / _NS
        return _error(
            self.bag, topic, code, f"{message} ({seconds:.3f} s into the recording)", hint
        )

    def status(self, server: str, topic: str, when: int, goal: str, phase: str) -> None:
        """One goal's entry in a status message."""
        self.status_topics[server] = topic
        start, ended = self.goals.get((server, goal), (None, False))
        source = Source("server", server)
        what = f"goal {goal[:8]} of {server}"
        if phase == "running":
            if ended:
                raise self.fail(
                    topic,
                    when,
                    "status-after-end",
                    f"{what} runs again after it ended",
                    "each goal id runs once; the recording may mix two sessions",
                )
            if start is None:
                self.goals[(server, goal)] = (when, False)
                if source == self.map.episode_start:
                    self.out.boundaries.append(when)
            return
        if ended:
            return  # a finished goal stays in the status list for a while
        self.goals[(server, goal)] = (start, True)
        if phase == "dropped" or (start is None and phase == "canceled"):
            return
        if start is None:
            raise self.fail(
                topic,
                when,
                "missing-start",
                f"{what} {phase} without a status EXECUTING first",
                "record the status topic from before the goal starts",
            )
        if phase == "canceled" and self.map.canceled == "skip":
            return
        run = _Run(
            self.map.actions[source],
            start,
            when,
            int(phase == "succeeded"),
            self.origin(topic, when, what),
        )
        self.out.runs.append(run)

    def event(self, topic: str, when: int, text: str) -> None:
        """One message of the event topic."""
        name, phase, success = self._parse_event(topic, when, text)
        source = Source("event", name)
        if source == self.map.episode_start and phase != "end":
            self.out.boundaries.append(when)
        if source not in self.map.actions:
            if source != self.map.episode_start and source not in self.map.ignored:
                raise self.fail(
                    topic,
                    when,
                    "unmapped-event",
                    f"event {name!r} is in the bag but not in the map {self.map.file}",
                    f"map it under actions: (ACTION: {{event: {name}}}), or list it under "
                    "ignore: {events: [...]}",
                )
            return
        if phase is None:
            raise self.fail(
                topic,
                when,
                "bad-event",
                f"event {name!r} of action {self.map.actions[source]!r} has no phase",
                'send {"phase": "start"} when it begins and "end" when it ends',
            )
        if phase == "start":
            if name in self.open_events:
                raise self.fail(
                    topic,
                    when,
                    "event-already-started",
                    f"event {name!r} starts again before it ended",
                    "send an end between two starts",
                )
            self.open_events[name] = when
            return
        if name not in self.open_events:
            raise self.fail(
                topic,
                when,
                "event-not-started",
                f"event {name!r} ends without a start",
                'send {"phase": "start"} when it begins',
            )
        begun = self.open_events.pop(name)
        self.out.runs.append(
            _Run(
                self.map.actions[source],
                begun,
                when,
                int(success),
                self.origin(topic, when, f"event {name!r}"),
            )
        )

    def _parse_event(self, topic: str, when: int, text: str) -> tuple[str, str | None, bool]:
        try:
            data = json.loads(text)
        except ValueError:
            data = None
        expected = '{"event": NAME, "phase": "start"|"end", "success": true|false}'
        if not isinstance(data, dict) or not isinstance(data.get("event"), str):
            raise self.fail(
                topic,
                when,
                "bad-event",
                f"cannot read the event {text[:60]!r}",
                f"write {expected}",
            )
        phase, success = data.get("phase"), data.get("success", True)
        if phase not in (None, "start", "end") or not isinstance(success, bool):
            raise self.fail(
                topic,
                when,
                "bad-event",
                f"cannot read the event {text[:60]!r}",
                f"write {expected}",
            )
        return data["event"].strip(), phase, success

    def finish(self) -> _Collected:
        for (server, goal), (start, ended) in self.goals.items():
            if start is not None and not ended:
                topic = self.status_topics[server]
                self.out.unfinished.append(
                    (start, self.origin(topic, start, f"goal {goal[:8]} of {server}"))
                )
        for name, start in self.open_events.items():
            self.out.unfinished.append(
                (start, self.origin(self.map.event_topic, start, f"event {name!r}"))
            )
        return self.out


def _goal_id(entry: Any, msgtype: str) -> str:
    """The goal's id as text: the UUID in hex (ROS 2), the id string (ROS 1)."""
    if msgtype == ROS2_STATUS:
        return bytes(entry.goal_info.goal_id.uuid).hex()
    return str(entry.goal_id.id)


def _collect(reader: AnyReader, bag_map: BagMap, bag: str) -> _Collected:
    wanted, by_topic = _topics(reader, bag_map, bag)
    if not wanted:
        return _Collected()  # (an empty list would make rosbags read every topic)
    reading = _Reading(bag, bag_map, reader.start_time)
    for connection, when, raw in reader.messages(connections=wanted):
        message = _deserialize(reader, reading, connection, when, raw)
        if connection.msgtype == EVENT_TYPE:
            reading.event(connection.topic, when, str(message.data))
            continue
        phases = _PHASES[connection.msgtype]
        for entry in message.status_list:
            phase = phases.get(int(entry.status))
            if phase is not None:
                goal = _goal_id(entry, connection.msgtype)
                reading.status(by_topic[connection.topic], connection.topic, when, goal, phase)
    return reading.finish()


def _deserialize(
    reader: AnyReader, reading: _Reading, connection: Connection, when: int, raw: bytes
) -> Any:
    from rosbags.highlevel import AnyReaderError

    try:
        return reader.deserialize(raw, connection.msgtype)
    except (AnyReaderError, ValueError, IndexError) as exc:
        raise reading.fail(
            connection.topic,
            when,
            "bad-message",
            f"cannot decode a {connection.msgtype}: {exc}",
            "the bag is damaged, or its type definition does not match the data",
        ) from None


def _episodes(collected: _Collected, bag: str) -> tuple[list[tuple[int, _Run]], list[Diagnostic]]:
    """Each run with its episode (1, 2, ...); an unfinished last episode is left out."""
    boundaries = sorted(collected.boundaries)

    def episode(start: int) -> int:
        return max(1, bisect_right(boundaries, start))

    runs = sorted(collected.runs, key=lambda r: (r.start, r.end))
    numbered = [(episode(r.start), r) for r in runs]
    last = max([e for e, _ in numbered] + [episode(s) for s, _ in collected.unfinished], default=0)
    notes = []
    for start, origin in sorted(collected.unfinished, key=lambda u: u[0]):
        if episode(start) != last:
            raise _error(
                bag,
                origin.topic,
                "unfinished-goal",
                f"{origin.phrase()} started but never ended, and later episodes ran",
                "record the whole run; a goal that never ends means lost messages",
            )
        notes.append(
            Diagnostic(
                bag,
                0,
                0,
                (origin.topic,),
                "unfinished-episode",
                f"the last episode is left out: {origin.phrase()} was still running when the "
                "recording stopped",
                "stop the recording after the episode ends",
                Severity.WARNING,
            )
        )
    if notes:
        numbered = [(e, r) for e, r in numbered if e != last]
    dense = {e: i + 1 for i, e in enumerate(sorted({e for e, _ in numbered}))}
    return [(dense[e], r) for e, r in numbered], notes


def read_bag(bag: str | Path, bag_map: BagMap) -> Ingested:
    """Read a bag through its map into the experiment CSV that ``evaluate --data`` reads.

    Parameters
    ----------
    bag
        A ROS 1 ``.bag`` file, a ROS 2 bag folder, or one ``.mcap`` / ``.db3`` file.
    bag_map
        The checked topic map (:func:`~collabassess.data.bagmap.load_map`).

    Returns
    -------
    Ingested
        The CSV (columns ``experiment, replicate, action, time, success`` and the
        experiment's metadata), each row's origin in the bag, and warnings.

    Raises
    ------
    BagError
        An unreadable bag, a mapped server or event topic missing, a status
        topic or event the map does not name, an event that cannot be read, a
        goal that ends without starting; located at the map entry or at the
        bag's topic and time.
    """
    name = str(bag)
    with _reading(Path(bag)) as reader:
        collected = _collect(reader, bag_map, name)
    numbered, notes = _episodes(collected, name)
    if not numbered:
        raise _error(
            name,
            "",
            "no-runs",
            "the bag has no finished run of a mapped action",
            f"check the map {bag_map.file} against the bag's topics",
        )
    rows = [
        EpisodeRow(bag_map.experiment, e, r.action, (r.end - r.start) / _NS, r.success)
        for e, r in numbered
    ]
    text = rows_to_csv(rows, {bag_map.experiment: bag_map.metadata})
    return Ingested(CsvText(name, text), [r.origin for _, r in numbered], notes)


def ingest_bag(bag: str | Path, map_path: str | Path, spec: Spec | None = None) -> Ingested:
    """``collabassess ingest``: the bag's experiment CSV (the map checked against ``spec``).

    Raises
    ------
    BagError
        As :func:`read_bag`, and the map's findings.
    """
    return read_bag(bag, load_map(map_path, spec))


def relocate(error: DataError, ingested: Ingested) -> BagError:
    """A finding about a row of the converted CSV, told at its place in the bag.

    Examples
    --------
    >>> from collabassess.data.table import data_error
    >>> found = Ingested(CsvText("run.mcap", ""), [Origin("/gd/_action/status", 2.5, "goal 1")])
    >>> print(relocate(data_error("run.mcap", 2, "time", "x", "bad"), found))
    run.mcap: /gd/_action/status: error[x]: bad (goal 1, 2.500 s into the recording)
    """
    return BagError([_at_origin(d, ingested) for d in error.diagnostics])


def _at_origin(d: Diagnostic, ingested: Ingested) -> Diagnostic:
    """A finding about a row of the converted CSV, at the bag's topic and time instead."""
    row = d.line - 2
    if d.file == ingested.csv.name and 0 <= row < len(ingested.origins):
        origin = ingested.origins[row]
        return Diagnostic(
            d.file,
            0,
            0,
            (origin.topic,),
            d.code,
            f"{d.message} ({origin.phrase()})",
            d.hint,
            d.severity,
        )
    return Diagnostic(d.file, 0, 0, (), d.code, d.message, d.hint, d.severity)


def measure_bag(
    spec: Spec,
    bag: str | Path,
    map_path: str | Path,
    *,
    options: EvaluationOptions | None = None,
    task_plans: list[str] | None = None,
    uncertainty: Uncertainty | None = None,
    runner: Runner | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[MeasuredStudy, list[Diagnostic]]:
    """``evaluate --data BAG --map MAP``: the bag's experiment, measured as its CSV would be.

    Returns
    -------
    tuple
        The measured study (its ``file`` is the bag) and the warnings of the
        reading, the experiments' own findings (a cut-off episode) among them,
        told at the bag's topic and time rather than as warnings of the CSV.

    Raises
    ------
    BagError
        The map's findings (checked against ``spec``), the bag's, and the
        experiment's findings told at the bag's topic and time.
    """
    import dataclasses
    import warnings

    ingested = ingest_bag(bag, map_path, spec)
    try:
        with warnings.catch_warnings():
            # The converted CSV's lines mean nothing to the user: said below, at the bag's place.
            warnings.simplefilter("ignore", DataWarning)
            study = measure_experiments(
                spec, ingested.csv, progress, options, task_plans, uncertainty, runner
            )
    except DataError as exc:
        raise relocate(exc, ingested) from None
    experiments = [
        dataclasses.replace(e, findings=tuple(_at_origin(d, ingested) for d in e.findings))
        for e in study.experiments
    ]
    found = [d for e in experiments for d in e.findings]
    return dataclasses.replace(study, experiments=experiments), [*ingested.notes, *found]
