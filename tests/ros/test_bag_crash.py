"""A recording survives a crash: a SIGKILLed `vigia run --bag` leaves a bag that replays up to its
last whole chunk, losing at most the last second; cut and lying MCAP files are typed errors."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vigia
from vigia.cli import main
from vigia.ros import BagError, read_bag
from vigia.ros.mcap import MAGIC, scan
from vigia.ros.recorder import FLUSH_EVERY
from vigia.supervisor import read_trace


def test_a_killed_run_leaves_a_bag_that_replays_up_to_its_last_whole_chunk(tmp_path, capsys):
    bag, out = tmp_path / "bag", tmp_path / "runs"
    src = str(Path(vigia.__file__).parents[1])
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    command = "import sys; from vigia.cli import main; sys.exit(main())"
    run = subprocess.Popen([sys.executable, "-c", command, "run", "blocked-corridor",
                            "--bag", str(bag), "--out", str(out), "--json"], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and run.poll() is None:
            mcap = bag / "bag.mcap"
            if mcap.exists() and scan(mcap).chunks >= 3:
                break
            time.sleep(0.2)
        assert run.poll() is None, run.stderr.read().decode() if run.stderr else ""
        run.send_signal(signal.SIGKILL)
    finally:
        run.kill()
        run.wait(10)
    assert not (bag / "metadata.yaml").exists()  # never closed
    recording = read_bag(bag)
    assert recording.end is None and recording.steps
    assert any("not closed (the recording was cut short): read up to its last whole chunk" in w
               for w in recording.warnings)
    # The trace (flushed every line) has every step; the bag loses at most the last second.
    traced = [r for r in read_trace(out / "blocked-corridor-seed0.jsonl") if r["kind"] == "step"]
    kept = list(recording.steps)
    assert [r["index"] for r in kept] == [r["index"] for r in traced[:len(kept)]]
    last = kept[-1]["t_end"]
    lost = traced[len(kept):-1]  # the very last may be in the trace and not yet in the bag
    assert all(r["t_end"] - last < FLUSH_EVERY for r in lost), (last, lost)
    assert main(["replay", str(bag), "--out", str(tmp_path / "again"), "--json"]) == 0
    replayed = json.loads(capsys.readouterr().out)
    assert replayed["actions"][:len(kept)] == [r["action"] for r in kept]


def _mcap(tmp_path: Path, data: bytes) -> Path:
    path = tmp_path / "bad.mcap"
    path.write_bytes(data)
    return path


def test_an_mcap_header_claiming_exabytes_is_refused_before_reading(tmp_path):
    # 58 bytes: the magic, a header record whose length reads 4.4e18, a footer
    footer = bytes([0x02]) + struct.pack("<QQQI", 20, 0, 0, 0) + MAGIC
    data = MAGIC + bytes([0x01]) + struct.pack("<Q", 4_400_000_000_000_000_000) + b"\0" * 4
    path = _mcap(tmp_path, data + footer)
    assert path.stat().st_size == 58
    with pytest.raises(BagError, match=r"bad.mcap: the record at byte 8 \(opcode 0x01\) claims "
                                       r"4,400,000,000,000,000,000 bytes; the file has 4 after it"):
        read_bag(path)


def test_a_chunk_that_would_decompress_past_the_budget_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("VIGIA_MEMORY_BUDGET", str(1 << 20))
    chunk = struct.pack("<QQQI", 0, 0, 1 << 40, 0) + struct.pack("<I", 4) + b"zstd" + \
        struct.pack("<Q", 0)
    footer = bytes([0x02]) + struct.pack("<QQQI", 20, 0, 0, 0) + MAGIC
    path = _mcap(tmp_path, MAGIC + bytes([0x06]) + struct.pack("<Q", len(chunk)) + chunk + footer)
    with pytest.raises(vigia.MemoryBudgetError, match=r"bad.mcap: the chunk at byte 8 would take "
                                                      r"about .* GiB"):
        read_bag(path)


def test_not_an_mcap_file(tmp_path):
    with pytest.raises(BagError, match=r"bad.mcap: not an MCAP file"):
        read_bag(_mcap(tmp_path, b"\xff" * 40))
