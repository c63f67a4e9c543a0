"""Shared paths and helpers of the package's tests."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper-circle.toml"


def cli_binary():
    """The release CLI (`cargo build --release -p skidlab`), or skip (fail under CI)."""
    b = pathlib.Path(os.environ.get("SKIDLAB_BIN", ROOT / "target" / "release" / "skidlab"))
    if not b.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{b} is missing: build it with `cargo build --release -p skidlab`")
        pytest.skip(f"{b} is not built")
    return b
