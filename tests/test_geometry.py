import dataclasses

import numpy as np
import pytest

from kite_mj.geometry import KiteGeometry


def test_default_kite_is_the_papers_two_rows_of_five():
    g = KiteGeometry()
    assert (g.n_rows, g.n_cols, g.n_particles, g.n_slices) == (2, 5, 10, 4)
    assert len(g.links()) == 27
    assert g.particle_masses().sum() == pytest.approx(g.total_mass)


@pytest.mark.parametrize("trim", [-0.05, 0.0, 0.1])
def test_shorter_lines_are_exactly_taut_at_zenith(trim):
    g = KiteGeometry(rear_trim=trim)
    pos = g.zenith_positions()
    anchors = g.anchors()
    shorter = min(g.line_length, g.rear_line_length)
    for name, (row_col, anchor) in g.lines().items():
        length = np.linalg.norm(pos[row_col] - anchors[anchor])
        limit = g.rear_line_length if name.startswith("rear") else g.line_length
        assert length == pytest.approx(shorter, abs=1e-12)
        assert length <= limit + 1e-12  # no line starts stretched past its limit


def test_zenith_arc_is_a_semicircle_seen_from_the_front():
    g = KiteGeometry()
    pos = g.zenith_positions()
    centre_z = g.tether_height()
    r = np.hypot(pos[..., 1], pos[..., 2] - centre_z)
    np.testing.assert_allclose(r, g.arc_radius)
    assert pos[0, 0, 1] < 0 < pos[0, -1, 1]  # column 0 is the right (-y) wingtip
    assert np.all(pos[0, :, 0] < pos[-1, :, 0])  # leading edge upwind


@pytest.mark.parametrize("change, word", [
    ({"n_rows": 1}, "n_rows"), ({"row_masses": (1.0,)}, "row_masses"), ({"chord": -1.0}, "chord"),
    ({"anchor_half_spacing": 5.0}, "anchor_half_spacing"), ({"rear_row": 7}, "rear_row"),
])
def test_bad_geometry_is_refused_by_name(change, word):
    with pytest.raises(ValueError, match=word):
        dataclasses.replace(KiteGeometry(), **change)


def test_variants_are_one_argument_away():
    g = KiteGeometry(n_rows=3, n_cols=7, row_masses=(1.0, 0.6, 0.4))
    assert len(g.zenith_positions().reshape(-1, 3)) == 21
    assert g.n_slices == 6
