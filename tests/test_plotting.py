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


def test_draw_mesh_rasterises_dense_meshes_only():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wcme import synthetic

    fig, ax = plt.subplots()
    for n_cols, n_rows in ((4, 3), (21, 31)):
        vertices = np.column_stack(
            [
                np.tile(np.arange(n_cols), n_rows),
                np.repeat(np.arange(n_rows), n_cols),
                0 * np.arange(n_rows * n_cols),
            ]
        )
        faces = synthetic.grid_faces(n_cols, n_rows)
        artist = plotting.draw_mesh(ax, vertices, faces, np.arange(len(vertices)), edgecolor="k")
        assert artist.get_rasterized() == (len(faces) > plotting.RASTERIZE_ABOVE)
        assert ax.lines[-1].get_rasterized() == artist.get_rasterized()
    assert not plotting.draw_mesh(ax, vertices, faces, vertices[:, 0], rasterized=False).get_rasterized()
    plt.close(fig)
