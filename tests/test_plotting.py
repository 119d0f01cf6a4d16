"""Plot helpers that compute something: the marker layout's triangles."""

import numpy as np

from wcme import plotting


def test_marker_layout_triangles_cover_the_layout(rng):
    grid = np.stack(np.meshgrid(np.arange(4.0), np.arange(3.0)), -1).reshape(-1, 2)
    positions = np.column_stack([grid, rng.normal(scale=0.1, size=len(grid))])
    triangles = plotting.marker_layout_triangles(positions)
    assert triangles.shape[1] == 3
    assert set(np.unique(triangles)) == set(range(len(positions)))
    # 4 x 3 grid: 2 triangles per cell, 6 cells (an exact Delaunay of a square grid).
    assert len(triangles) == 12
    assert len(plotting.marker_layout_triangles(positions, max_edge=0.5)) == 0
