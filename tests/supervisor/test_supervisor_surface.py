"""The public surface of the supervisor, monitors and ros packages, pinned."""

import vigia.monitors
import vigia.ros
import vigia.supervisor


def test_public_names():
    assert vigia.supervisor.__all__ == [
        "DEFAULT_TIMEOUTS", "FOLLOW_PATH", "ActionOutcome", "Adapter", "AdapterError", "Clock",
        "FakeAdapter", "JsonlTrace", "RunResult", "SimulatedClock", "Sink", "StepRecord",
        "StepResult", "StopReason", "Supervisor", "SupervisorConfig", "Telemetry", "WallClock",
        "path_length", "read_trace"]
    assert vigia.monitors.__all__ == [
        "MONITOR_KINDS", "LoopMonitor", "Monitor", "MotionProgressMonitor", "NoPathMonitor",
        "ProgressMonitor", "SpinMonitor", "Symptom", "Watchdog", "build_monitors", "load_monitors",
        "read_config"]
    assert vigia.ros.__all__ == ["BagError", "BagRecorder", "RecordedOutcomes", "Recording",
                                 "Topics", "read_bag", "recorded_setup", "replay"]
    for module in (vigia.supervisor, vigia.monitors, vigia.ros):
        assert all(hasattr(module, name) for name in module.__all__)
