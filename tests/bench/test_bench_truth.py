"""The bench's ground truth names the components its scenarios make active."""

from __future__ import annotations

import itertools
import math

import numpy as np

from vigia.bench.scenario import load_scenario
from vigia.bench.truth import GroundTruth, _densified
from vigia.bench.world import BenchWorld


def world_at(name: str, t: float) -> tuple[BenchWorld, GroundTruth]:
    world = BenchWorld(load_scenario(name), np.random.default_rng(0))
    truth = GroundTruth(world)
    world.start("FP")
    world.advance_to(t)
    return world, truth


def test_a_motor_fault_is_hp_from_its_time_on():
    world, truth = world_at("degraded-motor", 14.0)
    assert "HP" not in truth.components()
    world.advance_to(15.5)
    assert "HP" in truth.components()


def test_boxes_on_the_plan_are_nnp_with_an_alternative_and_nna_without():
    _, truth = world_at("blocked-corridor", 0.5)
    assert truth.components() == {"NNP"}
    _, truth = world_at("blocked-no-alternative", 0.5)
    assert truth.components() == {"NNP", "NNA"}
    _, truth = world_at("nominal", 0.5)
    assert truth.components() == set()


def test_a_turned_estimate_is_lst():
    world, truth = world_at("lost", 14.0)
    assert "LST" not in truth.components()
    world.advance_to(15.5)
    assert "LST" in truth.components()


def test_the_densified_path_is_each_segment_cut_into_equal_steps() -> None:
    """Each segment ``a -> b`` becomes ``ceil(|ab| / 5 cm)`` (at least one) points
    ``a + (b - a) k / n``, as a loop over the segments makes them, to the bit."""
    rng = np.random.default_rng(3)
    for length in (1, 2, 40):
        path = np.cumsum(rng.normal(0.0, 0.2, (length, 2)), axis=0)
        path[length // 2:length // 2 + 2] = path[length // 2]  # a zero-length segment
        want = [a + (b - a) * (np.arange(1, n + 1) / n)[:, None]
                for a, b in itertools.pairwise(path)
                for n in [max(1, math.ceil(np.hypot(*(b - a)) / 0.05))]]
        got = _densified(path, 0.05)
        assert np.array_equal(got, np.concatenate(want) if want else np.empty((0, 2)))
