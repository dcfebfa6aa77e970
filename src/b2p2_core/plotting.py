"""matplotlib for the figures our tools write: files only (the Agg backend, no display needed),
imported on first use, so that importing a module that can plot (a node, a command's --help)
does not pay matplotlib's import (about 0.3 s)."""

from __future__ import annotations

from typing import Any


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
