"""Every defect class of issue 15, each with a minimal input: a typed error naming the file (or a
documented safe outcome), and through the command line exit status 2 and one message."""

from __future__ import annotations

import shutil
import time
import tracemalloc
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.cli import main
from vigia.errors import MemoryBudgetError, ParseError, VigiaError
from vigia.formats.alpha import read_sarsop_policy
from vigia.formats.cassandra import parse_pomdp
from vigia.formats.factored import read_factored
from vigia.fuzz import run_seeds
from vigia.model import POMDP, RewardRules, consistency_problems
from vigia.model.robot import robot_model
from vigia.supervisor import read_trace

HEAD = "discount: 0.9\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n"
BODY = "T: * identity\nO: * uniform\n"
SCENARIOS = Path(str(resources.files("vigia") / "data" / "scenarios"))


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run ``vigia ARGV``: it must exit 2 with one error message (a hint line may follow)."""
    assert main(list(argv)) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"vigia {argv[0]}: error: ") and "Traceback" not in err, err
    assert err.count("vigia ") == 1, err
    return err


def write(folder: Path, name: str, data: str | bytes) -> str:
    path = folder / name
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return str(path)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A bag of a short supervised run, to replay with a bad config."""
    folder = tmp_path_factory.mktemp("bag")
    run_seeds(folder)
    return str(folder / "seed-bag")


# --------------------------------------------------------------- one non-UTF-8 byte, anywhere


@pytest.mark.parametrize("command", [
    ("check", "{f}"), ("solve", "{f}"), ("convert", "{f}", "-o", "{d}/out.pomdp"),
    ("model", "show", "{f}"), ("evaluate", "{f}"), ("explain", "blocked-corridor", "--model",
                                                    "{f}"),
    ("run", "nominal", "--model", "{f}", "--out", "{d}")])
def test_a_binary_model_through_every_command(tmp_path, capsys, command):
    f = write(tmp_path, "m.pomdp", b"discount: 0.9\n\xff")
    argv = [a.format(f=f, d=tmp_path) for a in command]
    assert f"{f}:2:1: found the byte 0xff (byte offset 14), expected text in UTF-8" in cli(
        capsys, *argv)


def test_a_binary_factored_file_read_directly(tmp_path):
    with pytest.raises(ParseError, match=r"f.pomdp:1:1: found the byte 0xff"):
        read_factored(write(tmp_path, "f.pomdp", b"\xff"))


def test_binary_script_scenario_floor_config_and_trace(tmp_path, capsys, bag):
    bad = b"\xfe"
    assert "s.toml:1:1: found the byte 0xfe" in cli(capsys, "explain",
                                                    write(tmp_path, "s.toml", bad))
    assert "sc.toml:1:1: found the byte 0xfe" in cli(capsys, "run",
                                                     write(tmp_path, "sc.toml", bad))
    scenario = (SCENARIOS / "nominal.toml").read_text().replace('floor = "office"', "")
    write(tmp_path, "office.map", bad)
    assert "office.map:1:1: found the byte 0xfe" in cli(
        capsys, "run", write(tmp_path, "n.toml", scenario), "--out", str(tmp_path))
    assert "c.toml:1:1: found the byte 0xfe" in cli(
        capsys, "replay", bag, "--config", write(tmp_path, "c.toml", bad), "--out",
        str(tmp_path))
    with pytest.raises(ParseError, match=r"t.jsonl:1:1: found the byte 0xfe"):
        read_trace(write(tmp_path, "t.jsonl", bad))


# --------------------------------------------------------------- third-party parsers


def test_a_lying_bag_and_bad_policies(tmp_path, capsys):
    from vigia.ros.mcap import MAGIC

    footer = b"\x02" + (20).to_bytes(8, "little") + bytes(20) + MAGIC
    mcap = MAGIC + b"\x01" + (4_400_000_000_000_000_000).to_bytes(8, "little") + bytes(4)
    assert "b.mcap: the record at byte 8 (opcode 0x01) claims" in cli(
        capsys, "replay", write(tmp_path, "b.mcap", mcap + footer))
    alpha = write(tmp_path, "p.alpha", f"{2**64}\n1.0 2.0\n")
    assert f"{alpha}:1:1: found '18446744073709551616', expected an action index of at most" \
        in cli(capsys, "evaluate", "--policy", alpha)
    assert "p.alpha:2:1: found '1e309', expected a value of magnitude at most 1e+306" in cli(
        capsys, "evaluate", "--policy", write(tmp_path, "p.alpha", "0\n1e309 2.0\n"))
    head = '<AlphaVector vectorLength="{n}" numObsValue="1" numVectors="1">'
    for xml, message in [
        (head.format(n=2) + '<Vector action="10000000000000000000" obsValue="0">1 2</Vector>'
         "</AlphaVector>", r"p.policy:1:\d+: found action=10000000000000000000"),
        ('<?xml version="1.0" encoding="x-unknown"?><a/>', r"p.policy: cannot read the XML "
                                                            r"file: LookupError: unknown enc"),
        (head.format(n=100_000_000_000) + "</AlphaVector>",
         r"p.policy:1:1: found vectorLength=100000000000, expected <AlphaVector> with "
         r"vectorLength at most 2147483647"),
        (head.replace('numVectors="1"', 'numVectors="100000"').format(n=2_000_000_000)
         + "</AlphaVector>", r"p.policy: 100000 vectors of 2000000000 values would take about "
                             r".* GiB .*refused before anything is made"),
    ]:
        with pytest.raises(VigiaError, match=message):
            read_sarsop_policy(write(tmp_path, "p.policy", xml))


def test_traces_missing_deep_schemaless_and_nan(tmp_path):
    with pytest.raises(VigiaError, match=r"none.jsonl: cannot read the trace: No such file"):
        read_trace(tmp_path / "none.jsonl")
    run = '{"kind": "run", "t_start": 0}\n'
    for line, message in [
        ("[" * 100_000, r"t.jsonl:2:1: found nesting too deep for the parser"),
        ('{"index": 1}', r"t.jsonl:2:1: found a record of kind None, expected an object with "
                         r"\"kind\" one of run, step, end"),
        # found by the bounded fuzz run: a kind that is an object was looked up in the schema
        ('{"kind": {"tick": 0.1}}', r"t.jsonl:2:1: found a record of kind 'dict', expected an "
                                    r"object with \"kind\" one of run, step, end"),
        ('{"kind": ["step"]}', r"t.jsonl:2:1: found a record of kind 'list'"),
        ('{"kind": "end", "reason": "x", "t_end": NaN}', r"t.jsonl:2:1: found NaN"),
        ('{"kind": "end", "reason": "x", "t_end": "5"}', r"t.jsonl:2:1: found t_end: '5', "
                                                         r"expected an end record with 't_end' "
                                                         r"a float or int"),
        ('{"kind": "step", "action": "FP"}', r"t.jsonl:2:1: found no 'observation', expected "
                                             r"a step record with 'observation' a str"),
    ]:
        with pytest.raises(ParseError, match=message):
            read_trace(write(tmp_path, "t.jsonl", run + line + "\n"))


# --------------------------------------------------------------- the budget holds


def fast_and_small(call, seconds: float = 1.0, peak: int = 50 << 20) -> Exception:
    tracemalloc.start()
    start = time.perf_counter()
    try:
        call()
    except VigiaError as error:
        caught = error
    else:
        raise AssertionError("no error")
    finally:
        took, top = time.perf_counter() - start, tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert took < seconds and top < peak, (took, top)
    return caught


def test_declared_sizes_are_refused_fast_and_small(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("VIGIA_MEMORY_BUDGET", raising=False)
    monkeypatch.delenv("VIGIA_TIME_BUDGET", raising=False)
    states = "discount: 0.9\nvalues: reward\nstates: 20000000\nactions: 1\nobservations: 1\n"
    assert len(states) == 73
    error = fast_and_small(lambda: parse_pomdp(states, "big.pomdp"))
    assert isinstance(error, MemoryBudgetError)
    assert "big.pomdp: 20000000 states would take about" in str(error)
    assert "20,000,000 state names at 180 bytes and 1.2 us each" in str(error)
    actions = "discount: 0.9\nstates: 2\nactions: 10000000\nobservations: 1\n"
    assert "10,000,000 actions at 1024 bytes and 1.5e+03 us each" in str(
        fast_and_small(lambda: parse_pomdp(actions, "a.pomdp")))
    uniform = "discount: 0.9\nstates: 20000\nactions: 1\nobservations: 1\nT: 0 uniform\n"
    assert "expanding the T entries to 400,000,000 numbers" in str(fast_and_small(
        lambda: parse_pomdp(uniform, "u.pomdp", memory_budget=1 << 30), seconds=5.0))
    script = (resources.files("vigia") / "data" / "scripts" / "blocked-corridor.toml"
              ).read_text().replace("steps = 8", "steps = 20000000")
    assert "s.toml: 20000000 steps of 128 states would take about" in cli(
        capsys, "explain", write(tmp_path, "s.toml", script))
    start = time.perf_counter()
    assert "big.pomdp: 20000000 states would take" in cli(
        capsys, "check", write(tmp_path, "big.pomdp", states))
    assert time.perf_counter() - start < 1.0


# --------------------------------------------------------------- finite numbers only


@pytest.mark.parametrize(("reward", "col"), [("1e309", 20), ("1.797e308", 20), ("-1e309", 20)])
def test_rewards_that_overflow_are_refused_where_they_are(tmp_path, capsys, reward, col):
    f = write(tmp_path, "r.pomdp", HEAD + BODY + f"R: * : * : * : * {reward}\n")
    assert f"{f}:8:{col}: found '{reward.lstrip('-')}', expected a number of magnitude at most" \
        in cli(capsys, "solve", f) or f"{f}:8:" in cli(capsys, "check", f)


def test_an_expected_reward_that_overflows_is_inconsistent():
    # Rewards near the float limit (files refuse them past 1e306): a later rule's difference to
    # an earlier one overflows the expected reward, and the model is then no consistent model.
    T, O = (np.full((2, 2), 0.5),), (np.ones((2, 1)),)
    rules = [(-1, -1, -1, -1, -1.797e308), (-1, -1, 0, -1, 1.797e308)]
    model = POMDP(("a", "b"), ("x",), ("z",), 0.9, np.full(2, 0.5), T, O,
                  RewardRules.from_rows(rules), "m")
    assert consistency_problems(model) == [
        "the expected reward of 'x' in 'a' is inf (the rewards overflow: scale them down)"]
    fine = [(a, s, s2, z, v / 200) for a, s, s2, z, v in rules]  # below the files' bound
    assert consistency_problems(POMDP(("a", "b"), ("x",), ("z",), 0.9, np.full(2, 0.5), T, O,
                                      RewardRules.from_rows(fine), "m")) == []


@pytest.mark.parametrize(("edit", "message"), [
    (("time_limit = 150", "time_limit = inf"), r"time_limit = inf: expected a finite number"),
    (("time_limit = 150", "time_limit = " + "9" * 400), r"time_limit = an integer of 400 digits"),
    (("goals = ", "faults = [{ kind = \"motor\", at = inf }]\ngoals = "),
     r"faults\[0\].at = inf: expected a finite number"),
    (("goals = ", "obstacles = [{ box = [-inf, 0, 1, 1] }]\ngoals = "),
     r"obstacles\[0\].box\[0\] = -inf: expected a finite number"),
])
def test_scenario_numbers_are_finite(tmp_path, capsys, edit, message):
    text = (SCENARIOS / "nominal.toml").read_text()
    assert edit[0] in text
    shutil.copy(SCENARIOS / "office.map", tmp_path / "office.map")
    f = write(tmp_path, "n.toml", text.replace(edit[0], edit[1], 1))
    err = cli(capsys, "run", f, "--out", str(tmp_path))
    assert __import__("re").search(rf"{f}:\d+:\d+: ", err), err
    assert __import__("re").search(message, err), err


# --------------------------------------------------------------- what a caller passes in


def test_beliefs_and_actions_are_checked_at_the_public_api():
    model = robot_model()
    updater = BeliefUpdater(model)
    belief = model.start.copy()
    negative = belief.copy()
    negative[:2] = (-0.5, 1.5)
    with pytest.raises(VigiaError, match="the belief has a negative entry"):
        updater.update(negative, 0, 0)
    with pytest.raises(VigiaError, match=r"an action index must be an integer, not 1.7|"
                                         r"action must be integer indices, got \[1.7\]"):
        updater.update(belief, 1.7, 0)  # type: ignore[arg-type]
    predicting = BeliefUpdater(model, on_impossible="predict")
    with pytest.raises(VigiaError, match="the belief sums to 0"):
        predicting.update(np.zeros(model.num_states), 0, 0)
    with pytest.raises(VigiaError, match=r"belief 1 of the batch sums to 2"):
        updater.update_batch(np.vstack([belief, 2 * belief]), [0, 0], [0, 0])
    with pytest.raises(VigiaError, match=r"actions must be integer indices, got \[0.5"):
        updater.update_batch(np.vstack([belief, belief]), [0.5, 0], [0, 0])


def test_a_floor_name_too_long_for_the_file_system_is_no_floor(tmp_path, capsys):
    # found by the fuzz run (seed 17): Path.is_file raised OSError (ENAMETOOLONG)
    text = (SCENARIOS / "nominal.toml").read_text().replace('floor = "office"',
                                                            'floor = "o' + "{" * 300 + '"')
    err = cli(capsys, "run", write(tmp_path, "n.toml", text), "--out", str(tmp_path))
    assert "floor 'o{{{" in err and "there is no" in err, err
