"""Replay a measured V3 pumping cycle: the model flies from the measured start, driven by the measured winch.

Inputs taken from the measurement (kite_mj.flightdata, at every 2 ms physics step, linearly interpolated
between the 10 Hz samples):
  - reel speed: the tether's unstretched length L(t) = L(0) + integral of the measured reel-out speed;
  - depower: the power tape (kite_mj.v3.V3Kite.set_bridle);
  - wind: a profile's reference wind (kite_mj.windprofile.reference_speed): from the kite's airspeed (one
    wind per cycle, or per sample: `airspeed`), the 6 m anemometer, or the cycle's own profile measured by
    the kite (`kite-profile`, made per cycle by kite_mj.windprofile.kite_profile);
  - steering: closed loop on the measured flight path (default), or the measured steering open loop.
Path tracking (`steer='track'`): the target is the measured kite's direction `lookahead` seconds ahead; the
command turns the simulated kite's course (its velocity in the tangent plane) towards it:
  u = clip(TURN_SIGN * (gain * angle(v_t, d) - damping * course rate), +-limit)
with d the direction to the target in the tangent plane at the simulated kite and angle the signed turn
from v_t to d about the outward radial (TURN_SIGN: the sign with which the model's positive steering
turns the course, measured in tests/test_replay.py). `guidance='los'` (an option): the wanted course is the
measured kite's course `lookahead` s ahead, turned towards the measured path by the cross-track error
(line-of-sight guidance; kite_mj.tasks.replay.track_command); the along-track error is not steered.
`steer='measured'`: u = the measured steering.
Start: the canopy at the measured position (taken as the wing's centre of mass) with the measured velocity,
its nose along the flight direction through the air pitched up by `start_alpha` (so the start is not
stalled), its z axis as near the radial as that allows; the KCU 10.3 m below the wing along z; the tether straight,
its nodes moving with a share of the kite's velocity in proportion to their height along it; L(0) = straight length / (1 + F(0) / EA), so the start's tension is the measured one.
Output: samples at the data's 10 Hz: ground force (tension of the lowest segment), the canopy's centre of
mass, etc.; `metrics` compares them (kite_mj.flightdata.cycle_metrics).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import time as _time

import numpy as np

from kite_mj.checkpoint import atomic_write_text
from kite_mj.flightdata import SAMPLE_TIME, FlightCycle, cycle_metrics, load_cycle
from kite_mj.sim import KiteSim
from kite_mj.stats import finite_median
from kite_mj.tasks.replay import ReplayRun
from kite_mj.v3 import V3Geometry, V3Kite
from kite_mj.windprofile import WindProfile, reference_speed, resolved

TURN_SIGN = -1.0  # measured: tests/test_replay.py::test_turn_sign
GUIDANCE = ("point", "los", "retraction")  # ReplayConfig.guidance


@dataclasses.dataclass(frozen=True)
class ReplayConfig:
    """How a cycle is replayed (SI)."""

    steer: str = "track"  # 'track' (closed loop on the measured path) or 'measured' (open loop)
    # The tracker's wanted course (kite_mj.tasks.replay.track_command): 'point', towards the measured kite's
    # direction `lookahead` s ahead; 'los', line of sight on the measured path (the measured course ahead
    # plus a cross-track correction; the along-track error is not steered); 'retraction', los over the
    # measured transition out of traction and the reel-in, point elsewhere (docs/v3.md, "Reel-in").
    guidance: str = "point"
    # The tracker's settings: chosen on cycle 13, 20-60 s (a grid of limit 0.1-1, gain 0.5-1.5, lookahead
    # 0.5-2 s, damping 0-0.05; docs/v3.md, "Steering"): controller tuning, not the kite's physics.
    lookahead: float = 1.0  # s, the measured point the tracker aims at
    gain: float = 0.5  # steering fraction per rad of course error
    damping: float = 0.0  # steering fraction per rad/s of course rate
    limit: float = 0.6  # steering fraction: the tracker's command range
    # 1/s: the steering moves at most this fraction of its range per second. The flight's KCU moved at most
    # 0.32/s (99th percentile 0.23/s, cycles 1-85 every 12th); at 0.3/s the tracker followed cycle 13 at
    # 6.4 deg instead of 2-4 deg, so the model's actuator is faster than the real one (docs/v3.md).
    steering_rate: float = 2.0
    profile: WindProfile = WindProfile(source="kite")  # the wind at the kite from its airspeed (kite-mj replay's default)
    start_alpha: float = math.radians(8.0)  # rad, the start's angle of attack (module docstring)
    profile_top: float = 600.0  # m, height of the profile table
    profile_step: float = 2.0  # m

    def __post_init__(self):
        if self.steer not in ("track", "measured"):
            raise ValueError(f"steer must be 'track' or 'measured', got {self.steer!r}")
        if self.guidance not in GUIDANCE:
            raise ValueError(f"guidance must be one of {', '.join(GUIDANCE)}, got {self.guidance!r}")
        for name in ("lookahead", "gain", "damping", "limit", "steering_rate", "start_alpha"):
            if not 0 <= getattr(self, name) < math.inf:  # (also refuses NaN)
                raise ValueError(f"{name} must be a finite number >= 0, got {getattr(self, name)}")
        if not (0 < self.profile_step < math.inf and 0 < self.profile_top < math.inf):
            raise ValueError(f"profile_top and profile_step must be finite and > 0 m, got {self.profile_top}, "
                             f"{self.profile_step}")


def config_record(config: ReplayConfig) -> dict:
    """The replay's settings as JSON values (a cycle's metrics carry them: a summary resumes only replays
    flown as it asks)."""
    record = json.loads(json.dumps(dataclasses.asdict(config)))
    for key in ("heights", "factors"):  # a table's fields, empty unless resolved: the records before them lack them
        if not record["profile"][key]:
            del record["profile"][key]
    return record


def geometry_changes(geometry: V3Geometry) -> dict:
    """The V3 model's settings that differ from the default's, as JSON values (a replay's metrics name them
    beside the model hash, which identifies the model but cannot be read back)."""
    default = V3Geometry()
    return json.loads(json.dumps({f.name: getattr(geometry, f.name) for f in dataclasses.fields(V3Geometry)
                                  if getattr(geometry, f.name) != getattr(default, f.name)}))


def _unit(v):
    return v / np.linalg.norm(v)


def start_state(kite: V3Kite, cycle: FlightCycle, wind: np.ndarray, alpha: float
                ) -> tuple[np.ndarray, np.ndarray, float]:
    """(qpos, qvel, L0) at the cycle's first sample (module docstring); wind (3,) m/s at the kite, alpha the
    start's angle of attack (rad)."""
    g = kite.geometry
    p, v = cycle.position[0], cycle.velocity[0]
    radial = _unit(p)
    # nose along the flight direction through the air, pitched up by alpha in the plane it spans with the radial
    w = _unit(v - wind)
    k = _unit(radial - np.dot(radial, w) * w)
    x = math.cos(alpha) * w + math.sin(alpha) * k
    z = _unit(radial - np.dot(radial, x) * x)
    y = np.cross(z, x)
    body = g.canopy_body()  # origin at the KCU
    masses = g.canopy_masses()
    cg = np.einsum("rc,rcd->d", masses, body) / masses.sum()
    rot = np.stack([x, y, z], axis=1)  # body -> world
    kcu = p - rot @ cg
    pos = np.zeros((g.n_particles, 3))
    vel = np.zeros((g.n_particles, 3))
    pos[:g.n_canopy] = (body.reshape(-1, 3) @ rot.T) + kcu
    vel[:g.n_canopy] = v
    pos[g.kcu_index], vel[g.kcu_index] = kcu, v
    nodes = kite.chain_nodes
    n = len(nodes) - 1
    for k in range(1, n):
        pos[nodes[k]] = kcu * k / n
        vel[nodes[k]] = v * k / n
    straight = float(np.linalg.norm(kcu))
    length0 = straight / (1.0 + cycle.ground_force[0] / g.tether_stiffness)
    return (pos - kite.reference_positions).ravel(), vel.ravel(), length0


def _los_steps(guidance: str, cycle: FlightCycle, t_steps: np.ndarray) -> np.ndarray:
    """(n_steps,) 1.0 where the tracker uses line-of-sight guidance (ReplayConfig.guidance), else 0.0: for
    'retraction', the steps whose nearest earlier sample is labelled transition-out or reel-in."""
    if guidance != "retraction":
        return np.full(len(t_steps), 1.0 if guidance == "los" else 0.0)
    from kite_mj.flightdata import REEL_IN, TRANSITION_OUT

    sample = np.minimum(np.searchsorted(cycle.time, t_steps + 1e-9, side="right") - 1, cycle.n - 1)
    return np.isin(cycle.phase[np.maximum(sample, 0)], (TRANSITION_OUT, REEL_IN)).astype(float)


@dataclasses.dataclass
class Replay:
    """The result: samples at the cycle's times, the record, the metrics."""

    cycle: FlightCycle
    samples: dict
    metrics: dict
    seconds: float  # wall time of the flight
    model_hash: str


def replay(cycle: FlightCycle, config: ReplayConfig = ReplayConfig(), geometry: V3Geometry = V3Geometry(),
           seconds: float | None = None, observer=None) -> Replay:
    """Fly `cycle` (or its first `seconds`) on the V3 model through KiteSim; see the module docstring.
    `observer(sim, run, length)`, if given, returns an object whose before(i) is called once step i's
    forces are written and after(i) once MuJoCo has stepped (scripts/measure_v3_energy.py)."""
    kite = V3Kite.build(geometry)
    g = geometry
    dt = kite.timestep
    n_samples = cycle.n if seconds is None else min(cycle.n, max(int(round(seconds / SAMPLE_TIME)), 2))
    per_sample = int(round(SAMPLE_TIME / dt))
    n_steps = (n_samples - 1) * per_sample + 1
    t_steps = np.arange(n_steps) * dt
    interp = lambda x: np.interp(t_steps, cycle.time, x)
    # a kite-profile is the cycle's own: made here, flown by every part of the replay (the tether's drag too)
    requested, config = config, dataclasses.replace(config, profile=resolved(config.profile, cycle))
    ref = reference_speed(config.profile, cycle)
    wind_ref = np.stack([interp(ref[:, 0]), interp(ref[:, 1]), np.zeros(n_steps)], axis=1)
    target_t = np.minimum(t_steps + config.lookahead, cycle.time[-1])
    ahead = np.stack([np.interp(target_t, cycle.time, cycle.position[:, k]) for k in range(3)], axis=1)
    now = np.stack([interp(cycle.position[:, k]) for k in range(3)], axis=1)
    velocity_ahead = np.stack([np.interp(target_t, cycle.time, cycle.velocity[:, k]) for k in range(3)], axis=1)
    target = np.concatenate([ahead / np.linalg.norm(ahead, axis=1, keepdims=True),
                             now / np.linalg.norm(now, axis=1, keepdims=True), velocity_ahead], axis=1)
    qpos0, qvel0, length0 = start_state(kite, cycle, wind_ref[0] * config.profile.factor(cycle.position[0, 2]),
                                        config.start_alpha)
    # the unstretched tether: L(0) plus the measured reel-out, integrated at the physics step
    length = length0 + np.concatenate([[0.0], np.cumsum(interp(cycle.reel_speed)[:-1]) * dt])
    inputs = {"wind_ref": wind_ref, "length": length, "depower": interp(cycle.depower),
              "steering": interp(cycle.steering), "target": target, "los": _los_steps(config.guidance, cycle, t_steps)}

    sim = KiteSim(kite, 1, nthread=1)
    sim.start(qpos0[None])
    sim.qvel[:] = qvel0  # KiteSim.start leaves the kites at rest: the cycle starts in flight
    sim.batch.forward()
    run = ReplayRun(sim, inputs, config, TURN_SIGN, float(cycle.ground_force[0]))
    watch = observer(sim, run, length) if observer is not None else None
    rec = {k: np.full(n_samples, np.nan) for k in ("ground_force", "steering", "length", "alpha_centre")}
    for k, shape in (("position", (3,)), ("velocity", (3,)), ("wind", (3,)), ("particles", (g.n_particles, 3))):
        rec[k] = np.full((n_samples,) + shape, np.nan)
    reference = kite.reference_positions
    t0 = _time.perf_counter()
    for i in range(n_steps):
        if i % (10 * per_sample) == 0:  # the tether's mass follows its length, once a second
            run.carry_tether(length[i])
        run.step(i)
        if i % per_sample == 0:
            s = i // per_sample
            pos = reference + sim.qpos[0].reshape(-1, 3)
            rec["ground_force"][s] = run.ground_force
            rec["position"][s], rec["velocity"][s] = run.canopy()
            rec["particles"][s] = pos
            rec["steering"][s] = run.steering
            rec["length"][s] = length[i]
            rec["alpha_centre"][s] = sim.alpha[0, g.n_slices // 2]
            rec["wind"][s] = run.kite_wind[0]
        if i == n_steps - 1:
            break
        if watch is not None:
            watch.before(i)
        stopped = sim.advance()
        if watch is not None:
            watch.after(i)
        if stopped:
            break
    wall = _time.perf_counter() - t0
    crashed, diverged = bool(sim.crashed[0]), bool(sim.diverged[0])
    short = cycle if n_samples == cycle.n else cycle.window(0.0, n_samples * SAMPLE_TIME)
    flown = np.isfinite(rec["ground_force"])
    # a stopped flight scores as zero force from the stop on, its path as the measured one's last flown point
    force = np.where(flown, rec["ground_force"], 0.0)
    last = rec["position"][np.flatnonzero(flown)[-1]]
    position = np.where(flown[:, None], rec["position"], last)
    metrics = cycle_metrics(short, force, position)
    metrics.update(crashed=crashed, diverged=diverged, seconds_flown=float(flown.sum() * SAMPLE_TIME),
                   wall_seconds=wall, model_hash=kite.model_hash, replay_config=config_record(requested),
                   whole_cycle=seconds is None, steer=config.steer, guidance=config.guidance,
                   wind_profile=config.profile.describe(), tether_segments=g.tether_segments,
                   model_changes=geometry_changes(g),
                   wind_at_kite_mean=float(np.nanmean(np.linalg.norm(rec["wind"], axis=1))))
    if config.profile.law == "table":  # the cycle's own profile: what the kite measured, to read back
        w6 = float(np.linalg.norm(ref[0]))
        metrics["wind_profile_table"] = {"height_m": list(config.profile.heights),
                                         "wind_m_s": [w6 * f for f in config.profile.factors]}
    rec["time"] = short.time
    return Replay(short, rec, metrics, wall, kite.model_hash)


def flight_record(result: Replay) -> dict:
    """The replay as a flight record (the NPZ keys of kite-mj fly, one kite, at the data's 10 Hz) with the
    measurement beside it (keys measured_*)."""
    s, c = result.samples, result.cycle
    flying = np.isfinite(s["ground_force"])
    n_slices = V3Geometry().n_slices
    return {
        "time": s["time"], "positions": s["particles"][:, None], "velocities": np.zeros_like(s["particles"])[:, None],
        "alpha": np.repeat(s["alpha_centre"][:, None, None], n_slices, axis=2),
        "line_force": s["ground_force"][:, None], "tensions": s["ground_force"][:, None, None],
        "wind": s["wind"][:, None], "command": s["steering"][:, None], "motor": s["steering"][:, None],
        "flying": flying[:, None], "crashed": np.array([result.metrics["crashed"]]),
        "diverged": np.array([result.metrics["diverged"]]), "timestep": np.array(SAMPLE_TIME),
        "model_hash": np.array(result.model_hash), "kite_position": s["position"][:, None],
        "tether_length": s["length"][:, None],
        "measured_position": c.position, "measured_ground_force": c.ground_force,
        "measured_reel_speed": c.reel_speed, "measured_phase": c.phase, "measured_steering": c.steering,
        "measured_depower": c.depower,
    }


def plot_replay(result: Replay, out: pathlib.Path) -> pathlib.Path:
    """Tether force, winch power, height, elevation and azimuth against time, measured and simulated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from kite_mj.flightdata import PHASE_NAMES, REEL_IN, REEL_OUT

    s, c = result.samples, result.cycle
    t = c.time
    sim_p = s["position"]
    el = lambda p: np.degrees(np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1])))
    az = lambda p: np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    rows = [("tether force at the ground (kN)", c.ground_force / 1e3, s["ground_force"] / 1e3),
            ("winch power, force x reel speed (kW)", c.ground_force * c.reel_speed / 1e3,
             s["ground_force"] * c.reel_speed / 1e3),
            ("kite height (m)", c.position[:, 2], sim_p[:, 2]),
            ("elevation (deg)", el(c.position), el(sim_p)),
            ("azimuth, + left looking downwind (deg)", az(c.position), az(sim_p))]
    fig, axes = plt.subplots(len(rows), 1, figsize=(11, 12), sharex=True)
    for ax, (label, meas, sim) in zip(axes, rows):
        for code, color in ((REEL_OUT, "#e8f4e8"), (REEL_IN, "#e8eef8")):
            m = c.phase == code
            if m.any():
                ax.axvspan(t[m][0], t[m][-1], color=color, lw=0)
        ax.plot(t, meas, "k", lw=1.0, label="measured")
        ax.plot(t, sim, "tab:red", lw=1.0, label="kite_mj V3 replay")
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    ph = result.metrics["phases"]
    ro, ri = ph.get(PHASE_NAMES[REEL_OUT], {}), ph.get(PHASE_NAMES[REEL_IN], {})
    axes[0].set_title(
        f"{c.name}: reel-out force {ro.get('force_mean_rel_error', float('nan')):+.1%}, "
        f"energy {ro.get('energy_rel_error', float('nan')):+.1%}, r {ro.get('force_correlation', float('nan')):.2f}; "
        f"reel-in force {ri.get('force_mean_rel_error', float('nan')):+.1%}, energy "
        f"{ri.get('energy_rel_error', float('nan')):+.1%}; path {result.metrics['path_distance_mean_deg']:.1f} deg"
        " (green: reel-out, blue: reel-in)", fontsize=9)
    axes[-1].set_xlabel("time from the cycle's start (s)")
    fig.tight_layout()
    out = pathlib.Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def metrics_path(out_dir: pathlib.Path, name: str) -> pathlib.Path:
    """Where a cycle's metrics go in an output folder (name: FlightCycle.name)."""
    return pathlib.Path(out_dir) / f"{name}.json"


def write_outputs(result: Replay, out_dir: pathlib.Path) -> dict[str, pathlib.Path]:
    """<cycle>.npz (flight record), <cycle>.png (figure), <cycle>.json (metrics) in out_dir."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = out_dir / result.cycle.name
    paths = {"record": stem.with_suffix(".npz"), "figure": stem.with_suffix(".png"),
             "metrics": metrics_path(out_dir, result.cycle.name)}
    np.savez_compressed(paths["record"], **flight_record(result))
    plot_replay(result, paths["figure"])
    # last and atomic: a summary takes a cycle whose metrics exist as finished (summarize)
    atomic_write_text(paths["metrics"], json.dumps(result.metrics, indent=1) + "\n")
    return paths


def replay_file(path: str | pathlib.Path, out_dir: pathlib.Path, config: ReplayConfig = ReplayConfig(),
                geometry: V3Geometry = V3Geometry()) -> dict:
    """Load, replay and write one cycle file; returns its metrics."""
    result = replay(load_cycle(path), config, geometry)
    write_outputs(result, out_dir)
    return result.metrics


# ---------------------------------------------------------------- many cycles

# The targets ("Done when"), each a share of the cycles or the median cycle
TARGETS = {"reel_out_force": 0.10, "reel_out_energy": 0.10, "reel_in_energy": 0.15, "share": 0.80,
           "correlation": 0.8, "path_deg": 5.0}
SUMMARY_COLUMNS = ("cycle", "reel_out_force_err", "reel_in_force_err", "reel_out_energy_err", "reel_in_energy_err",
                   "reel_out_correlation", "reel_out_rms_N", "path_deg", "wind_at_kite", "crashed", "wall_s")


def _row(m: dict) -> dict:
    ro, ri = m["phases"].get("reel-out", {}), m["phases"].get("reel-in", {})
    nan = float("nan")
    return {"cycle": m["cycle"], "reel_out_force_err": ro.get("force_mean_rel_error", nan),
            "reel_in_force_err": ri.get("force_mean_rel_error", nan),
            "reel_out_energy_err": ro.get("energy_rel_error", nan), "reel_in_energy_err": ri.get("energy_rel_error", nan),
            "reel_out_correlation": ro.get("force_correlation", nan), "reel_out_rms_N": ro.get("force_rms_error_N", nan),
            "path_deg": m["path_distance_mean_deg"], "wind_at_kite": m.get("wind_at_kite_mean", nan),
            "crashed": bool(m["crashed"] or m["diverged"]), "wall_s": m["wall_seconds"]}


def headline(rows: list[dict]) -> dict:
    """The targets' measures over the rows (_row): shares within tolerance and medians."""
    share = lambda key, tol: float(np.mean([abs(r[key]) <= tol for r in rows]))
    return {
        "cycles": len(rows),
        "reel_out_force_within_10pct": share("reel_out_force_err", TARGETS["reel_out_force"]),
        "reel_out_energy_within_10pct": share("reel_out_energy_err", TARGETS["reel_out_energy"]),
        "reel_in_energy_within_15pct": share("reel_in_energy_err", TARGETS["reel_in_energy"]),
        "reel_in_force_within_15pct": share("reel_in_force_err", 0.15),
        "median_reel_out_correlation": finite_median([r["reel_out_correlation"] for r in rows]),
        "median_path_deg": finite_median([r["path_deg"] for r in rows]),
        "median_abs_reel_out_force_err": finite_median([abs(r["reel_out_force_err"]) for r in rows]),
        "median_abs_reel_in_force_err": finite_median([abs(r["reel_in_force_err"]) for r in rows]),
        "crashed": int(sum(r["crashed"] for r in rows)),
        "median_wall_s": float(np.median([r["wall_s"] for r in rows])),
    }


def _replay_job(job):
    path, out_dir, config, geometry = job
    return replay_file(path, out_dir, config, geometry)


def _earlier_metrics(path: pathlib.Path, model_hash: str, config: dict) -> dict | None:
    """A cycle's metrics already in a summary's folder, or None (none yet, or written before summaries
    resumed); an error if they were replayed otherwise (another model, other settings, part of the cycle):
    a folder holds one summary."""
    if not path.exists():
        return None
    m = json.loads(path.read_text())
    if "replay_config" not in m:  # written before summaries resumed (the committed results): replay it again
        return None
    differs = [what for what, ok in (("on another model", m.get("model_hash") == model_hash),
                                     ("with other replay settings", m.get("replay_config") == config),
                                     ("for part of its cycle only", m.get("whole_cycle") is True)) if not ok]
    if differs:
        raise ValueError(f"{path} was replayed {' and '.join(differs)}, not as this summary asks: give "
                         "another --out folder (a folder holds one summary), or delete the file to replay it")
    return m


def summarize(folder: str | pathlib.Path, out_dir: pathlib.Path, config: ReplayConfig = ReplayConfig(),
              geometry: V3Geometry = V3Geometry(), processes: int = 2) -> dict:
    """Replay every cycle file in `folder` (in parallel over `processes`), each one's outputs in out_dir, and
    write out_dir/summary.csv (one row a cycle), summary.json (the rows and the headline). Returns the latter.
    Resumable: a cycle whose metrics are already in out_dir, replayed on this model with these settings, is
    read back, not replayed (a stopped summary picks up where it stopped). The check is the model's hash and
    the settings: a change of the replay's code that leaves both alone (the tracker's, the metrics') is not
    seen, so after one replay into a new folder."""
    from kite_mj.flightdata import cycle_files, cycle_name

    files = cycle_files(folder)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    model_hash = V3Kite.build(geometry).model_hash
    settings = config_record(config)
    names = [cycle_name(p) for p in files]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{folder} holds more than one file of cycle {', '.join(twice)} (.csv and .csv.gz?): "
                         "keep one of each, their outputs would overwrite each other")
    metrics = {p: _earlier_metrics(metrics_path(out_dir, cycle_name(p)), model_hash, settings) for p in files}
    jobs = [(p, out_dir, config, geometry) for p in files if metrics[p] is None]
    if processes > 1 and len(jobs) > 1:
        import multiprocessing

        with multiprocessing.get_context("spawn").Pool(min(processes, len(jobs))) as pool:
            flown = pool.map(_replay_job, jobs, chunksize=1)
    else:
        flown = [_replay_job(j) for j in jobs]
    metrics.update({job[0]: m for job, m in zip(jobs, flown)})
    rows = [_row(metrics[p]) for p in files]
    lines = [",".join(SUMMARY_COLUMNS)] + [
        ",".join(f"{r[k]:.4f}" if isinstance(r[k], float) else str(r[k]) for k in SUMMARY_COLUMNS) for r in rows]
    atomic_write_text(out_dir / "summary.csv", "\n".join(lines) + "\n")
    result = {"headline": headline(rows), "targets": TARGETS, "rows": rows, "steer": config.steer,
              "guidance": config.guidance, "wind_profile": config.profile.describe(), "model_hash": model_hash,
              "model_changes": geometry_changes(geometry),
              "replayed_now": len(jobs), "read_back": len(files) - len(jobs)}
    atomic_write_text(out_dir / "summary.json", json.dumps(result, indent=1) + "\n")
    return result
