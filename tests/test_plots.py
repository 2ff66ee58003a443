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


def test_v3_figures_draw_a_flight_and_curves(tmp_path):
    """plot_v3_cycles on a synthetic kite_mj.v3_pumping.fly result (a circle in the window, three phases),
    plot_v3_power_curve on two curves; a fifth curve is refused."""
    n = 200
    t = np.arange(n) * 0.2
    angle = t / 5.0
    position = 250.0 * np.stack([np.cos(0.5) * np.cos(0.2 * np.sin(angle)), np.cos(0.5) * np.sin(0.2 * np.sin(angle)),
                                 np.full(n, np.sin(0.5))], axis=1)
    flight = {"time": t, "phase": np.repeat([0, 1, 2, 0], n // 4), "force": np.full(n, 3000.0),
              "reel_speed": np.linspace(1.5, -4.0, n), "length": np.linspace(230.0, 350.0, n), "position": position,
              "depower": np.full(n, 0.22), "steering": 0.2 * np.sin(angle)}
    assert plots.plot_v3_cycles(flight, tmp_path / "cycle.png", "a title").stat().st_size > 10_000
    rows = [{"wind_at_6m": v, "cycle_power_W": 1000.0 * v, "reel_out_power_W": 2000.0 * v} for v in (5, 6, 7)]
    assert plots.plot_v3_power_curve({"a": rows, "b": rows}, tmp_path / "curve.png").stat().st_size > 10_000
    with pytest.raises(ValueError, match="at most 4 curves"):
        plots.plot_v3_power_curve({k: rows for k in "abcde"}, tmp_path / "five.png")
