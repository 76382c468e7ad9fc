"""Only what pyproject.toml cannot say: the top-level ``nodes/`` folder installs as ``footfall.nodes``."""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["footfall", "footfall.*"]) + ["footfall.nodes"],
    package_dir={"footfall.nodes": "nodes"},
)
