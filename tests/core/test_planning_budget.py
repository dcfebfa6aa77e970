"""The paving budget: envelopes, boxes evaluated in total, memory, time; and the pool's max_stages.

Each limit is checked to the box: an inline request of 6 stages would pave for minutes, 8 stages
would run out of memory, and a limit of boxes must bound the whole paving, not one generation."""

from __future__ import annotations

import dataclasses
import math
import time
from types import SimpleNamespace

import pytest

from b2p2_core.planning.budget import PavingBudget, PavingTooLarge, bytes_per_box
from b2p2_core.planning.envelopes import envelope_count
from b2p2_core.planning.model import VgstvConfig
from b2p2_core.planning.paving import pave

PI = math.pi


def many(n: int) -> VgstvConfig:
    return VgstvConfig(n, 12.5, tuple([-PI, 5.0] * n), tuple([PI, 20.0] * n), 30.0 * n, 31.0 * n)


def fig421() -> VgstvConfig:
    return VgstvConfig(1, 9.75, (-PI / 2, 15.0), (PI / 2, 20.0), 49.0, 50.0)


@pytest.mark.parametrize("stages", [6, 8, 20])
def test_too_many_envelopes_is_refused_before_compiling(stages: int) -> None:
    t0 = time.perf_counter()
    with pytest.raises(PavingTooLarge, match="envelopes"):
        pave(many(stages), 1 / 64, progress=False)
    assert time.perf_counter() - t0 < 1.0
    assert envelope_count(stages + 2) > PavingBudget().max_envelopes


@pytest.mark.parametrize("workers", [1, 2])
def test_max_boxes_bounds_the_total_evaluated_to_the_box(workers: int) -> None:
    cfg = fig421()
    ref = pave(cfg, 1 / 256, progress=False)
    total = ref.stats["evaluated"]
    assert ref.stats["generations"] > 5  # many generations: one frontier is far below the total
    if workers == 1:
        assert pave(cfg, 1 / 256, progress=False, max_boxes=total).size == ref.size
        with pytest.raises(PavingTooLarge, match=f"more than {total - 1} boxes"):
            pave(cfg, 1 / 256, progress=False, max_boxes=total - 1)
    else:  # the workers share the budget: the sum cannot exceed it
        with pytest.raises(PavingTooLarge):
            pave(cfg, 1 / 256, progress=False, max_boxes=total // 2, workers=2)


def test_max_bytes_lowers_the_box_limit() -> None:
    cfg = fig421()
    total = pave(cfg, 1 / 256, progress=False).stats["evaluated"]
    per_box = bytes_per_box(cfg.dim, 2)
    assert pave(cfg, 1 / 256, progress=False, max_bytes=total * per_box).stats["evaluated"] == total
    with pytest.raises(PavingTooLarge, match="max_bytes"):
        pave(cfg, 1 / 256, progress=False, max_bytes=total * per_box - 1)


@pytest.mark.parametrize("method", ["sivia", "contractors"])
def test_time_budget_stops_a_long_paving(method: str) -> None:
    """3 stages at 1/64 would take minutes: stopped after ~max_seconds with a clear error."""
    t0 = time.perf_counter()
    with pytest.raises(PavingTooLarge, match="max_seconds=0.5"):
        pave(many(3), 1 / 64, progress=False, max_seconds=0.5, method=method)
    assert time.perf_counter() - t0 < 5.0


def test_contractors_count_boxes_over_all_envelopes() -> None:
    cfg = fig421()
    ref = pave(cfg, 1 / 128, progress=False, method="contractors")
    total = ref.stats["evaluated"]
    assert pave(cfg, 1 / 128, progress=False, method="contractors", max_boxes=total).size == ref.size
    with pytest.raises(PavingTooLarge):
        pave(cfg, 1 / 128, progress=False, method="contractors", max_boxes=total - 1)


def robot_msg(n: int) -> SimpleNamespace:
    return SimpleNamespace(name="", stages=n, base_length=12.5, lower=[-PI, 5.0] * n, upper=[PI, 20.0] * n,
                           track_min=30.0 * n, track_max=31.0 * n)


def test_pool_refuses_too_many_stages_and_too_long_pavings(tmp_path) -> None:
    pytest.importorskip("b2p2_planning.service")
    from b2p2_planning.service import PlannerPool, RequestError, TooLarge

    pool = PlannerPool(cache_dir=str(tmp_path), max_stages=3, max_paving_seconds=0.3)
    for n in (4, 6, 8, 20, 255):
        with pytest.raises(TooLarge, match=f"too large: robot.stages = {n} exceeds max_stages = 3"):
            pool.resolve(robot_msg(n), 0.0)
    assert issubclass(TooLarge, RequestError)  # answered as MALFORMED_REQUEST
    cfg, eps = pool.resolve(robot_msg(3), 1 / 64)
    t0 = time.perf_counter()
    with pytest.raises(TooLarge, match="max_seconds"):
        pool.planner(cfg, eps)
    assert time.perf_counter() - t0 < 5.0
    assert not list(tmp_path.glob("*.npz.zst"))  # nothing half-done cached
    # and the pool goes on serving: a paving within its budget (back to the default one: 0.3 s
    # of wall time was for the refusal, a loaded machine can need more for this one)
    pool.budget = dataclasses.replace(pool.budget, max_seconds=60.0)
    pl, built = pool.planner(*pool.named["thesis_1stage"])
    assert built and pl.paving.size > 0
