"""plan_cli: the pictures of the thesis examples and a planned path (in-process, no ROS graph)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("matplotlib")
plan_cli = pytest.importorskip("b2p2_planning.nodes.plan_cli")


def test_figures_and_plan(tmp_path: Path, capsys) -> None:
    out = tmp_path / "figs"
    assert plan_cli.main(["--cache-dir", str(tmp_path / "cache"), "figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    names = ["fig_4_21_one_stage.png", "two_stage_projections.png", "fig_4_23_H123_to_H1234.png",
             "fig_4_24_H1234_to_H1243.png", "b2p2_theta_l.png"]
    for n in names:
        f = out / n
        assert f.is_file() and f.stat().st_size > 10_000 and f.read_bytes()[:4] == b"\x89PNG", n
    assert "H1234 -> H124 -> H1243" in text  # Fig. 4.24 passes through H124
    # ... and has a frame labelled with each envelope of that sequence
    line = next(ln for ln in text.splitlines() if "fig_4_24_H1234_to_H1243.png" in ln)
    frames = line.split("frames: ")[1].rstrip(")").split(", ")
    assert {"H1234", "H124", "H1243"} <= set(frames) and frames.index("H124") < frames.index("H1243")
    rc = plan_cli.main(["--cache-dir", str(tmp_path / "cache"), "plan", "--robot", "b2p2", "--start", "-1.2,0.16",
                        "--goal", "1.2,0.16", "--smooth", "--png", str(tmp_path / "p.png")])
    text = capsys.readouterr().out
    assert rc == 0 and text.startswith("OK") and "H132" in text and "H123" in text
    assert (tmp_path / "p.png").is_file()
    rc = plan_cli.main(["--cache-dir", str(tmp_path / "cache"), "plan", "--robot", "thesis_1stage",
                        "--start=0.9,16.2", "--goal=-0.9,16.2"])
    assert rc == 1 and "DIFFERENT_COMPONENTS" in capsys.readouterr().out


def test_a_paving_over_its_budget_and_bad_postures_end_with_a_message_not_a_traceback(tmp_path: Path) -> None:
    def run(*argv: str) -> subprocess.CompletedProcess:
        code = "import sys; from b2p2_planning.nodes import plan_cli; sys.exit(plan_cli.main(sys.argv[1:]))"
        return subprocess.run([sys.executable, "-c", code, "--cache-dir", str(tmp_path), *argv],
                              capture_output=True, text=True, timeout=120)

    over = run("--max-boxes", "5000", "pave", "--robot", "thesis_2stage", "--epsilon", "0.000001")
    assert over.returncode == 2, over.stderr
    assert "plan_cli: the paving would evaluate more than 5000 boxes" in over.stderr
    assert "Traceback" not in over.stderr
    bad = run("plan", "--robot", "b2p2", "--start=0,x", "--goal=0,0")
    assert bad.returncode == 1 and "plan_cli: --start / --goal" in bad.stderr and "Traceback" not in bad.stderr
    assert not list(tmp_path.glob("*b2p2*")), "the posture is refused before any paving"
    assert plan_cli.parse_args(["pave", "--robot", "b2p2"]).max_seconds == float("inf")
