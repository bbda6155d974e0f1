"""The supervisor runs a generated model past the flat path (n = 32) on the bench's adapter."""

from __future__ import annotations

import io
import json

from vigia.bench.runner import run_scenario
from vigia.bench.scenario import load_scenario
from vigia.model.generated import generated_model
from vigia.supervisor import JsonlTrace


def test_n32_leaves_the_blocked_corridor_to_the_stack_with_a_projected_belief():
    trace = io.StringIO()
    run = run_scenario(load_scenario("blocked-corridor"), generated_model(32), seed=0,
                       sinks=[JsonlTrace(trace)])
    assert run.reached_goal and run.recoveries == []  # the stack replans round the boxes
    header = json.loads(trace.getvalue().splitlines()[0])
    assert header["belief"].startswith("factored projected (Boyen-Koller)")
    last = run.result.steps[-1]
    batteries = [c for c in generated_model(32).components if not c.is_binary]
    assert len(last.marginals) == 32 + len(batteries)  # low and empty for each battery
    assert last.top_states[0][0] == "nominal" and "sub-model" in last.reason
