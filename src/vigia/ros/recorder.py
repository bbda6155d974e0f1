"""Recording a supervised run as a rosbag2, for Foxglove, ``ros2 bag`` and ``vigia replay``.

:class:`BagRecorder` is a :class:`~vigia.supervisor.Sink`. It writes the robot's telemetry on
Nav2's topics (``nav_msgs/msg/Odometry``, ``geometry_msgs/msg/Twist``, ``nav_msgs/msg/Path`` and
``geometry_msgs/msg/PoseStamped``, the last two when they change) and, at the end of every
POMDP step, what the supervisor saw and did in standard types:

- ``/vigia/diagnostics`` (``diagnostic_msgs/msg/DiagnosticArray``): one status per monitor
  (WARN with why it fired, or OK), one with the belief per component, one with the decision;
- ``/vigia/belief/<COMPONENT>`` (``std_msgs/msg/Float64``): P(component), to plot;
- ``/vigia/action`` (``std_msgs/msg/String``): ``"NP: most likely state NNP ..."``;
- ``/vigia/run``, ``/vigia/step``, ``/vigia/end`` (``std_msgs/msg/String``): the JSON trace
  records, from which ``vigia replay`` repeats the run exactly.

A crash loses at most the last second: at the end of a POMDP step, once a second of wall time or
of stamps has passed since the last, the recorder closes the MCAP chunk and flushes it to the
file (sqlite3: commits). :func:`vigia.ros.read_bag` reads a bag that was never closed up to its
last whole chunk.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any, Literal

import numpy as np

import vigia.ros.messages as m
from vigia.core.telemetry import Telemetry
from vigia.extras import require
from vigia.ros.bag import NAV2_TOPICS, VIGIA_END, VIGIA_RUN, VIGIA_STEP, BagError, Topics
from vigia.supervisor.trace import StepRecord

_rosbag2 = require("ros", "rosbags.rosbag2")
StoragePlugin, Writer = _rosbag2.StoragePlugin, _rosbag2.Writer
McapWriter = require("ros", "rosbags.rosbag2.storage_mcap").McapWriter
Sqlite3Writer = require("ros", "rosbags.rosbag2.storage_sqlite3").Sqlite3Writer

Storage = Literal["mcap", "sqlite3"]
#: Seconds (of wall time, or of stamps) after which what was recorded is put in the file.
FLUSH_EVERY = 1.0


class BagRecorder:
    """Records a run into the new rosbag2 folder ``path`` (MCAP unless ``storage="sqlite3"``).

    Attach it as a sink: ``Supervisor(..., sinks=[BagRecorder("runs/x.bag")])``. A sample with
    a non-finite time cannot be stamped; it is left out and counted in ``/vigia/end``.
    """

    def __init__(self, path: str | Path, *, topics: Topics = NAV2_TOPICS, storage: Storage = "mcap",
                 frame: str = "map") -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already: a bag is written into a new folder; "
                           "remove it or choose another")
        if storage not in ("mcap", "sqlite3"):
            raise BagError(f"unknown bag storage {storage!r}: mcap or sqlite3")
        self.topics, self.frame = topics, frame
        self._plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer: Writer | None = None
        self._connections: dict[str, Any] = {}
        self._monitors: list[str] = []
        self._plan: np.ndarray | None = None
        self._goal: tuple[float, float] | None = None
        self.unstamped = 0
        self._flushed = (time.monotonic(), -math.inf)  # wall time, stamp

    def _write(self, topic: str, msgtype: str, t: float, msg: Any) -> None:
        assert self._writer is not None
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msgtype, typestore=m.TYPESTORE)
            self._connections[topic] = conn
        self._writer.write(conn, m.nanoseconds(t), m.TYPESTORE.serialize_cdr(msg, msgtype))

    def begin(self, header: dict[str, object]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=self._plugin)
        self._writer.open()
        self._monitors = [str(mon["name"]) for mon in header["monitors"]]  # type: ignore[index, union-attr, attr-defined]
        t = float(header["t_start"])  # type: ignore[arg-type]
        self._write(VIGIA_RUN, m.STRING, t, m.string(json.dumps(header)))

    def _sample(self, s: Telemetry) -> None:
        if not np.isfinite(s.t):
            self.unstamped += 1
            return
        topics = self.topics
        self._write(topics.cmd_vel, m.TWIST, s.t, m.command(s))
        if s.path is not None and (self._plan is None or not np.array_equal(s.path, self._plan)):
            self._plan = s.path
            self._write(topics.plan, m.PATH, s.t, m.plan(s.t, s.path, self.frame))
        if s.goal is not None and s.goal != self._goal:
            self._goal = s.goal
            self._write(topics.goal, m.POSE_STAMPED, s.t, m.goal(s.t, s.goal, self.frame))
        self._write(topics.odom, m.ODOMETRY, s.t, m.odometry(s, self.frame))

    def step(self, record: StepRecord) -> None:
        for s in record.samples:
            self._sample(s)
        t = record.t_end
        self._write("/vigia/diagnostics", m.DIAGNOSTIC_ARRAY, t,
                    m.diagnostics(t, m.step_statuses(record, self._monitors)))
        for component, p in record.marginals.items():
            self._write(f"/vigia/belief/{component}", m.FLOAT64, t, m.float64(p))
        self._write("/vigia/action", m.STRING, t,
                    m.string(f"{record.next_action}: {record.reason}"))
        self._write(VIGIA_STEP, m.STRING, t, m.string(json.dumps(record.as_json())))
        wall, stamp = self._flushed
        now = time.monotonic()
        if now - wall >= FLUSH_EVERY or t - stamp >= FLUSH_EVERY:
            self._flush(now, t)

    def _flush(self, now: float, t: float) -> None:
        """Put everything recorded so far in the file: a crash after this loses none of it."""
        storage = self._writer.storage if self._writer is not None else None
        if isinstance(storage, McapWriter):
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        elif isinstance(storage, Sqlite3Writer):
            storage.conn.commit()
        self._flushed = (now, t)

    def end(self, summary: dict[str, object]) -> None:
        if self._writer is None:
            return
        t = float(summary["t_end"])  # type: ignore[arg-type]
        self._write(VIGIA_END, m.STRING, t,
                    m.string(json.dumps({**summary, "unstamped_samples": self.unstamped})))
        self._writer.close()
        self._writer = None
