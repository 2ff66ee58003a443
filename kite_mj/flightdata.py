"""A measured pumping cycle of the Kitepower V3 (8 October 2019), in SI units and the project's frame.

Data: M. Schelbergen, R. Schmehl (TU Delft), B. Buchholz, J. Breuer, J. Peschel (Kitepower B.V.), "Kite power
flight data acquired on 8 October 2019", awegroup/Flightdata08102019, CC BY 4.0 (attribution in
models/v3/README.md). One CSV (optionally gzipped) per cycle, 10 Hz, 51 columns.

Units, converted here (the file's unit -> SI):
  ground_tether_force  kg (kilogram-force) -> N (x 9.80665, standard gravity);
  kite_elevation, kite_azimuth, kite_course, kite_heading, est_upwind_direction  rad (the column list in the
  data's README says deg for est_upwind_direction; its values, 4.6-4.8, are radians: 265-275 deg, the
  westerly wind the README describes);  ground_upwind_direction  deg -> rad;
  kite_actual_depower, kite_actual_steering  % -> fraction (depower of the full range, steering of the range in
  one direction).

Frames. The data: positions east/north/up (kite_pos_east, kite_pos_north, kite_height, m, from the ground
station); velocities NED (kite_0_vx north, vy east, vz down). The project (kite_mj.geometry): x downwind, z up,
y = z cross x, to the left of an observer looking downwind. One fixed frame per cycle: its x axis points along
the circular mean of est_upwind_direction over the cycle, plus 180 deg (the wind blows from the upwind
direction). The data's kite_azimuth is measured in the running-average wind frame, clockwise from above
(to the right looking downwind): `azimuth` here is atan2(y, x), positive to the left, in the fixed frame.
Course (the data's) is clockwise from the local "up" in the tangent plane looking from above towards the origin.

Phases (flight_phase): pp-ro reel-out (traction), pp-ri reel-in (retraction), pp-rori and pp-riro the
transitions; rows without a label (the start of the first cycle files, flight_phase_index 0-1) are the
transition into traction and count as such.
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import math
import pathlib

import numpy as np

G0 = 9.80665  # standard gravity, m/s^2: the load cell's kilogram-force to newtons
SAMPLE_TIME = 0.1  # s: the data's 10 Hz

# Phase codes of FlightCycle.phase
TRANSITION_IN, REEL_OUT, TRANSITION_OUT, REEL_IN = 0, 1, 2, 3
PHASE_CODES = {"pp-riro": TRANSITION_IN, "": TRANSITION_IN, "nan": TRANSITION_IN, "pp-ro": REEL_OUT,
               "pp-rori": TRANSITION_OUT, "pp-ri": REEL_IN}
PHASE_NAMES = {TRANSITION_IN: "transition-in", REEL_OUT: "reel-out", TRANSITION_OUT: "transition-out",
               REEL_IN: "reel-in"}

REQUIRED = ("time", "ground_tether_force", "ground_tether_reelout_speed", "ground_wind_velocity",
            "ground_upwind_direction", "est_upwind_direction", "kite_pos_east", "kite_pos_north", "kite_height",
            "kite_0_vx", "kite_0_vy", "kite_0_vz", "kite_actual_depower", "kite_actual_steering",
            "kite_course", "kite_heading", "kite_azimuth", "kite_elevation", "ground_mech_power",
            "airspeed_apparent_windspeed", "airspeed_angle_of_attack", "flight_phase")


@dataclasses.dataclass(frozen=True, eq=False)
class FlightCycle:
    """One measured cycle, n samples at 10 Hz. Arrays are (n,) unless stated; SI; the fixed frame above."""

    name: str
    time: np.ndarray  # s from the first sample
    position: np.ndarray  # (n, 3) m, kite (Pixhawk 0) from the ground station
    velocity: np.ndarray  # (n, 3) m/s
    ground_force: np.ndarray  # N, tether force at the ground station
    reel_speed: np.ndarray  # m/s, positive reeling out
    mech_power: np.ndarray  # W, the winch's measured mechanical power (drum side, see metrics)
    wind_speed_6m: np.ndarray  # m/s, anemometer at 6 m
    wind_direction_6m: np.ndarray  # rad, direction the 6 m wind blows to, from +x, positive to the left
    upwind_direction: float  # rad, clockwise from north: the frame's -x axis
    depower: np.ndarray  # fraction of the full range
    steering: np.ndarray  # fraction of the range in one direction (the data's sign)
    course: np.ndarray  # rad, the data's definition
    heading: np.ndarray  # rad, the data's definition
    airspeed: np.ndarray  # m/s at the Pitot tube
    angle_of_attack: np.ndarray  # rad, the flow vane's (front-bridle frame)
    phase: np.ndarray  # int codes, PHASE_NAMES

    @property
    def n(self) -> int:
        return len(self.time)

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0]) + SAMPLE_TIME

    @property
    def distance(self) -> np.ndarray:
        return np.linalg.norm(self.position, axis=1)

    @property
    def elevation(self) -> np.ndarray:
        p = self.position
        return np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1]))

    @property
    def azimuth(self) -> np.ndarray:
        """rad, atan2(y, x): positive to the left looking downwind."""
        return np.arctan2(self.position[:, 1], self.position[:, 0])

    def mask(self, phase: int) -> np.ndarray:
        return self.phase == phase

    def window(self, start: float, stop: float) -> "FlightCycle":
        """The samples with start <= time < stop (s), time restarted at 0."""
        keep = (self.time >= start - 1e-9) & (self.time < stop - 1e-9)
        if keep.sum() < 2:
            raise ValueError(f"window [{start}, {stop}) s holds fewer than 2 samples of {self.name} "
                             f"(0 .. {self.duration:.1f} s)")
        fields = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            fields[f.name] = v[keep] if isinstance(v, np.ndarray) else v
        fields["time"] = fields["time"] - fields["time"][0]
        return FlightCycle(**fields)


def _circular_mean(angles: np.ndarray) -> float:
    return float(math.atan2(np.mean(np.sin(angles)), np.mean(np.cos(angles))))


def frame_axes(upwind_direction: float) -> np.ndarray:
    """(3, 3) rows x, y, z of the project frame in east/north/up coordinates.

    upwind_direction: rad clockwise from north (where the wind comes from).
    """
    s, c = math.sin(upwind_direction), math.cos(upwind_direction)
    x = np.array([-s, -c, 0.0])  # downwind
    z = np.array([0.0, 0.0, 1.0])
    return np.stack([x, np.cross(z, x), z])


def _read_columns(path: pathlib.Path) -> dict[str, list[str]]:
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader)
            rows = list(reader)
    except (OSError, EOFError, UnicodeDecodeError, StopIteration) as err:
        raise ValueError(f"cannot read flight cycle {path}: {getattr(err, 'strerror', None) or err or 'empty'}"
                         ) from None
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ValueError(f"{path} is not a V3 flight cycle: missing columns {', '.join(missing)}")
    index = {h: i for i, h in enumerate(header)}
    return {c: [r[index[c]] if index[c] < len(r) else "" for r in rows] for c in REQUIRED}


def _numbers(values: list[str], name: str, path: pathlib.Path) -> np.ndarray:
    try:
        out = np.array([float(v) if v not in ("", "nan") else np.nan for v in values])
    except ValueError:
        raise ValueError(f"{path}: column {name} holds a value that is not a number") from None
    if np.isnan(out).any():  # short sensor dropouts: interpolate, the data are 10 Hz
        good = ~np.isnan(out)
        if good.sum() < 2:
            raise ValueError(f"{path}: column {name} has fewer than 2 numbers")
        idx = np.arange(len(out))
        out = np.interp(idx, idx[good], out[good])
    return out


def load_cycle(path: str | pathlib.Path) -> FlightCycle:
    """Read one cycle file (.csv or .csv.gz); ValueError names a bad file or column."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder: give one cycle file, or replay a folder with --summary {path}")
    if not path.is_file():
        raise ValueError(f"no flight cycle file {path}")
    if not path.name.endswith((".csv", ".csv.gz")):
        raise ValueError(f"{path} is not a flight cycle file: give a .csv or .csv.gz of the flight data "
                         "(20191008_NNNN.csv.gz)")
    cols = _read_columns(path)
    num = {c: _numbers(v, c, path) for c, v in cols.items() if c != "flight_phase"}
    if len(num["time"]) < 2:
        raise ValueError(f"{path}: fewer than 2 samples")
    labels = cols["flight_phase"]
    unknown = sorted(set(labels) - set(PHASE_CODES))
    if unknown:
        raise ValueError(f"{path}: unknown flight_phase {unknown[0]!r}; known: pp-ro, pp-ri, pp-rori, pp-riro")
    upwind = _circular_mean(num["est_upwind_direction"])
    axes = frame_axes(upwind)
    enu = np.stack([num["kite_pos_east"], num["kite_pos_north"], num["kite_height"]], axis=1)
    # NED velocity -> ENU: (east, north, up) = (vy, vx, -vz)
    v_enu = np.stack([num["kite_0_vy"], num["kite_0_vx"], -num["kite_0_vz"]], axis=1)
    # ground wind blows towards upwind + 180 deg; in the frame its angle from +x is upwind - that_upwind,
    # with clockwise-from-north turned into anticlockwise (positive to the left)
    wind_dir = -(np.radians(num["ground_upwind_direction"]) - upwind)
    wind_dir = (wind_dir + math.pi) % (2 * math.pi) - math.pi
    return FlightCycle(
        name=cycle_name(path),
        time=num["time"] - num["time"][0],
        position=enu @ axes.T,
        velocity=v_enu @ axes.T,
        ground_force=num["ground_tether_force"] * G0,
        reel_speed=num["ground_tether_reelout_speed"],
        mech_power=num["ground_mech_power"],
        wind_speed_6m=num["ground_wind_velocity"],
        wind_direction_6m=wind_dir,
        upwind_direction=upwind,
        depower=num["kite_actual_depower"] / 100.0,
        steering=num["kite_actual_steering"] / 100.0,
        course=num["kite_course"],
        heading=num["kite_heading"],
        airspeed=num["airspeed_apparent_windspeed"],
        angle_of_attack=np.radians(num["airspeed_angle_of_attack"]),
        phase=np.array([PHASE_CODES[p] for p in labels], dtype=np.int64),
    )


def cycle_name(path: str | pathlib.Path) -> str:
    """A cycle file's name without its .csv / .csv.gz: FlightCycle.name, and the stem of its replay's outputs."""
    return pathlib.Path(path).name.split(".")[0]


def cycle_file(folder: str | pathlib.Path, name: str) -> pathlib.Path:
    """Cycle `name`'s file in `folder`: NAME.csv.gz or NAME.csv (the data's repository holds plain .csv);
    ValueError if neither or both are there."""
    found = [f for f in (pathlib.Path(folder) / f"{name}.csv.gz", pathlib.Path(folder) / f"{name}.csv") if f.is_file()]
    if len(found) != 1:
        raise ValueError(f"cycle {name}: " + (f"no file {name}.csv.gz or {name}.csv in {folder}" if not found else
                                              f"both {name}.csv.gz and {name}.csv in {folder}: keep one"))
    return found[0]


def cycle_files(folder: str | pathlib.Path) -> list[pathlib.Path]:
    """The cycle files (*.csv, *.csv.gz with the 51 columns' header) in a folder, sorted."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        raise ValueError(f"no folder {folder}")
    files = []
    for p in sorted(folder.iterdir()):
        if p.name.endswith((".csv", ".csv.gz")):
            try:
                _read_columns(p)
            except ValueError:
                continue  # e.g. the flight summary sheet
            files.append(p)
    if not files:
        raise ValueError(f"{folder} holds no V3 flight cycle files (*.csv[.gz] with the data's columns)")
    return files


# ---------------------------------------------------------------- metrics

def _rel(sim: float, meas: float) -> float:
    return float((sim - meas) / abs(meas)) if meas else float("nan")


def angular_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) rad between the directions of (n, 3) positions a and b seen from the ground station."""
    ua = a / np.linalg.norm(a, axis=1, keepdims=True)
    ub = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.arccos(np.clip(np.sum(ua * ub, axis=1), -1.0, 1.0))


def cycle_metrics(cycle: FlightCycle, force: np.ndarray, position: np.ndarray) -> dict:
    """Measured vs simulated, per phase, on the cycle's samples.

    force: (n,) N, simulated tether force at the ground; position: (n, 3) m, simulated kite, same frame.
    Energy at the winch is the tether force times the measured reel speed, integrated (J), the same
    definition for both: the replay drives the winch with the measured speed, so the energy error is the
    speed-weighted force error. `measured_mech_energy` is the data's own ground_mech_power integrated, which
    is the drum side (it differs from force x speed by -10 to -20 % in reel-out and by a factor of about 3.5
    in reel-in: drivetrain inertia and losses that no tether model holds), given for reference only.
    Path: the angle between the simulated and the measured kite direction from the ground station.
    """
    n = cycle.n
    if force.shape != (n,) or position.shape != (n, 3):
        raise ValueError(f"force must be ({n},) and position ({n}, 3) for {cycle.name}; got {force.shape}, "
                         f"{position.shape}")
    dist = np.degrees(angular_distance(position, cycle.position))
    out = {"cycle": cycle.name, "duration_s": cycle.duration, "phases": {}}
    for code, name in PHASE_NAMES.items():
        m = cycle.mask(code)
        if not m.any():
            continue
        f_meas, f_sim = cycle.ground_force[m], force[m]
        e_meas = float(np.sum(f_meas * cycle.reel_speed[m]) * SAMPLE_TIME)
        e_sim = float(np.sum(f_sim * cycle.reel_speed[m]) * SAMPLE_TIME)
        entry = {
            "seconds": float(m.sum() * SAMPLE_TIME),
            "force_mean_measured_N": float(f_meas.mean()), "force_mean_sim_N": float(f_sim.mean()),
            "force_mean_rel_error": _rel(f_sim.mean(), f_meas.mean()),
            "energy_measured_J": e_meas, "energy_sim_J": e_sim, "energy_rel_error": _rel(e_sim, e_meas),
            "measured_mech_energy_J": float(np.sum(cycle.mech_power[m]) * SAMPLE_TIME),
            "force_rms_error_N": float(np.sqrt(np.mean((f_sim - f_meas) ** 2))),
            "force_correlation": (float(np.corrcoef(f_sim, f_meas)[0, 1])
                                  if m.sum() > 2 and f_sim.std() > 0 and f_meas.std() > 0 else float("nan")),
            "path_distance_mean_deg": float(dist[m].mean()),
        }
        out["phases"][name] = entry
    out["path_distance_mean_deg"] = float(dist.mean())
    return out
