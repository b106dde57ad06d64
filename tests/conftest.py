"""Shared fixtures: the shared map folder, ngspice availability, seeded RNGs."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
MAPS = Path(os.environ.get("RESISTGRID_MAPS", ROOT.parent / "shared" / "maps"))

settings.register_profile(
    "ci", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("ci")


@pytest.fixture(scope="session")
def maps_dir() -> Path:
    """The shared real maps (``../shared/maps``, or $RESISTGRID_MAPS)."""
    if not MAPS.is_dir():
        pytest.skip(f"shared maps not found at {MAPS} (set RESISTGRID_MAPS)")
    return MAPS


@pytest.fixture(scope="session")
def ngspice() -> str:
    """Path of the ngspice executable; skips when it is not installed."""
    exe = shutil.which("ngspice")
    if exe is None:
        pytest.skip("ngspice is not installed (apt-get install -y ngspice)")
    return exe


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
