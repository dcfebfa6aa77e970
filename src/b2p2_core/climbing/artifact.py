"""The trained-weights artifact (YAML with provenance), read by the climber node and CLIs."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..package_files import find_package_file
from .network import N_WEIGHTS, NetworkSpec

FORMAT = "b2p2_climber_weights/1"


def _git_rev() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def save_weights(path: str | os.PathLike[str], weights: np.ndarray, spec: NetworkSpec, name: str, version: str,
                 provenance: Mapping[str, Any]) -> Path:
    w = [float(v) for v in np.asarray(weights, dtype=float).ravel()]
    if len(w) != N_WEIGHTS:
        raise ValueError(f"need {N_WEIGHTS} weights")
    doc = {
        "format": FORMAT,
        "name": name,
        "version": version,
        "network": {"inputs": ["ir_distance_m", "chassis_inclination_rad"], "hidden": 5,
                    "activation": "tanh(k_hidden x)",
                    "output": "clip(out_offset + k_out x, max(-out_limit, out_min), out_limit) = theta command (rad)",
                    **spec.to_mapping()},
        "weights": w,
        "provenance": {"created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                       "git": _git_rev(), "python": platform.python_version(), **dict(provenance)},
    }
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    doc_page = "stair_descent.md" if spec.out_offset else "stair_climbing.md"
    p.write_text(f"# Trained stair-climber network (b2p2_core.climbing); see b2p2_control/doc/{doc_page}\n"
                 + yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return p


def load_weights(path: str | os.PathLike[str]) -> tuple[np.ndarray, NetworkSpec, dict]:
    """(weights (15,), network spec, whole document). Raises ValueError on a bad file."""
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} file")
    w = np.asarray(doc["weights"], dtype=float)
    if w.shape != (N_WEIGHTS,) or not np.all(np.isfinite(w)):
        raise ValueError(f"{path}: need {N_WEIGHTS} finite weights")
    net = doc.get("network", {})
    fields = NetworkSpec.__dataclass_fields__
    kw = {k: float(v) for k, v in net.items() if k in fields}
    # artifacts written before out_min / beta_min existed: the thesis's network (symmetric
    # saturation at -out_limit, no floor on the beta input)
    kw.setdefault("out_min", -kw.get("out_limit", NetworkSpec.out_limit))
    kw.setdefault("beta_min", -np.inf)
    spec = NetworkSpec(**kw)
    return w, spec, doc


def default_descent_weights_path() -> Path:
    """b2p2_control/config/descent_weights.yaml (the descent network): installed share dir first, then the checkout."""
    found = find_package_file("b2p2_control", "config/descent_weights.yaml")
    return found or Path(__file__).resolve().parents[3] / "b2p2_control" / "config" / "descent_weights.yaml"


def default_weights_path() -> Path:
    """b2p2_control/config/climber_weights.yaml: installed share dir first, then the checkout."""
    found = find_package_file("b2p2_control", "config/climber_weights.yaml")
    return found or Path(__file__).resolve().parents[3] / "b2p2_control" / "config" / "climber_weights.yaml"
