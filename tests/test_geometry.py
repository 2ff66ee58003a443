import dataclasses

import numpy as np
import pytest

from kite_mj.geometry import KiteGeometry


def test_default_kite_is_the_papers_two_rows_of_five():
    g = KiteGeometry()
    assert (g.n_rows, g.n_cols, g.n_particles, g.n_slices) == (2, 5, 10, 4)
    assert len(g.links()) == 27
    assert g.particle_masses().sum() == pytest.approx(g.total_mass)


@pytest.mark.parametrize("column", [0, 1])
@pytest.mark.parametrize("trim", [-0.05, 0.0, 0.1])
def test_shorter_lines_are_exactly_taut_at_zenith(trim, column):
    """One pair of lines is exactly taut, the other slack by about |rear_trim|; none stretched."""
    g = KiteGeometry(rear_trim=trim, front_line_column=column)
    pos = g.zenith_positions()
    anchors = g.anchors()
    slack = {}
    for name, (row_col, anchor) in g.lines().items():
        rest = g.rear_line_length if name.startswith("rear") else g.line_length
        slack[name] = rest - np.linalg.norm(pos[row_col] - anchors[anchor])
    s = sorted(slack.values())
    assert s[:2] == pytest.approx([0.0, 0.0], abs=1e-12)  # one pair taut; none stretched past its limit
    # the other slack by |trim| (the pairs' directions differ a little inboard)
    assert s[2:] == pytest.approx([abs(trim)] * 2, rel=0.01, abs=1e-12)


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
    ({"front_line_column": 2}, "front_line_column"), ({"front_line_column": -1}, "front_line_column"),
])
def test_bad_geometry_is_refused_by_name(change, word):
    with pytest.raises(ValueError, match=word):
        dataclasses.replace(KiteGeometry(), **change)


def test_variants_are_one_argument_away():
    g = KiteGeometry(n_rows=3, n_cols=7, row_masses=(1.0, 0.6, 0.4))
    assert len(g.zenith_positions().reshape(-1, 3)) == 21
    assert g.n_slices == 6


def test_inboard_front_lines_pull_on_the_leading_edge_45_deg_up_the_arc_with_all_lines_taut():
    """front_line_column 1: the front lines end on the leading edge one column in from each tip, and
    at trim 0 the rear lines are just as taut, the chord level (the zenith pose the kite starts from)."""
    g = KiteGeometry(front_line_column=1)
    lines = g.lines()
    assert lines["front_left"][0] == (0, g.n_cols - 2) and lines["front_right"][0] == (0, 1)
    assert lines["rear_left"][0] == (g.rear_row, g.n_cols - 1)
    pos, anchors = g.zenith_positions(), g.anchors()
    for name, (row_col, anchor) in lines.items():
        rest = g.rear_line_length if name.startswith("rear") else g.line_length
        assert np.linalg.norm(pos[row_col] - anchors[anchor]) == pytest.approx(rest, abs=1e-12)
    assert g.rear_line_length < g.line_length - 1.0  # the tips hang 1.41 m below the front attachments
    assert KiteGeometry(rear_trim=0.1).rear_line_length == 25.0 + 0.1  # the wingtip kite's, bit for bit
    with pytest.raises(ValueError, match="front_line_column"):
        KiteGeometry(front_line_column=0.5)
