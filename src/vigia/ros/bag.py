"""Reading a rosbag2 recording (MCAP or sqlite3) into telemetry, with ``rosbags``.

Each odometry message makes one :class:`~vigia.supervisor.Telemetry` sample: its pose and twist,
the last command, plan and goal received before it (a message at the same timestamp as the
odometry counts as before it). Where the bag has a map-frame pose estimate (AMCL's
``/amcl_pose``), the odometry pose is carried into the map frame by the correction that the
latest estimate makes to the odometry received just before it, as a map-to-odom transform does.

What cannot be read is an error that says what to do; what can be read only in part is a stated
degradation, listed in :attr:`Recording.warnings`:

- no command topic: ``v_cmd, w_cmd`` are ``nan``, so EPM ignores (and counts) every sample;
- no plan topic: ``path`` stays ``None`` (progress is measured straight to the goal);
- no goal topic (Nav2 takes goals by action): the goal is the end of the plan, if any;
- no pose estimate while the odometry and the plan name different frames: said, since progress
  along the plan is then measured across frames; samples before the first estimate: counted;
- a topic of a type vigia does not read: listed in :attr:`Recording.skipped`;
- fewer messages than the bag's metadata lists (a cut file that still opens): listed;
- stamps that jump forward by more than ``max_gap``: listed, and the monitors restart there;
- stamps that go back by more than ``max_backwards``: an error (two clocks mixed), unless the
  replay uses the bag's log times (``time="log"``); smaller steps back are late messages,
  counted by the monitors as out of order.
"""

from __future__ import annotations

from collections import Counter
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from tqdm import tqdm

import vigia.ros.messages as m
from vigia.core.io import foreign, parse_json
from vigia.core.telemetry import Telemetry
from vigia.errors import did_you_mean
from vigia.extras import require
from vigia.monitors.base import DEFAULT_MAX_GAP
from vigia.ros.mcap import BagError, readable, scan

Reader = require("ros", "rosbags.rosbag2").Reader

TimeSource = Literal["header", "log"]
#: The topics vigia writes about its own run (read back to replay a recorded run exactly).
VIGIA_RUN, VIGIA_STEP, VIGIA_END = "/vigia/run", "/vigia/step", "/vigia/end"


@dataclass(frozen=True)
class Topics:
    """Where the telemetry is; the defaults are the topic names of Nav2."""

    odom: str = "/odom"
    cmd_vel: str = "/cmd_vel"
    plan: str = "/plan"
    goal: str = "/goal_pose"
    pose: str = "/amcl_pose"

    def expected_types(self) -> dict[str, tuple[str, ...]]:
        return {self.odom: (m.ODOMETRY,), self.cmd_vel: (m.TWIST, m.TWIST_STAMPED),
                self.plan: (m.PATH,), self.goal: (m.POSE_STAMPED,),
                self.pose: (m.POSE_COVARIANCE_STAMPED, m.POSE_STAMPED),
                VIGIA_RUN: (m.STRING,), VIGIA_STEP: (m.STRING,), VIGIA_END: (m.STRING,)}


#: Nav2's topic names.
NAV2_TOPICS = Topics()


@dataclass(frozen=True, eq=False)
class Recording:
    """A bag read as telemetry, with what vigia recorded about its own run when it is there."""

    path: Path
    samples: tuple[Telemetry, ...]
    #: Messages read per topic.
    counts: dict[str, int]
    #: Topics left unread and why.
    skipped: dict[str, str]
    warnings: tuple[str, ...]
    #: vigia's records of a run it recorded (``run`` header, ``step`` records, ``end`` summary).
    run: dict[str, Any] | None = None
    steps: tuple[dict[str, Any], ...] = ()
    end: dict[str, Any] | None = field(default=None)


def read_bag(path: str | Path, *, topics: Topics = NAV2_TOPICS, time: TimeSource = "header",
             max_backwards: float = 0.5, max_gap: float = DEFAULT_MAX_GAP) -> Recording:
    """The telemetry in the rosbag2 at ``path`` (a bag folder, or its ``.mcap``/``.db3`` file)."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (give the bag's folder or its .mcap/.db3 file)")
    target, warnings = _storage(path)
    with foreign(str(path), "bag", "is it truncated or still being written? `ros2 bag "
                 "reindex` can rebuild the metadata of a bag that was cut short", BagError):
        layout = scan(target) if target.suffix == ".mcap" else None
        if layout is not None and not layout.closed:
            if not layout.chunks:
                raise BagError(f"{target}: the recording was cut before its first whole chunk "
                               f"({layout.size:,} bytes, no footer): nothing in it can be read")
            warnings.append(f"{target.name} was not closed (the recording was cut short): read "
                            f"up to its last whole chunk, {layout.data_end:,} of "
                            f"{layout.size:,} bytes ({layout.chunks} chunks)")
        with (readable(target, layout) if layout else nullcontext(target) as file,
              Reader(file) as reader):
            return _read(reader, path, topics, time, max_backwards, max_gap, warnings)


def _storage(path: Path) -> tuple[Path, list[str]]:
    """What to open for ``path``: a bag's folder, or its one storage file where its
    ``metadata.yaml`` was never written or the file is MCAP (checked and, when cut, read up to
    its last whole chunk)."""
    if not path.is_dir():
        return path, []
    files = sorted(f for f in path.iterdir() if f.suffix in (".mcap", ".db3"))
    if (path / "metadata.yaml").exists():
        return (files[0] if len(files) == 1 and files[0].suffix == ".mcap" else path), []
    if len(files) != 1:
        raise BagError(f"{path}: no metadata.yaml and {len(files)} storage files (.mcap, .db3): "
                       "`ros2 bag reindex` can rebuild the metadata of a bag that was cut short")
    return files[0], [f"no metadata.yaml (the recording was not closed): read "
                      f"{files[0].name} alone"]


def _read(reader: Reader, path: Path, topics: Topics, time: TimeSource, max_backwards: float,
          max_gap: float, warnings: list[str]) -> Recording:
    expected = topics.expected_types()
    present = {c.topic: c.msgtype for c in reader.connections}
    if topics.odom not in present:
        odometry = [t for t, kind in present.items() if kind == m.ODOMETRY]
        hint = (f"; odometry is on {', '.join(odometry)}: pass --odom TOPIC" if odometry
                else "; it holds no nav_msgs/msg/Odometry at all")
        raise BagError(f"{path}: no odometry topic {topics.odom!r}"
                       f"{did_you_mean(topics.odom, present)}{hint}; its topics: "
                       f"{', '.join(sorted(present)) or 'none'}")
    skipped = {}
    wanted = []
    for c in reader.connections:
        if c.topic not in expected:
            skipped[c.topic] = f"{c.msgtype}: not a topic vigia reads"
        elif c.msgtype not in expected[c.topic]:
            raise BagError(f"{path}: topic {c.topic} has type {c.msgtype}, expected "
                           f"{' or '.join(expected[c.topic])}: record that type there, or "
                           "name the right topic (--odom, --cmd-vel, --plan, --goal)")
        else:
            wanted.append(c)
    for label, topic in (("command", topics.cmd_vel), ("plan", topics.plan),
                         ("goal", topics.goal)):
        if topic not in present:
            warnings.append(f"no {label} topic {topic!r}"
                            f"{did_you_mean(topic, present)}: {_MISSING[label]}")
    events = []
    counts: Counter[str] = Counter()
    total = sum(c.msgcount for c in wanted)
    for order, (c, log_ns, raw) in enumerate(tqdm(
            reader.messages(connections=wanted), total=total, desc=f"reading {path.name}",
            unit="msg", disable=None, leave=False)):
        counts[c.topic] += 1
        msg = m.TYPESTORE.deserialize_cdr(raw, c.msgtype)
        # at one timestamp: commands, plans and goals, then the odometry, then the estimate
        rank = {topics.odom: 1, topics.pose: 2}.get(c.topic, 0)
        events.append((log_ns, rank, order, c.topic, msg))
    if not counts[topics.odom]:
        raise BagError(f"{path}: topic {topics.odom} holds no messages")
    short = {c.topic: c.msgcount - counts[c.topic] for c in wanted if counts[c.topic] < c.msgcount}
    if short:
        warnings.append("fewer messages than the metadata lists (the bag was cut short?): "
                        + ", ".join(f"{t} {n} missing" for t, n in sorted(short.items())))
    events.sort(key=lambda e: e[:3])
    samples = _telemetry(events, topics, time, path, max_backwards, max_gap, warnings)
    vigia = {topic: [_record(e[4].data, path, topic) for e in events if e[3] == topic]
             for topic in (VIGIA_RUN, VIGIA_STEP, VIGIA_END)}
    return Recording(path, tuple(samples), dict(counts), skipped, tuple(warnings),
                     (vigia[VIGIA_RUN] or [None])[0], tuple(vigia[VIGIA_STEP]),
                     (vigia[VIGIA_END] or [None])[0])


def _record(text: str, path: Path, topic: str) -> dict[str, Any]:
    """One of vigia's JSON records on ``topic`` of the bag, which must be a JSON object."""
    value = parse_json(text, f"{path}:{topic}")
    if not isinstance(value, dict):
        raise BagError(f"{path}: a message on {topic} is no JSON object: {text[:40]!r}")
    return value


_MISSING = {
    "command": "the commanded speed is unknown (nan), so EPM cannot judge and counts every "
               "sample as nan",
    "plan": "no path: progress is measured straight to the goal",
    "goal": "the goal is taken as the end of the plan (Nav2 sends goals by action, not topic); "
            "with no plan either, EPS expects progress only while the robot is commanded to "
            "move",
}


def _telemetry(events: list[tuple[int, int, int, str, Any]], topics: Topics, time: TimeSource,
               path: Path, max_backwards: float, max_gap: float, warnings: list[str]
               ) -> list[Telemetry]:
    cmd: tuple[float, float] = (float("nan"), float("nan"))
    plan, goal = None, None
    samples: list[Telemetry] = []
    latest, jumps = None, []
    frames: dict[str, str] = {}
    frame = m.OdomToMap()
    before_estimate = 0
    has_estimate = any(e[3] == topics.pose for e in events)
    for log_ns, _, _, topic, msg in events:
        if topic == topics.pose:
            frame.estimate(m.planar(msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose))
        elif topic == topics.cmd_vel:
            twist = msg.twist if hasattr(msg, "twist") else msg
            cmd = (twist.linear.x, twist.angular.z)
        elif topic == topics.plan:
            plan = m.path_points(msg)
            frames.setdefault("plan", msg.header.frame_id)
        elif topic == topics.goal:
            goal = (msg.pose.position.x, msg.pose.position.y)
        elif topic == topics.odom:
            t = m.seconds(msg.header.stamp) if time == "header" else log_ns * 1e-9
            if latest is not None and t < latest - max_backwards:
                raise BagError(
                    f"{path}: the stamps of {topic} jump back {latest - t:.3f} s at log time "
                    f"{log_ns * 1e-9:.3f} s (from {latest:.3f} s to {t:.3f} s): the recording "
                    "mixes two clocks; replay it by the bag's log times (--time log)")
            if latest is not None and t - latest > max_gap:
                jumps.append(f"{latest:.3f} s -> {t:.3f} s")
            latest = t if latest is None else max(latest, t)
            frames.setdefault("odometry", msg.header.frame_id)
            pose, twist = msg.pose.pose, msg.twist.twist
            x, y, theta = frame.to_map(m.planar(pose))
            before_estimate += has_estimate and not frame.corrected
            if goal is None and plan is not None and len(plan):
                aim: tuple[float, float] | None = (float(plan[-1, 0]), float(plan[-1, 1]))
            else:
                aim = goal
            samples.append(Telemetry(t, x, y, theta, twist.linear.x, twist.angular.z, cmd[0],
                                     cmd[1], plan, aim))
    if before_estimate:
        warnings.append(f"{before_estimate} odometry sample(s) before the first pose estimate on "
                        f"{topics.pose} keep the odometry frame")
    if not has_estimate and frames.get("odometry", "") != frames.get("plan", frames.get(
            "odometry", "")):
        warnings.append(f"the odometry is in frame {frames['odometry']!r} and the plan in "
                        f"{frames['plan']!r}, and there is no pose estimate ({topics.pose}): "
                        "progress along the plan is measured across frames; pass --pose TOPIC")
    if jumps:
        warnings.append(f"{len(jumps)} forward jump(s) of the clock longer than {max_gap:g} s "
                        f"({'; '.join(jumps[:3])}{', ...' if len(jumps) > 3 else ''}): the "
                        "monitors restart after each")
    return samples
