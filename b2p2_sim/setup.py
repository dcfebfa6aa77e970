"""ament_python package b2p2_sim (built by colcon; see README.md)."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "b2p2_sim"


def node_entry_points() -> list[str]:
    """Every <package>/nodes/<name>.py with a main() is the executable <name> (ros2 run PACKAGE <name>)."""
    return [f"{Path(f).stem} = {PACKAGE}.nodes.{Path(f).stem}:main"
            for f in sorted(glob(f"{PACKAGE}/nodes/*.py")) if not Path(f).stem.startswith("_")]


def data(folder: str, pattern: str) -> list[tuple[str, list[str]]]:
    """Install <folder>/<pattern> into share/<package>/<folder>, if any such file exists."""
    files = sorted(glob(f"{folder}/{pattern}"))
    return [(f"share/{PACKAGE}/{folder}", files)] if files else []


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed", "data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *data("config", "*.yaml"),
        *data("config/worlds", "*.yaml"),
        *data("doc", "*.md"),
        *data("launch", "*.launch.py"),
        *data("urdf", "*.urdf"),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="B2P2 developers",
    maintainer_email="dev@b2p2.invalid",
    description=open("package.xml", encoding="utf-8").read().split("<description>")[1].split("</description>")[0],
    license="Apache-2.0",
    entry_points={
        "console_scripts": node_entry_points(),
    },
)
