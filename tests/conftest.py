"""Shared fixtures. The labelled recordings live in ``data/`` at the repository root."""

from __future__ import annotations

import pytest
from support import run_cli, space_information


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="module")
def default_space():
    """``default`` (its map: 14 m x 14 m), its analysis, an OMPL SpaceInformation on the map
    and the eager cost grid of its field: ``(scenario, analysis, si, grid)``."""
    from ompl_social.objectives.vmd_cost import CostGrid
    from ompl_social.scene.analysis import analyse_scene
    from ompl_social.scene.loader import load_scenario

    sc = load_scenario("default")
    an = analyse_scene(sc)
    space, si = space_information(sc.bounds)
    yield sc, an, si, CostGrid.build(an.field, sc.bounds)
    del si, space
