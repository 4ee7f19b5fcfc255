"""Shared fixtures: the repository's own data files (never /work/shared)."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def root():
    """The repository root."""
    return ROOT


@pytest.fixture
def maps_dir():
    """The Speed4E maps and part files."""
    return ROOT / "maps" / "speed4e"
