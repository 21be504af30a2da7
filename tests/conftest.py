"""Shared fixtures. The labelled recordings live in ``data/`` at the repository root."""

from __future__ import annotations

import pytest
from support import run_cli


@pytest.fixture
def cli():
    return run_cli
