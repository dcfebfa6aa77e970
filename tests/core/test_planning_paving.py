"""Pavings: Fig. 4.21, soundness of inner boxes, the face graph, wrap-around, cache."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from b2p2_core.planning.graph import BoxGraph
from b2p2_core.planning.model import VgstvConfig, hull_perimeter
from b2p2_core.planning.paving import Paving, cache_path, cached_pave, code_key, pave, pave_envelope, touching

HALF_PI = math.pi / 2


def fig421(q2_low: float, B: float = 9.75) -> VgstvConfig:
    return VgstvConfig(1, B, (-HALF_PI, q2_low), (HALF_PI, 20.0), 49.0, 50.0)


def test_fig_4_21a_two_components() -> None:
    g = BoxGraph(pave(fig421(16.0), 1 / 256, progress=False))
    assert g.n_components == 2
    for c in range(2):
        q1 = g.centre[g.component == c, 0]
        assert np.all(q1 > 0) or np.all(q1 < 0)  # one per envelope side (H123: q1 > 0, H132: q1 < 0)
    assert abs(g.component_sizes[0] - g.component_sizes[1]) <= 0  # mirror symmetric


def test_fig_4_21b_one_component_through_the_flat_posture() -> None:
    p = pave(fig421(15.0), 1 / 256, progress=False)
    g = BoxGraph(p)
    assert g.n_components == 1
    flat = g.locate(np.array([0.0, 15.1]))  # L = 2 (B + q2) = 49.7
    assert flat.size >= 1
    names = np.array(p.envelope_names)
    assert set(names[p.possible[flat[0]]]) == {"H123", "H132"}


def test_b20_is_empty() -> None:
    assert pave(fig421(16.0, B=20.0), 1 / 64, progress=False).size == 0


@pytest.mark.parametrize("cfg", [fig421(15.0), VgstvConfig(1, 9.75, (-math.pi, 5.0), (math.pi, 30.0), 49.0, 50.0)])
def test_inner_boxes_are_feasible_everywhere(cfg: VgstvConfig) -> None:
    p = pave(cfg, 1 / 128, progress=False)
    rng = np.random.default_rng(0)
    idx = rng.integers(0, p.size, 300)
    for i in idx:
        for corner in range(4):
            t = np.array([(corner >> k) & 1 for k in range(cfg.dim)], dtype=float)
            q = p.lo[i] + t * (p.hi[i] - p.lo[i]) if corner < 3 else rng.uniform(p.lo[i], p.hi[i])
            assert cfg.track_min - 1e-9 <= hull_perimeter(cfg, q) <= cfg.track_max + 1e-9


def test_points_outside_the_band_are_never_in_inner_boxes() -> None:
    cfg = fig421(15.0)
    g = BoxGraph(pave(cfg, 1 / 128, progress=False))
    rng = np.random.default_rng(1)
    for _ in range(400):
        q = rng.uniform(cfg.lo, cfg.hi)
        L = hull_perimeter(cfg, q)
        if not cfg.track_min <= L <= cfg.track_max:
            assert g.locate(q).size == 0


@pytest.mark.parametrize("cfg", [fig421(15.0), VgstvConfig(1, 9.75, (-math.pi, 5.0), (math.pi, 30.0), 49.0, 50.0),
                                 VgstvConfig(2, 10.0, (-math.pi, 5, -math.pi, 5), (math.pi, 20, math.pi, 20), 55, 62)])
def test_face_graph_equals_brute_force(cfg: VgstvConfig) -> None:
    p = pave(cfg, 1 / 64 if cfg.dim == 2 else 1 / 16, progress=False)
    if cfg.dim == 4:
        p = pave(cfg, 1 / 16, progress=False)
    n = p.size
    assert n > 0
    i, j = np.triu_indices(n, 1)
    ok = touching(p.lo[i], p.hi[i], p.lo[j], p.hi[j], cfg.lo, cfg.hi, cfg.periodic)
    assert set(zip(i[ok].tolist(), j[ok].tolist())) == set(map(tuple, p.edges.tolist()))


def test_wrap_around_edges_exist() -> None:
    cfg = VgstvConfig(1, 9.75, (-math.pi, 5.0), (math.pi, 30.0), 49.0, 50.0)
    assert cfg.periodic.tolist() == [True, False]
    p = pave(cfg, 1 / 128, progress=False)
    a, b = p.edges[:, 0], p.edges[:, 1]
    wrap = ((p.hi[a, 0] == math.pi) & (p.lo[b, 0] == -math.pi)) | ((p.hi[b, 0] == math.pi) & (p.lo[a, 0] == -math.pi))
    assert wrap.sum() > 0
    # the folded posture q1 = ±π (L = 2 q2 = 49.5) is one connected region across the wrap
    g = BoxGraph(p)
    left, right = g.locate(np.array([-math.pi, 24.75])), g.locate(np.array([math.pi, 24.75]))
    assert left.size and right.size and g.component[left[0]] == g.component[right[0]]


def test_per_envelope_csp_is_inside_its_envelope() -> None:
    cfg = fig421(15.0)
    lo, hi, boundary, evaluated = pave_envelope(cfg, "H123", 1 / 128)
    assert lo.shape[0] > 50 and evaluated > lo.shape[0]
    assert np.all(lo[:, 0] >= 0.0)  # H123 needs (V12 ^ V23)_z = B q2 sin q1 >= 0
    union = pave(cfg, 1 / 128, progress=False)
    assert lo.shape[0] < union.size  # the union also proves boxes across q1 = 0


def test_cache_roundtrip(tmp_path) -> None:
    cfg = fig421(16.0)
    p1 = cached_pave(cfg, 1 / 64, directory=tmp_path, progress=False)
    assert p1.stats["cached"] is False and list(tmp_path.glob("*.npz.zst"))
    p2 = cached_pave(cfg, 1 / 64, directory=tmp_path, progress=False)
    assert p2.stats["cached"] is True
    assert np.array_equal(p1.lo, p2.lo) and np.array_equal(p1.edges, p2.edges)
    p3 = cached_pave(cfg, 1 / 32, directory=tmp_path, progress=False)  # other precision, other file
    assert p3.stats["cached"] is False and len(list(tmp_path.glob("*.npz.zst"))) == 2


def test_progress_bar_is_shown(capsys) -> None:
    quiet = pave(fig421(16.0), 1 / 64, progress=False)
    assert capsys.readouterr().err == ""
    p = pave(fig421(16.0), 1 / 64, progress=True)
    err = capsys.readouterr().err
    assert "paving" in err and "eps=0.015625" in err and "box" in err, err  # the tqdm bar (stderr)
    assert p.size == quiet.size > 0


def test_cache_key_is_exact_and_the_stored_epsilon_is_checked(tmp_path) -> None:
    """Two precisions equal to 6 digits get two files; a file renamed under another epsilon is refused."""
    cfg = fig421(16.0)
    e1, e2 = 1 / 64, 1 / 64 + 1e-9  # same under :.6g
    assert f"{e1:.6g}" == f"{e2:.6g}"
    assert cache_path(cfg, e1, "face", False, tmp_path) != cache_path(cfg, e2, "face", False, tmp_path)
    p1 = cached_pave(cfg, e1, directory=tmp_path, progress=False)
    assert p1.stats["cached"] is False
    # a stale file under e2's name (e.g. written by an older key format) is not taken for e2
    cache_path(cfg, e2, "face", False, tmp_path).write_bytes(cache_path(cfg, e1, "face", False, tmp_path).read_bytes())
    with pytest.raises(ValueError, match="epsilon"):
        Paving.load(cache_path(cfg, e2, "face", False, tmp_path), cfg, e2)
    p2 = cached_pave(cfg, e2, directory=tmp_path, progress=False)
    assert p2.stats["cached"] is False and p2.epsilon == e2  # recomputed, then cached under its own key
    assert cached_pave(cfg, e2, directory=tmp_path, progress=False).stats["cached"] is True
    assert cached_pave(cfg, e1, directory=tmp_path, progress=False).stats["cached"] is True


def test_parallel_paving_is_identical() -> None:
    cfg = VgstvConfig(1, 9.75, (-math.pi, 5.0), (math.pi, 30.0), 49.0, 50.0)
    p1 = pave(cfg, 1 / 128, progress=False)
    p2 = pave(cfg, 1 / 128, progress=False, workers=2)
    o1, o2 = np.lexsort(p1.lo.T), np.lexsort(p2.lo.T)
    assert np.array_equal(p1.lo[o1], p2.lo[o2]) and np.array_equal(p1.possible[o1], p2.possible[o2])
    assert p1.edges.shape == p2.edges.shape


@pytest.mark.parametrize("cfg,eps", [(fig421(15.0), 1 / 256),
                                     (VgstvConfig(2, 15.0, (-math.pi, 5, -math.pi, 5), (math.pi, 20, math.pi, 20),
                                                  59, 62), 1 / 32)])
def test_mirrored_paving_equals_the_direct_one(cfg: VgstvConfig, eps: float) -> None:
    """Paving half (q1 >= 0) and mirroring it gives the same boxes and envelope sets."""
    p0 = pave(cfg, eps, progress=False, mirror=False)
    p1 = pave(cfg, eps, progress=False)
    assert p1.stats["mirror"] and not p0.stats["mirror"]
    o0, o1 = np.lexsort(p0.lo.T), np.lexsort(p1.lo.T)
    assert np.array_equal(p0.lo[o0], p1.lo[o1]) and np.array_equal(p0.hi[o0], p1.hi[o1])
    assert np.array_equal(p0.possible[o0], p1.possible[o1])
    assert p0.edges.shape == p1.edges.shape
    assert p1.stats["evaluated"] < 0.6 * p0.stats["evaluated"]


def test_a_paving_cached_by_other_code_is_neither_read_nor_kept(tmp_path) -> None:
    cfg = VgstvConfig(1, 9.75, (-math.pi / 2, 15.0), (math.pi / 2, 20.0), 49.0, 50.0)
    path = cache_path(cfg, 1 / 16, "face", False, tmp_path)
    key = code_key()
    assert key in path.name and len(key) == 12
    other = path.with_name(path.name.replace(key, "0" * len(key)))
    other.write_bytes(b"left by another version of the code")
    unkeyed = path.with_name(path.name.replace(f"-{key}", ""))
    unkeyed.write_bytes(b"named before the code key")
    method = cache_path(cfg, 1 / 16, "face", False, tmp_path, method="contractors")
    method.write_bytes(b"another method")
    unrelated = cache_path(cfg, 1 / 32, "face", False, tmp_path)
    unrelated.write_bytes(b"another precision")
    assert cached_pave(cfg, 1 / 16, directory=tmp_path, progress=False).stats["cached"] is False
    assert path.is_file() and not other.exists() and not unkeyed.exists()
    assert unrelated.exists() and method.exists()
    assert cached_pave(cfg, 1 / 16, directory=tmp_path, progress=False).stats["cached"] is True


def test_a_paving_runs_on_one_blas_thread_whatever_the_caller_loaded() -> None:
    """A caller that loaded numpy with a BLAS pool of one thread per core (no OPENBLAS_NUM_THREADS)
    still gets a paving on one BLAS thread, and its pool back afterwards."""
    probe = """
import numpy, threadpoolctl
from b2p2_core.planning import paving
seen = []
sivia = paving._sivia
def recording(*args, **kw):
    seen.append(max(p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"))
    return sivia(*args, **kw)
paving._sivia = recording
before = max(p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas")
cfg = paving.VgstvConfig(1, 9.75, (-1.5707963267948966, 15.0), (1.5707963267948966, 20.0), 49.0, 50.0)
paving.pave(cfg, 1 / 16, progress=False)
after = max(p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas")
print(min(seen), max(seen), before, after)
"""
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one CPU: the BLAS pool has one thread anyway")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "GOTO_NUM_THREADS", "MKL_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120,
                         check=True)
    inside_min, inside_max, before, after = map(int, out.stdout.split())
    assert before > 1 and inside_min == inside_max == 1, out.stdout + out.stderr
    assert after == before
