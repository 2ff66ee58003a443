"""Figures: what each shows is what its caption says (kite_mj.plots)."""

import numpy as np
import pytest

from kite_mj import plots


def test_running_mean_is_a_centred_mean_with_short_windows_at_the_ends():
    x = np.array([0.5, -0.5] * 10)  # a bang-bang command: its mean is 0
    mean = plots._running_mean(x, 4)
    assert mean.shape == x.shape and np.allclose(mean[2:-2], 0.0)
    np.testing.assert_allclose(plots._running_mean(np.arange(5.0), 3), [0.5, 1, 2, 3, 3.5])
    two = np.stack([x, 2 * x], axis=1)
    np.testing.assert_allclose(plots._running_mean(two, 4)[:, 1], 2 * mean)


def _record(seconds=4.0, dt=0.004, crashed=False):
    n = int(seconds / dt)
    t = np.arange(1, n + 1) * dt
    az = 0.6 * np.sin(2 * np.pi * t / 4)
    el = 0.7 + 0.2 * np.sin(4 * np.pi * t / 4)
    pos = 25 * np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)
    return {"time": t, "flying": np.ones((n, 1), bool), "positions": np.repeat(pos[:, None, None], 10, axis=2),
            "wind": np.tile([8.0, 0, 0], (n, 1, 1)), "timestep": np.array(dt), "crashed": np.array([crashed]),
            "diverged": np.array([False])}


def test_phases_are_at_most_twelve_panels(tmp_path):
    record = _record()
    assert plots.plot_phases(record, tmp_path / "p.png", 1.0).stat().st_size > 0
    with pytest.raises(ValueError, match="into 400 panels; at most 12: give at least 0.333 s"):
        plots.plot_phases(record, tmp_path / "p.png", 0.01)


def test_polar_zoom_has_its_own_range(tmp_path, monkeypatch):
    """The right panel spans its own curves (5 % margins), not the full circle's range."""
    from kite_mj.polar import Polar, polar_path

    saved = {}
    monkeypatch.setattr(plots.plt, "close", lambda fig: saved.setdefault("fig", fig))
    polars = [Polar.load(polar_path(name)) for name in ("polar.csv", "polar_flat_plate.csv")]
    plots.plot_polar(polars, tmp_path / "p.png")
    full, zoom = saved["fig"].axes
    assert zoom.get_xlim() == (-10, 40)
    alpha = np.radians(np.linspace(-180, 180, 1441))
    inside = (np.degrees(alpha) >= -10) & (np.degrees(alpha) <= 40)
    values = np.concatenate([np.concatenate(p.coefficients(alpha))[np.tile(inside, 2)] for p in polars])
    low, high = min(values.min(), 0.0), max(values.max(), 0.0)
    margin = 0.05 * (high - low)
    np.testing.assert_allclose(zoom.get_ylim(), (low - margin, high + margin))
    assert full.get_ylim()[0] < low - margin  # the flat plate's CL of -1.2 at -45 deg is outside the zoom
