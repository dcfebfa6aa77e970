"""The committed sample bags (bags/samples/) stay readable and analysable."""

from __future__ import annotations

from pathlib import Path

import pytest

from b2p2_core.bag.analysis import analyze
from b2p2_core.bag.info import bag_info

SAMPLES = Path(__file__).resolve().parents[2] / "bags" / "samples"
NAMES = sorted(p.name for p in SAMPLES.iterdir() if p.is_dir()) if SAMPLES.is_dir() else []


@pytest.mark.skipif(not NAMES, reason="no sample bags")
@pytest.mark.parametrize("name", NAMES)
def test_sample_bag_reads_and_analyses(name: str):
    bag = SAMPLES / name
    assert sum(f.stat().st_size for f in bag.iterdir()) < 2_000_000
    info = bag_info(bag)
    assert info["torn_files"] == [] and info["message_count"] > 1000
    lost = info["custom_data"].get("b2p2.recorder.lost_messages")
    assert lost is not None
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as r:
        n = sum(1 for _ in r.messages())
    assert n == info["message_count"]
    rep = analyze(bag)
    want = {"curb_teleop": 1, "stair_autonomous": 3, "last_step_tensioned": 2, "last_step_relaxed": 2}.get(name)
    if want is not None:
        assert rep["steps_climbed"]["value"] == want and not rep["tipped_over"]
    assert rep["mass_transfers"] and rep["tension"]["total_violations"] == 0
