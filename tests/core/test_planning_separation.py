"""DIFFERENT_COMPONENTS says which: proven disconnected (no chain of feasible or undetermined
boxes joins the two), or not found at this resolution (undetermined boxes join them)."""

from __future__ import annotations

import dataclasses

import numpy as np

from b2p2_core.planning.checker import ExactChecker
from b2p2_core.planning.configs import load_robot_configs
from b2p2_core.planning.paving import Paving, pave
from b2p2_core.planning.planner import PlanError, Planner


def test_the_two_components_of_fig_4_21a_are_proven_disconnected():
    cfg, eps = load_robot_configs()["thesis_1stage"]
    pl = Planner(pave(cfg, eps, progress=False))
    assert pl.graph.n_components == 2
    closure = pl.closure_components()
    assert closure is not None and len(set(closure.tolist())) == 2
    res = pl.plan(np.array([0.9, 16.2]), np.array([-0.9, 16.2]))
    assert res.code == PlanError.DIFFERENT_COMPONENTS and "proven disconnected" in res.message


def _face_graph_only(paving: Paving) -> Paving:
    return dataclasses.replace(paving, bridges=np.zeros((0, 2), dtype=np.int64),
                               bridge_possible=np.zeros((0, paving.possible.shape[1]), dtype=bool))


def test_components_split_only_by_the_resolution_are_not_called_disconnected():
    cfg, _ = load_robot_configs()["thesis_2stage"]
    pl = Planner(_face_graph_only(pave(cfg, 1 / 32, progress=False)))  # 66 inner boxes, each its own component
    assert pl.graph.n_components > 2
    closure = pl.closure_components()
    assert closure is not None and len(set(closure.tolist())) == 1  # undetermined boxes join them all
    a, b = (0.5 * (pl.paving.lo[k] + pl.paving.hi[k]) for k in (0, pl.paving.size - 1))
    res = pl.plan(a, b)
    assert res.code == PlanError.DIFFERENT_COMPONENTS and "no path found at this resolution" in res.message
    assert "proven" not in res.message


def test_bridges_join_what_the_resolution_split_and_the_path_is_verified_exactly():
    cfg, _ = load_robot_configs()["thesis_2stage"]
    paving = pave(cfg, 1 / 32, progress=False)
    assert Planner(_face_graph_only(paving)).graph.n_components > 2
    pl = Planner(paving)
    assert paving.bridges.shape[0] > 0 and pl.graph.n_components == 1
    a, b = (0.5 * (paving.lo[k] + paving.hi[k]) for k in (0, paving.size - 1))
    res = pl.plan(a, b)
    assert res.ok, res.message
    assert ExactChecker(cfg).check_path(res.points, res.segment_masks, res.envelopes).ok


def test_bridges_never_join_the_two_components_of_fig_4_21a():
    cfg, eps = load_robot_configs()["thesis_1stage"]
    paving = pave(cfg, eps, progress=False)
    assert paving.stats["bridges_tried"] > 0 and paving.bridges.shape[0] == 0
