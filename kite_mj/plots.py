"""Figures: the flight (the paper's Figs. 4-5), the polar (Fig. 3), evolution progress."""

from __future__ import annotations

import csv
import json
import pathlib

import matplotlib

matplotlib.use("Agg")  # files only: no screen is assumed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from kite_mj import rundir  # noqa: E402
from kite_mj.analysis import path_angles  # noqa: E402

MAX_PHASES = 12  # plot_phases: panels side by side
SMOOTH_SECONDS = 0.1  # plot_flight: the means that tame line chatter and bang-bang commands


def _save(fig, out, dpi: int = 110) -> pathlib.Path:
    """Lay out, write and close a figure; returns its path."""
    fig.tight_layout()
    out = pathlib.Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def _running_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred running mean of `n` samples along axis 0 (shorter windows at the ends)."""
    if n <= 1 or len(x) == 0:
        return np.asarray(x, dtype=float)
    kernel = np.ones(n)
    flat = np.asarray(x, dtype=float).reshape(len(x), -1)
    sums = np.stack([np.convolve(col, kernel, mode="same") for col in flat.T], axis=1)
    counts = np.convolve(np.ones(len(x)), kernel, mode="same")[:, None]
    return (sums / counts).reshape(np.shape(x))


def _wingtips(record: dict, kite_index: int) -> np.ndarray:
    """(T, 2, 3) m: the leading-edge wingtips (particles of row 0, first and last column)."""
    pos = np.asarray(record["positions"])[:, kite_index]
    n_cols = np.asarray(record["alpha"]).shape[2] + 1
    return pos[:, [0, n_cols - 1]]


def plot_flight(record: dict, out: pathlib.Path, kite_index: int = 0) -> pathlib.Path:
    """Wingtip trajectories in 3-D and as seen from the bar (the wind window),
    and force, tensions, wind and steering against time."""
    flying = np.asarray(record["flying"])[:, kite_index]
    steps = int(flying.sum())
    t = np.asarray(record["time"])[:steps]
    tips = _wingtips(record, kite_index)[:steps]
    fig = plt.figure(figsize=(13, 9))
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    for k, label in enumerate(("right wingtip", "left wingtip")):
        ax3.plot(tips[:, k, 0], tips[:, k, 1], tips[:, k, 2], lw=0.8, label=label)
    ax3.scatter([0], [0], [0], c="k", s=10)
    ax3.set(xlabel="x downwind (m)", ylabel="y left (m)", zlabel="z up (m)", title="Leading-edge wingtips")
    ax3.legend(loc="upper left", fontsize=8)
    ax = fig.add_subplot(2, 2, 2)
    az, el = path_angles(np.asarray(record["positions"])[:steps, kite_index])
    ax.plot(np.degrees(az), np.degrees(el), lw=0.8)
    ax.set(xlabel="azimuth (deg, + left)", ylabel="elevation (deg)", title="Wind window seen from the bar",
           xlim=(-90, 90), ylim=(0, 90))
    ax.invert_xaxis()  # as seen looking downwind: left on the left
    ax = fig.add_subplot(4, 2, 5)
    ax.plot(t, np.linalg.norm(np.asarray(record["aero_force"])[:steps, kite_index], axis=1), lw=0.7,
            label="|aero force|")
    ax.plot(t, np.asarray(record["line_force"])[:steps, kite_index], lw=0.7, label="along lines")
    ax.set(ylabel="N")
    ax.legend(fontsize=8)
    ax = fig.add_subplot(4, 2, 6)
    # The lines chatter step to step (a one-way line goes slack and taut within 4 ms): means over
    # SMOOTH_SECONDS show the tension the kite pulls. The left lines are wide pale bands under the right
    # ones' thin lines, so that a left line equal to its right one still shows.
    n_mean = max(1, int(round(SMOOTH_SECONDS / float(record["timestep"]))))
    tensions = _running_mean(np.asarray(record["tensions"])[:steps, kite_index], n_mean)
    for j, (name, colour, width, alpha) in enumerate((("front left", "tab:blue", 3.5, 0.45),
                                                      ("front right", "navy", 0.8, 1.0),
                                                      ("rear left", "tab:orange", 3.5, 0.45),
                                                      ("rear right", "darkred", 0.8, 1.0))):
        ax.plot(t, tensions[:, j], lw=width, color=colour, alpha=alpha, label=name)
    top = float(np.nanmax(tensions)) if steps else 1.0
    ax.set(ylabel="line tension (N)", title=f"line tensions, means over {SMOOTH_SECONDS:g} s",
           ylim=(0, 1.35 * max(top, 1.0)))  # headroom for the legend
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, ncol=4, loc="upper left")
    ax = fig.add_subplot(4, 2, 7)
    ax.plot(t, np.linalg.norm(np.asarray(record["wind"])[:steps, kite_index], axis=1), lw=0.8)
    ax.set(xlabel="time (s)", ylabel="wind (m/s)")
    ax = fig.add_subplot(4, 2, 8)
    # An evolved DTRNN's command is nearly bang-bang (+-0.5 from one step to the next): drawn as is it
    # is a solid block. Its mean over SMOOTH_SECONDS is what the lagged motor follows; the raw command
    # stays as a faint band behind, the motor on top.
    command = np.asarray(record["command"])[:steps, kite_index]
    ax.plot(t, command, lw=0.3, color="tab:blue", alpha=0.15, label="command, each step")
    ax.plot(t, _running_mean(command, n_mean), lw=2.5, color="tab:blue", alpha=0.55,
            label=f"command, {SMOOTH_SECONDS:g} s mean")
    ax.plot(t, np.asarray(record["motor"])[:steps, kite_index], lw=0.9, color="black", label="motor")
    ax.set(xlabel="time (s)", ylabel="steering", ylim=(-0.55, 0.75))  # headroom for the legend
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    crashed = bool(np.asarray(record["crashed"])[kite_index])
    diverged = bool(np.asarray(record["diverged"])[kite_index])
    fig.suptitle(f"{t[-1] if steps else 0:.1f} s flown" + (" - DIVERGED" if diverged else " - crashed" if crashed else ""))
    return _save(fig, out)


def plot_phases(record: dict, out: pathlib.Path, seconds: float, kite_index: int = 0) -> pathlib.Path:
    """The wind-window path in consecutive stretches of `seconds` (the paper's
    Fig. 5: A constant wind, B storm, C constant again)."""
    if not seconds > 0:
        raise ValueError(f"phase length must be > 0 s, got {seconds}")
    steps = int(np.asarray(record["flying"])[:, kite_index].sum())
    t = np.asarray(record["time"])[:steps]
    az, el = path_angles(np.asarray(record["positions"])[:steps, kite_index])
    n = max(1, int(np.ceil(t[-1] / seconds - 1e-9))) if steps else 1
    if n > MAX_PHASES:  # one panel each: thousands would take minutes and be unreadable
        raise ValueError(f"phases of {seconds:g} s cut this {t[-1]:g} s flight into {n} panels; at most "
                         f"{MAX_PHASES}: give at least {t[-1] / MAX_PHASES:.3g} s")
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 4), squeeze=False)
    for k, ax in enumerate(axes[0]):
        sel = (t > k * seconds) & (t <= (k + 1) * seconds)
        ax.plot(np.degrees(az[sel]), np.degrees(el[sel]), lw=0.7)
        speed = np.linalg.norm(np.asarray(record["wind"])[:steps, kite_index][sel], axis=1)
        label = f"{chr(65 + k)}: {k * seconds:g}-{(k + 1) * seconds:g} s"
        if sel.any():
            label += f", wind {speed.min():.1f}-{speed.max():.1f} m/s"
        ax.set(title=label, xlabel="azimuth (deg, + left)", xlim=(90, -90), ylim=(0, 90))
    axes[0, 0].set_ylabel("elevation (deg)")
    if bool(np.asarray(record["crashed"])[kite_index]) or bool(np.asarray(record["diverged"])[kite_index]):
        end = "diverged" if bool(np.asarray(record["diverged"])[kite_index]) else "crashed"
        fig.suptitle(f"{end} at {t[-1] if steps else 0:.1f} s", color="darkred")  # the phases after it are empty
    return _save(fig, out)


def plot_polar(polars, out: pathlib.Path) -> pathlib.Path:
    """The paper's Fig. 3 style: CL and CD over the full circle, and the
    attached-flow range enlarged, for one or more polars (solid: the first)."""
    polars = list(polars)
    alpha = np.radians(np.linspace(-180, 180, 1441))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    zoom = (-10, 40)  # deg: the right panel, attached flow and stall
    inside = (np.degrees(alpha) >= zoom[0]) & (np.degrees(alpha) <= zoom[1])
    low, high = 0.0, 0.0
    for k, polar in enumerate(polars):
        cl, cd = polar.coefficients(alpha)
        name, style = pathlib.Path(polar.source).name, "-" if k == 0 else "--"
        for ax in axes:
            ax.plot(np.degrees(alpha), cl, style, c="C0", label=f"CL {name}")
            ax.plot(np.degrees(alpha), cd, style, c="C3", label=f"CD {name}")
        low = min(low, cl[inside].min(), cd[inside].min())
        high = max(high, cl[inside].max(), cd[inside].max())
    for ax, lim in zip(axes, [(-180, 180), zoom]):
        ax.axhline(0, c="k", lw=0.5)
        ax.set(xlabel="angle of attack (deg)", ylabel="coefficient", xlim=lim)
    margin = 0.05 * (high - low)
    axes[1].set_ylim(low - margin, high + margin)  # its own range: the full circle's wastes half the panel
    axes[1].grid(alpha=0.3)
    axes[0].set_title("Kite polars, full circle")
    axes[1].set_title("attached flow and stall")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return pathlib.Path(out)


def _fitness_unit(run_dir: pathlib.Path) -> str:
    """W for a run of power fitness (pumping), else N (the paper's force fitnesses)."""
    for name, key in ((rundir.RUN, "config"), (rundir.STAGES, "stages")):
        try:
            config = json.loads((pathlib.Path(run_dir) / name).read_text(encoding="utf-8"))[key]
        except (OSError, ValueError, KeyError):
            continue
        config = config[0] if isinstance(config, list) else config
        return "W" if config.get("fitness") == "power" else "N"
    return "N"


def plot_log(run_dir: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Best, mean and median trial fitness per generation of a run directory."""
    path = pathlib.Path(run_dir) / rundir.LOG
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        gen = np.array([int(r["generation"]) for r in rows])
        cols = {k: np.array([float(r[k]) for r in rows]) for k in ("best", "mean", "median")}
    except (OSError, KeyError, ValueError) as err:
        raise ValueError(f"cannot read evolution log {path}: {err}") from None
    if not len(gen):
        raise ValueError(f"{path} has no generations yet")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, v in cols.items():
        ax.plot(gen, v, label=k)
    stages = np.array([int(r.get("stage") or 1) for r in rows])  # a staged run's log (kite_mj.stages)
    for g in gen[1:][np.diff(stages) != 0]:
        ax.axvline(g - 0.5, color="grey", lw=0.8, ls="--")
        ax.annotate(f"stage {stages[gen == g][0]}", (g, 1.0), xycoords=("data", "axes fraction"),
                    va="top", fontsize=8, color="grey")
    ax.set(xlabel="generation", ylabel=f"trial fitness ({_fitness_unit(run_dir)})",
           title=f"Evolution: {pathlib.Path(run_dir).name}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return pathlib.Path(out)


PHASE_COLOURS = ("tab:green", "tab:red")  # traction, retraction


def plot_pumping(record: dict, out: pathlib.Path, kite_index: int = 0) -> pathlib.Path:
    """One pumping flight: power and line length against time, tension against
    reel speed, the path in the wind window, depower and steering; every panel
    coloured by phase (green traction, red retraction)."""
    i = kite_index
    steps = int(np.asarray(record["flying"])[:, i].sum())
    t = np.asarray(record["time"])[:steps]
    phase = np.asarray(record["phase"])[:steps, i].astype(int)
    colours = np.array(PHASE_COLOURS)[phase]
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    ax = axes[0, 0]
    ax.scatter(t, np.asarray(record["power"])[:steps, i] / 1e3, c=colours, s=0.5)
    ax.set(xlabel="time (s)", ylabel="ground power (kW)", title="Power (green traction, red retraction)")
    ax.axhline(0, color="k", lw=0.5)
    twin = ax.twinx()
    twin.plot(t, np.asarray(record["line_length"])[:steps, i], color="k", lw=0.8)
    twin.set_ylabel("line length (m)")
    ax = axes[0, 1]
    ax.scatter(np.asarray(record["reel_speed"])[:steps, i], np.asarray(record["winch_tension"])[:steps, i],
               c=colours, s=0.5)
    ax.set(xlabel="reel speed (m/s, + out)", ylabel="tension, four lines (N)", title="Tension against reel speed")
    ax = axes[1, 0]
    az, el = path_angles(np.asarray(record["positions"])[:steps, i])
    ax.scatter(np.degrees(az), np.degrees(el), c=colours, s=0.5)
    ax.set(xlabel="azimuth (deg, + left)", ylabel="elevation (deg)", title="Wind window seen from the ground station",
           xlim=(-90, 90), ylim=(0, 90))
    ax.invert_xaxis()
    ax = axes[1, 1]
    ax.plot(t, np.asarray(record["depower"])[:steps, i], lw=0.7, label="depower (0..1)")
    ax.plot(t, np.asarray(record["steer"])[:steps, i], lw=0.7, label="steering motor")
    ax.set(xlabel="time (s)", title="Actuators")
    ax.legend(fontsize=8)
    return _save(fig, out)


def plot_power_curve(curve: list[dict], out: pathlib.Path, baselines: dict[str, list[dict]] | None = None
                     ) -> pathlib.Path:
    """Power of whole cycles and traction power against wind speed (and the baselines' whole cycles, by name)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    v = [c["wind_speed"] for c in curve]
    ax.plot(v, [c["cycle_power"] for c in curve], "o-", label="whole cycles (evolved)")
    ax.plot(v, [c["traction_power"] for c in curve], "s--", label="traction (evolved)")
    for (name, baseline), marker in zip((baselines or {}).items(), "x+*^"):
        ax.plot([c["wind_speed"] for c in baseline], [c["cycle_power"] for c in baseline], marker + ":",
                label=f"whole cycles ({name})")
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xlabel="base wind speed (m/s), gusty", ylabel="mean power over 180 s (W)", title="Power curve")
    ax.legend()
    return _save(fig, out)


V3_PHASE_COLOURS = ("tab:green", "tab:orange", "tab:red")  # kite_mj.v3_pumping's TRACTION, TRANSITION, REEL_IN


def plot_v3_cycles(flight: dict, out: pathlib.Path, title: str = "") -> pathlib.Path:
    """A V3 flight of its own cycles (kite_mj.v3_pumping.fly's result): the winch's power (ground force x
    reel speed) and the tether's unstretched length against time, the ground force against reel speed,
    the path in the wind window, the steering and depower; coloured by phase (green traction, orange
    transition, red reel-in)."""
    t = flight["time"]
    colours = np.array(V3_PHASE_COLOURS)[flight["phase"].astype(int)]
    fig, axes = plt.subplots(2, 2, figsize=(13, 9))
    ax = axes[0, 0]
    ax.scatter(t, flight["force"] * flight["reel_speed"] / 1e3, c=colours, s=1)
    ax.set(xlabel="time (s)", ylabel="winch power, force x reel speed (kW)",
           title="Power (green traction, orange transition, red reel-in)")
    ax.axhline(0, color="k", lw=0.5)
    twin = ax.twinx()
    twin.plot(t, flight["length"], color="k", lw=0.8)
    twin.set_ylabel("tether out, unstretched (m)")
    ax = axes[0, 1]
    ax.scatter(flight["reel_speed"], flight["force"] / 1e3, c=colours, s=1)
    ax.set(xlabel="reel speed (m/s, + out)", ylabel="ground force (kN)", title="Force against reel speed")
    ax = axes[1, 0]
    az, el = path_angles(flight["position"][:, None, :])  # the canopy's centre of mass
    ax.scatter(np.degrees(az), np.degrees(el), c=colours, s=1)
    ax.set(xlabel="azimuth (deg, + left)", ylabel="elevation (deg)", title="Wind window seen from the ground station",
           xlim=(-60, 60), ylim=(0, 90))
    ax.invert_xaxis()
    ax = axes[1, 1]
    ax.plot(t, flight["depower"], lw=0.8, label="depower (power tape, 0..1)")
    ax.plot(t, flight["steering"], lw=0.6, label="steering (-1..1 of the range)")
    ax.set(xlabel="time (s)", title="The control unit")
    ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, out, dpi=100)


def plot_v3_power_curve(curves: dict[str, list[dict]], out: pathlib.Path) -> pathlib.Path:
    """Whole-cycle and reel-out power against the steady wind at 6 m, one line pair per named curve (rows of
    scripts/v3_pumping.py's curve.csv)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    styles = tuple(zip("os^x", ("tab:blue", "tab:orange", "tab:green", "tab:red")))
    if len(curves) > len(styles):
        raise ValueError(f"plot_v3_power_curve draws at most {len(styles)} curves, got {len(curves)}")
    for (name, rows), (marker, colour) in zip(curves.items(), styles):
        v = [float(r["wind_at_6m"]) for r in rows]
        ax.plot(v, [float(r["cycle_power_W"]) / 1e3 for r in rows], marker + "-", color=colour,
                label=f"whole cycles ({name})")
        ax.plot(v, [float(r["reel_out_power_W"]) / 1e3 for r in rows], marker + ":", color=colour,
                label=f"reel-out ({name})")
    ax.set(xlabel="steady wind at 6 m (m/s), log law above", ylabel="winch power (kW)",
           title="The V3's power curve")
    ax.legend(fontsize=8)
    return _save(fig, out, dpi=100)
