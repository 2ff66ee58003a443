"""The `kite-mj` command line: fly, plot, analyze, evolve, polar, view."""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import pathlib
import shlex
import shutil
import sys
import time

import numpy as np

DEFAULT_RUN = "runs/evolve"
# The longest flight a command takes: a flight record keeps every 4 ms step (about 190 kB of
# arrays a second of flight for one kite: 94 floats a step), so an hour is about 0.7 GB.
MAX_SECONDS = 3600.0


def _self_command() -> str:
    """kite-mj as the user can type it again here: the script as it was invoked (by path, or
    found on PATH), else the kite-mj installed beside this Python, else this Python's -m form."""
    argv0 = sys.argv[0] if sys.argv else ""
    if pathlib.Path(argv0).name == "kite-mj":
        return shlex.quote(argv0) if os.sep in argv0 else "kite-mj"
    beside = pathlib.Path(sys.executable).parent / "kite-mj"
    if beside.exists():
        found = shutil.which("kite-mj")
        if found and pathlib.Path(found).resolve() == beside.resolve():
            return "kite-mj"
        try:
            return shlex.quote(str(beside.relative_to(pathlib.Path.cwd())))
        except ValueError:
            return shlex.quote(str(beside))
    return f"{shlex.quote(sys.executable)} -m kite_mj.cli"


def _hint(*words) -> str:
    """A kite-mj command line that works as printed: every word shell-quoted."""
    return " ".join([_self_command(), *(shlex.quote(str(w)) for w in words)])


def _seconds(text: str) -> float:
    """argparse type: a duration in (0, MAX_SECONDS] s."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not 0 < value <= MAX_SECONDS:
        raise argparse.ArgumentTypeError(f"must be in (0, {MAX_SECONDS:g}] s, got {text}")
    return value


def _number(minimum: float, kind=float, above: bool = False):
    """argparse type: a number (float or int) >= minimum (> minimum if `above`)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {'an integer' if kind is int else 'a number'}, "
                                             f"got {text!r}") from None
        if not (value > minimum if above else value >= minimum) or not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be {'>' if above else '>='} {minimum:g}, got {text}")
        return value
    parse.__name__ = kind.__name__
    return parse


def _out_path(text: str, default_name: str, suffixes: tuple[str, ...], option: str = "--out") -> pathlib.Path:
    """An output file: a directory (existing, or written with a trailing /) gets `default_name` in it;
    the name must end in one of `suffixes`; missing folders are created."""
    out = pathlib.Path(text)
    if out.is_dir() or text.endswith(("/", os.sep)):
        out = out / default_name
    if out.suffix.lower() not in suffixes:
        raise ValueError(f"{option} must name a {' or '.join(suffixes)} file, got {text!r} "
                         f"(e.g. {option} {shlex.quote(str(out.with_suffix(suffixes[0])))})")
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


class _Progress:
    """A tqdm bar on stderr fed as progress(done, total, note); redrawn at most
    every 30 s when stderr is not a terminal (logs stay short)."""

    def __init__(self, label: str, initial: int = 0):
        self.label = label
        self.initial = initial  # done before this call (a resumed run): not counted in the rate and ETA
        self.bar = None
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, note: str = ""):
        from tqdm import tqdm

        if self.bar is None:
            self.bar = tqdm(total=total, initial=self.initial, desc=self.label, file=sys.stderr,
                            dynamic_ncols=True, mininterval=0.2 if sys.stderr.isatty() else 30.0)
        if note:  # before the update, which redraws: the note belongs to this `done`
            self.bar.set_postfix_str(note, refresh=False)
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.bar.close()


def _load_controller(path):
    """load_controller for the paper kite's commands: a V3 controller (scripts/evolve_v3.py) is refused with
    the command that flies it."""
    from kite_mj.controllers import V3_TASK, load_controller

    spec, genome, doc = load_controller(path)
    if doc.get("task") == V3_TASK:
        raise ValueError(f"{path} is a Kitepower V3 pumping controller, which kite-mj fly, assess and view do "
                         f"not fly: fly it with `python scripts/v3_pumping.py cycles CYCLE.csv.gz --out DIR "
                         f"--controller {path}` (CYCLE.csv.gz: a measured cycle whose start it flies, or a folder "
                         f"of them; docs/power.md, \"The V3 evolved\")")
    return spec, genome, doc


def _task(args):
    """The task of a flight: --task, else the controller's own, else figure8."""
    from kite_mj.tasks import make_task

    name, options = getattr(args, "task", None), {}
    if getattr(args, "controller", None):
        under = _load_controller(args.controller)[2].get("evolved_under", {})
        if name is None or name == under.get("task", "figure8"):
            name, options = under.get("task", "figure8"), under.get("task_options", {})
    return make_task(name or "figure8", {**options, **_task_options(getattr(args, "task_option", []))})


def _task_options(pairs: list[str], flag: str = "--task-option") -> dict:
    """--task-option KEY=VALUE pairs as task options: a number where VALUE reads as one, true/false
    as a bool, else the text (make_task checks each against its field)."""
    options = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip() or not text.strip():
            raise ValueError(f"{flag} must be KEY=VALUE, got {pair!r}")
        text = text.strip()
        if text.lower() in ("true", "false"):
            value = text.lower() == "true"
        else:
            try:
                value = int(text) if text.lstrip("+-").isdigit() else float(text)
            except ValueError:
                value = text
        options[key.strip()] = value
    return options


def _policy(args, kite, task):
    """The policy of a flight and what it is, as the task flies it (task.adapt: on the pumping
    task a figure-eight steering flies as the hand-made baseline); --steer heading: the task's
    hand-written baseline; --steer flightpath: its flight-path baseline."""
    if getattr(args, "steer", None) in ("heading", "flightpath"):
        if args.controller:
            raise ValueError(f"give --controller or --steer {args.steer}, not both")
        return task.baseline(args.steer, kite)
    policy, what = _steering(args, kite, task)
    return task.adapt(policy, what, getattr(policy, "spec", None))


def _steering(args, kite, task=None):
    from kite_mj.controllers import NetworkPolicy
    from kite_mj.rollout import NoSteering, SineSteering

    if args.controller:
        if args.steer != "none":
            raise ValueError("give --controller or --steer, not both")
        spec, genome, _ = _load_controller(args.controller)
        if task is not None and spec.n_inputs != 5 and spec.n_inputs != len(task.input_names):
            raise ValueError(f"{args.controller} has {spec.n_inputs} inputs: it was evolved for another task "
                             f"than {task.name} ({len(task.input_names)} inputs)")
        scale = None if spec.n_inputs == 5 else task.input_scale
        return NetworkPolicy(spec, genome[None, :], kite.timestep, scale), f"controller {args.controller}"
    if args.steer == "none":
        return NoSteering(), "no steering"
    kind, _, rest = args.steer.partition(":")
    parts = rest.split(":")
    if kind != "sine" or len(parts) != 2:
        raise ValueError(f"--steer must be none, sine:AMPLITUDE:PERIOD, heading or flightpath (pumping), "
                         f"got {args.steer!r}")
    try:
        amplitude, period = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--steer sine:AMPLITUDE:PERIOD needs numbers, got {args.steer!r}") from None
    return SineSteering(amplitude, period), f"sine steering {amplitude:g} x {period:g} s"


def _start(text: str | None, kite, controller: str | None = None):
    """The start pose of --start; without it, a controller's own start (evolved_under.start) when that is
    AZIMUTH,ELEVATION, else the zenith (None)."""
    from kite_mj.rollout import start_pose

    if text is None and controller:
        own = _load_controller(controller)[2].get("evolved_under", {}).get("start", "zenith")
        if own not in ("zenith", "random"):
            print(f"start: {own} (azimuth, elevation in degrees), where {controller} was evolved to start "
                  "(--start zenith to override)", file=sys.stderr)
            text = own
    if text and text != "zenith":
        try:  # two numbers (evolve's random start is no start for one flight)
            _, _ = (float(v) for v in text.split(","))
        except ValueError:
            raise ValueError(f"--start must be zenith or AZIMUTH,ELEVATION in degrees (random is evolve's "
                             f"alone), got {text!r}") from None
    return start_pose(kite, text or "zenith")  # (and its range check)


def _kite(args, task=None):
    """The kite to fly: --kite, else the controller's own if evolved for this
    task, else the task's (figure8: default; pumping: elastic lines)."""
    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite

    name = args.kite
    if name is None and getattr(args, "controller", None):
        under = _load_controller(args.controller)[2].get("evolved_under", {})
        if task is None or under.get("task", "figure8") == task.name:
            name = under.get("kite")
    if name is None and task is not None:
        name = task.kite
    geometry = kite_geometry(name or "default")
    kite = Kite.build(task.fit_geometry(geometry) if task is not None else geometry)
    if getattr(args, "controller", None):
        _warn_other_kite(args.controller, kite, name or "default", task)
    return kite


def _warn_other_kite(path: str, kite, name: str, task) -> None:
    """Say so (stderr) when a controller flies another kite, or another model, than it was evolved on."""
    doc = _load_controller(path)[2]
    under = doc.get("evolved_under", {})
    if task is not None and under.get("task", "figure8") != task.name:
        return  # flown on another task on purpose (the pumping baselines)
    own = under.get("kite", "default")
    if own != name:
        print(f"warning: {path} was evolved on the {own} kite; flying it on the {name} kite (--kite {name}) "
              f"as asked", file=sys.stderr)
    elif doc.get("model_hash") and doc["model_hash"] != kite.model_hash:
        print(f"warning: {path} was evolved on another model of the {own} kite (model hash "
              f"{doc['model_hash'][:8]}..., this one {kite.model_hash[:8]}...)", file=sys.stderr)


def cmd_fly(args) -> int:
    from kite_mj.rollout import fly
    from kite_mj.wind import parse_wind

    from kite_mj.sim import steps

    out = _out_path(args.out, "flight.npz", (".npz",))
    replacing = out.exists()
    if replacing and not args.force:
        try:
            _load_npz(str(out))
        except ValueError:
            raise ValueError(f"--out {out} exists and is not a kite-mj flight record: not overwritten "
                             "(choose another --out, or add --force)") from None
    task = _task(args)
    duration = task.default_seconds if args.duration is None else args.duration
    wind = parse_wind(args.wind, args.wander)
    kite = _kite(args, task)
    n_steps = steps(duration, kite.timestep)
    policy, what = _policy(args, kite, task)
    qpos0 = _start(args.start, kite, args.controller)
    winds = wind.trace(n_steps, kite.timestep, args.seed)[None]
    progress = _Progress(f"fly {duration:g} s")
    flight = fly(kite, policy, winds, [args.seed], qpos0=qpos0, record=True, progress=progress, task=task)
    record = dict(flight.record, wind_name=np.array(wind.name), steering=np.array(what), seed=np.array(args.seed),
                  task=np.array(task.name))
    np.savez_compressed(out, **record)
    print(f"{what}, task {task.name}, wind {wind.name}, seed {args.seed}: wrote {out}"
          + (" (it replaced the file there)" if replacing else ""))
    for line in _analysis_lines(record, getattr(task, "config", None)):
        print("  " + line)
    residual = float(record.get("ledger_residual_fraction", np.zeros(1))[0])
    if residual > 0.01:  # the energy ledger: more than 1 % of its largest term made by the model
        print(f"warning: the model made energy in this flight ({100 * residual:+.0f} % of the energy ledger's "
              "largest term): its numbers are not physical (docs/energy.md)", file=sys.stderr)
    return 0


def _analysis_lines(record: dict, config=None) -> list[str]:
    """The figure-eight analysis, and for a pumping record its power too (its references on `config`'s
    stroke and station, a PumpingConfig; None: the task's defaults)."""
    from kite_mj.analysis import analyze_record
    from kite_mj.power import analyze_power, is_pumping_record

    lines = analyze_record(record).lines()
    if is_pumping_record(record):
        import dataclasses

        from kite_mj.geometry import kite_geometry
        from kite_mj.kite import Kite
        from kite_mj.references import DEPOWERED_LIFT, PowerReference

        # the Loyd reference: the canopy (every pumping variant shares it) and the task's default lines;
        # the depower floor's reference only when the record's model is a variant whose floor is measured
        # (built at the record's first line length, the kite's own)
        flown, length = str(record.get("model_hash", "")), float(record["line_length"][0, 0])
        kites = [k for k in (Kite.build(dataclasses.replace(kite_geometry(name), line_length=length))
                             for name in DEPOWERED_LIFT) if k.model_hash == flown]
        lines += analyze_power(record, 0, PowerReference.of(kites[0] if kites else Kite.build(), config)).lines()
    from kite_mj.energy import ledger_lines

    return lines + ledger_lines(record)


def _load_npz(path: str) -> dict:
    import zipfile

    if not pathlib.Path(path).is_file():
        raise ValueError(f"no flight file {path}")
    if not zipfile.is_zipfile(path):  # an .npz is a zip archive; anything else is not a record
        raise ValueError(f"{path} is not a flight record (an .npz written by kite-mj fly)")
    try:
        with np.load(path, allow_pickle=False) as z:
            record = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path} is not a readable flight record ({err})") from None
    missing = {"positions", "flying", "timestep", "aero_force", "line_force"} - set(record)
    if missing:
        if "measured_ground_force" in record:
            raise ValueError(f"{path} is a kite-mj replay's record of a V3 cycle, which plot, analyze and render do not "
                             f"read: its figure and metrics are the .png and .json beside it (docs/v3.md)")
        raise ValueError(f"{path} is not a kite-mj flight (missing {', '.join(sorted(missing))})")
    return record


def cmd_plot(args) -> int:
    from kite_mj.plots import plot_flight, plot_log, plot_phases

    target = pathlib.Path(args.target)
    if target.is_dir():
        out = _out_path(args.out, "fitness.png", (".png", ".pdf", ".svg")) if args.out else target / "fitness.png"
        plot_log(target, out)
    else:
        record = _load_npz(args.target)
        out = (_out_path(args.out, target.with_suffix(".png").name, (".png", ".pdf", ".svg")) if args.out
               else target.with_suffix(".png"))
        plot_flight(record, out)
        from kite_mj.power import is_pumping_record

        if is_pumping_record(record):
            from kite_mj.plots import plot_pumping

            cycle = plot_pumping(record, out.with_name(out.stem + "_pumping.png"))
            print(f"wrote {cycle}")
        if args.phases:
            phases = plot_phases(record, out.with_name(out.stem + "_phases.png"), args.phases)
            print(f"wrote {phases}")
    print(f"wrote {out}")
    return 0


def cmd_analyze(args) -> int:
    for line in _analysis_lines(_load_npz(args.flight)):
        print(line)
    return 0


def cmd_assess(args) -> int:
    from kite_mj.assess import assess
    from kite_mj.wind import parse_wind

    wind = parse_wind(args.wind, args.wander)
    spec, genome, _ = _load_controller(args.controller)
    task = _task(args)
    duration = task.default_seconds if args.duration is None else args.duration
    kite = _kite(args, task)
    qpos0 = _start(args.start, kite, args.controller)
    lines = task.assessment_lines(kite, spec, genome, wind, args.traces, duration,
                                  progress=_Progress(f"assess {args.traces} flights"), qpos0=qpos0)
    start = "from the zenith" if qpos0 is None else f"from {args.start or 'its own start'}"
    print(f"{args.controller} ({task.name}) on {args.traces} fresh {wind.name} traces of {duration:g} s, {start}:")
    for line in lines:
        print("  " + line)
    return 0


def cmd_render(args) -> int:
    from kite_mj.render import SIZES, render_flight  # first, so that MuJoCo starts with offscreen OpenGL

    if args.size not in SIZES:
        raise ValueError(f"--size must be one of {', '.join(SIZES)}, got {args.size!r}")
    width, height = SIZES[args.size]
    record = _load_npz(args.flight)
    out = render_flight(record, _out_path(args.out, "flight.mp4", (".mp4", ".gif")), camera=args.camera, fps=args.fps,
                        width=width, height=height)
    print(f"wrote {out}")
    return 0


def cmd_polar(args) -> int:
    import dataclasses

    from kite_mj.plots import plot_polar
    from kite_mj.polar import Polar, polar_path

    from kite_mj.geometry import kite_geometry
    from kite_mj.kite import Kite
    from kite_mj.references import PowerReference
    from kite_mj.tasks.pumping import PumpingConfig, PumpingTask

    names = args.polar or ["polar.csv", "polar_flat_plate.csv"]
    polars = [Polar.load(polar_path(name)) for name in names]
    station = PumpingConfig()
    wind = 8.0
    pumping = Kite.build(kite_geometry(PumpingTask.kite))
    for name, polar in zip(names, polars):
        s = polar.summary()
        print(f"{pathlib.Path(polar.source).name}: section CL(0) {s['cl_0']:.3f}; CL_max {s['cl_max']:.2f} at "
              f"{s['cl_max_deg']:.0f} deg (stall); best L/D {s['ld_max']:.1f} at {s['ld_max_deg']:.0f} deg")
        kite = Kite.build(dataclasses.replace(kite_geometry("default"), polar=str(polar_path(name))))
        reference = PowerReference.of(kite, station)
        whole = reference.polar
        j = int(np.argmax(whole.cl / whole.cd))
        print(f"  the whole arched kite as the model flies it ({whole.area:.2f} m^2): best L/D "
              f"{whole.cl[j] / whole.cd[j]:.1f} at CL {whole.cl[j]:.2f} ({np.degrees(whole.alpha[j]):.0f} deg at "
              "the centre)")
        for length in (0.0, station.min_length, station.max_length):
            loyd = reference.loyd(wind, length)
            lines = "no line drag" if length == 0 else f"with four {length:.0f} m lines' drag"
            print(f"  Loyd's limit at {wind:.0f} m/s, {lines}: {loyd['power_W'] / 1e3:.2f} kW (CL {loyd['CL']:.2f}, "
                  f"L/D {loyd['lift_to_drag']:.1f}, traction {loyd['traction_force_N']:.0f} N at f = 1/3)")
        c = reference.ideal_cycle(wind)
        print(f"  the ideal pumping cycle at {wind:.0f} m/s (Luchsinger 2013; {station.min_length:.0f}-"
              f"{station.max_length:.0f} m stroke, out at {c['elevation_out_deg']:.0f} deg, in at "
              f"{c['elevation_in_deg']:.0f} deg drag only, CD {reference.depowered_drag():.3f}): "
              f"{c['cycle_power_W'] / 1e3:.2f} kW; reel-out factor {c['reel_out_factor']:.2f} at "
              f"{c['force_out_N']:.0f} N, reel-in {c['speed_in']:.1f} m/s at {c['force_in_N']:.0f} N, duty cycle "
              f"{c['duty_cycle']:.2f}, cycle efficiency {c['cycle_efficiency']:.2f}")
        if pumping.polar.source == kite.polar.source:  # the pumping kite's own depower floor, measured on this polar
            own = PowerReference.of(pumping, station)
            o = own.own_depower_cycle(wind)
            print(f"  the same with the pumping kite's own depower (it stops at CL {own.depowered_lift:.2f}, L/D "
                  f"{o['reel_in_glide_ratio']:.1f} with its lines: reeled in faster than {o['speed_in']:.1f} m/s it "
                  f"is carried over the zenith; van der Vlugt et al. 2019): {o['cycle_power_W'] / 1e3:.2f} kW; "
                  f"reel-out factor {o['reel_out_factor']:.2f} at {o['force_out_N']:.0f} N, reel-in "
                  f"{o['speed_in']:.1f} m/s at {o['force_in_N']:.0f} N at {o['elevation_in_deg']:.0f} deg, duty "
                  f"cycle {o['duty_cycle']:.2f}")
    out = plot_polar(polars, _out_path(args.out, "polar.png", (".png", ".pdf", ".svg")))
    print(f"wrote {out}")
    return 0


def cmd_grid(args) -> int:
    from kite_mj.checkpoint import CheckpointError
    from kite_mj.grid import Grid, run_grid, status_lines

    grid = Grid.load(pathlib.Path(args.grid))
    if pathlib.Path(args.out).exists() and not pathlib.Path(args.out).is_dir():
        raise ValueError(f"--out {args.out} is a file; a grid needs a directory (a new one, or the grid's own)")
    if args.status:
        given = [flag for flag, value in (("--workers", args.workers), ("--address", args.address),
                                          ("--no-ray", args.no_ray)) if value not in (None, False)]
        if given:
            raise ValueError(f"--status runs nothing; {', '.join(given)} would be ignored: give --status alone")
        for line in status_lines(grid, pathlib.Path(args.out)):
            print(line)
        return 0
    start = time.perf_counter()
    try:
        results = run_grid(grid, pathlib.Path(args.out), use_ray=not args.no_ray, address=args.address,
                           workers=args.workers)
    except CheckpointError as err:
        raise ValueError(str(err)) from None
    robust = sum(r["robust"] for r in results)
    print(f"grid {args.out}: {len(results)} runs finished, {robust} with robust figure-eights; "
          f"this call took {time.perf_counter() - start:.0f} s. Report: {_hint('report', args.out)}")
    return 0


def cmd_report(args) -> int:
    from kite_mj.report import write_report

    print(f"wrote {write_report(pathlib.Path(args.grid_dir), figures=not args.no_figures)}")
    return 0


def _same_run(directory: pathlib.Path, config, single_stage: bool) -> None:
    """Refuse (ValueError) unless the run in `directory` was started with `config` (and staged as this
    command would stage it): rerunning the command that started a run carries it on, any other is refused."""
    from kite_mj import rundir
    from kite_mj.stages import stage_configs

    staged = len(stage_configs(config)) > 1 and not single_stage
    recorded = rundir.recorded_config(directory).to_dict()
    differ = sorted(k for k, v in config.to_dict().items() if recorded.get(k) != v)
    if differ or rundir.is_staged(directory) != staged:
        what = f"its {', '.join(differ)} differ" if differ else "it was staged otherwise (--single-stage)"
        raise ValueError(f"{directory} already holds a run started with other settings ({what}): resume it with "
                         f"--resume {directory}, or choose another --out")


def cmd_evolve(args) -> int:
    from kite_mj import rundir
    from kite_mj.checkpoint import CheckpointError
    from kite_mj.evolve import EvolutionConfig
    from kite_mj.stages import StagedRun, describe

    overrides = {f.name: getattr(args, f.name) for f in dataclasses.fields(EvolutionConfig)
                 if getattr(args, f.name, None) is not None}
    if args.resume:
        extra = set(overrides) - {"generations", "champion_traces"}
        if extra or args.config or args.single_stage:
            raise ValueError(f"--resume takes its settings from the run (but --generations and --champion-traces); "
                             f"drop {', '.join(sorted(extra)) or ('--config' if args.config else '--single-stage')}")
        try:
            run = rundir.open_run(pathlib.Path(args.resume), args.threads, overrides.get("generations"),
                                  overrides.get("champion_traces"))
        except CheckpointError as err:
            raise ValueError(str(err)) from None
        if isinstance(run, StagedRun):
            k, n = run.current(), len(run.configs)
            print(f"resuming {args.resume} at stage {k} of {n}" if k <= n else
                  f"{args.resume}: all {n} stages have finished")
        else:
            print(f"resuming {args.resume} at generation {run.generation} of {run.config.generations}")
    else:
        base = EvolutionConfig.from_toml(pathlib.Path(args.config)).to_dict() if args.config else {}
        if "task" in overrides and overrides["task"] != base.get("task", "figure8"):
            task_defaults = ("kite", "fitness", "trial_seconds", "champion_traces")
            base = {k: v for k, v in base.items() if k not in task_defaults}
        config = EvolutionConfig.from_dict({**base, **overrides}, source="options")
        if not args.force and rundir.holds_run(pathlib.Path(args.out)):
            _same_run(pathlib.Path(args.out), config, args.single_stage)  # or a clear error
            print(f"{args.out} holds this run, started before with the same settings: resuming it "
                  f"(as --resume {args.out})")
            return cmd_evolve(argparse.Namespace(**{**vars(args), "resume": args.out, "config": None,
                                                    "single_stage": False, **{name: None for name in overrides}}))
        rundir.check_new(pathlib.Path(args.out), args.force)
        from kite_mj.geometry import kite_geometry

        timestep = kite_geometry(config.kite).timestep
        if round(config.trial_seconds / timestep) < 1:  # before anything is written: a run of no steps
            raise ValueError(f"trial_seconds {config.trial_seconds:g} is shorter than one step ({timestep:g} s): "
                             f"give at least {timestep:g}")
        about = (f"task {config.task}, {config.controller}, population {config.population}, "
                 f"{config.generations} generations of {config.trial_seconds:g} s trials, wind {config.wind}, "
                 f"seed {config.seed}")
        run = rundir.create(config, pathlib.Path(args.out), args.threads, args.single_stage)
        if isinstance(run, StagedRun):
            print(f"evolving into {args.out}: {about}; the {config.task} task evolves in {len(run.configs)} "
                  f"stages (--single-stage: the first only):\n{describe(run.configs)}")
        else:
            print(f"evolving into {args.out}: {about}")
            if config.optimizer != "ga" and config.task_model.further_stages and not args.single_stage:
                print(f"note: a {config.optimizer} run is one stage (kite_mj/stages.py); the {config.task} task's "
                      "later stages do not apply (give their task options in the config to have them from the start)")
    staged, evo = (run, None) if isinstance(run, StagedRun) else (None, run)
    final = staged.configs[-1] if staged else evo.config
    unit = "W" if final.fitness == "power" else "N"
    bars = []  # (bar, the generation it started at), one per stage run

    def announce(k, stage_evo):
        if staged is not None:
            print(f"stage {k} of {len(staged.configs)}: {stage_evo.dir}, generation {stage_evo.generation} "
                  f"of {stage_evo.config.generations}")
        bars.append((_Progress(f"evolve stage {k}" if staged else "evolve", initial=stage_evo.generation),
                     stage_evo.generation))
        timing.clear()

    timing = []  # wall seconds of this call's generations: the measured rate

    def progress(row, total):
        bars[-1][0](row["generation"], total, f"best {row['best']:.0f} {unit} mean {row['mean']:.0f} {unit}")
        timing.append(float(row.get("wall_seconds", 0.0)))
        left = total - row["generation"]
        if left > 0 and len(timing) in (2, 21):  # the first generation includes numba's compilation
            each = sum(timing[1:]) / (len(timing) - 1)
            crashed, trials = row.get("crashes", 0), row.get("trials", 0)
            caveat = (f"; {crashed} of {trials} trials crashed early, and generations that fly longer take longer"
                      if trials and crashed > trials / 2 else "")
            from tqdm import tqdm

            first = len(timing) == 2  # a first estimate: the early generations' trials often crash and end sooner
            again = "; measured again after 19 more generations" if first and left >= 19 else ""
            tqdm.write(f"{'a first estimate, ' if first else ''}measured {each:.1f} s a generation over "
                       f"{len(timing) - 1}: about {each * left / 60:.0f} min for the {left} left at that rate (it "
                       f"depends on the cores free{caveat}){again}", file=sys.stderr)

    start = time.perf_counter()
    # measured with an empty numba cache (population 4, 1 s trials, a busy 2-core machine): the first
    # generation 30.8 s, the second 0.08 s
    print("the first generation includes numba compiling the simulation's kernels (30-40 s on a first run, "
          "cached after)", file=sys.stderr)
    try:
        if staged is None:
            announce(1, evo)
            summary = evo.run(progress)
            ran, champion = f"{evo.generation - bars[0][1]} generations", evo.dir / rundir.CHAMPION
        else:
            summary = staged.run(progress, announce)
            ran, champion = f"{len(bars)} stage(s)", staged.dir / rundir.CHAMPION
    except KeyboardInterrupt:
        where = staged.dir if staged else evo.dir
        print(f"\ninterrupted: the last generation is checkpointed; continue with: {_hint('evolve', '--resume', where)}",
              file=sys.stderr)
        return 130
    print(f"{ran} in {time.perf_counter() - start:.0f} s; champion: population member {summary['index']}, mean "
          f"fitness {summary['mean_fitness']:.1f} {unit}, crashed on {summary['crashes']} of {summary['traces']} "
          f"fresh traces -> {champion}")
    print(f"fly it: {_hint('fly', '--controller', champion, '--out', 'flight.npz')}")
    return 0


def cmd_view(args) -> int:
    import os

    if getattr(args, "controller", None):
        _load_controller(args.controller)  # a wrong file is said first: no screen would not help it
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ValueError("the viewer needs a screen (no DISPLAY is set); "
                         "kite-mj fly, then kite-mj render, writes an offscreen MP4 video instead")
    import mujoco
    import mujoco.viewer

    from kite_mj.rollout import ClosedLoop
    from kite_mj.sim import KiteSim, sensor_noise, steps
    from kite_mj.wind import parse_wind

    task = _task(args)
    kite = _kite(args, task)
    policy, _ = _policy(args, kite, task)
    args.duration = task.default_seconds if args.duration is None else args.duration
    wind = parse_wind(args.wind, args.wander)
    n_steps = steps(args.duration, kite.timestep)
    trace = wind.trace(n_steps, kite.timestep, args.seed)
    # The scene (ground, sky, light) around the kite when the kite is that of kite.xml, which
    # the scene includes (adding no joint, tendon or sensor, so the kite's ids hold in it).
    # The viewer shows a copy of the simulated state; KiteSim flies the kite.
    from kite_mj.mjcf import KITE_XML, SCENE_XML

    same = kite.xml == KITE_XML.read_text()
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML)) if same else kite.model
    data = mujoco.MjData(model)
    sim = KiteSim(kite, 1, nthread=1)
    sim.start(kite.zenith_key[None])
    policy.reset(1)
    run = task.start(sim)
    loop = ClosedLoop(sim, run, policy, sensor_noise(args.seed, n_steps)[:, None], trace[:, None])
    viewer = mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
    viewer.cam.lookat[:] = (8.0, 0.0, 14.0)  # from behind the bar, the whole wind window in view
    viewer.cam.distance, viewer.cam.azimuth, viewer.cam.elevation = 42.0, 0.0, -8.0
    flown = 0
    try:
        for step in range(n_steps):
            if not viewer.is_running() or not sim.flying[0]:
                break
            tick = time.perf_counter()
            loop.step(step)
            sim.advance()
            data.qpos[:], data.qvel[:] = sim.qpos[0], sim.qvel[0]
            model.tendon_range[:] = sim.tendon_range[0]
            mujoco.mj_forward(model, data)
            viewer.sync()
            flown = step + 1
            time.sleep(max(0.0, kite.timestep - (time.perf_counter() - tick)))
    finally:
        viewer.close()
    print(f"viewed {flown * kite.timestep:.1f} s of flight")
    # MuJoCo's viewer thread can crash in interpreter teardown under software OpenGL
    # (measured under Xvfb with Mesa: 3 of 4 exits segfaulted after a clean close, 0 of 4
    # with this). The flight is over and nothing is left to write: leave at once.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _wind_help() -> str:
    from kite_mj.wind import NAMED_PHASES, PRESETS

    return (f"{', '.join([*PRESETS, *NAMED_PHASES])}, phases like constant:40,storm:40,constant, or a CSV of "
            "time,speed[,direction_deg]")


def _add_flight_options(p):
    from kite_mj.geometry import KITES

    p.add_argument("--steer", default="none", help="none, sine:AMPLITUDE:PERIOD (command units, s), heading or "
                   "flightpath (the pumping task's hand-written baselines, kite_mj.baselines)")
    p.add_argument("--controller", help="a controller JSON, or a run directory (its champion.json)")
    p.add_argument("--wind", default="gusty", help=_wind_help() + " (default gusty)")
    p.add_argument("--wander", type=_number(0.0), default=0.0,
                   help="lateral wind direction wander, std in degrees (gust presets only)")
    p.add_argument("--seed", type=_number(0, int), default=1, help="seed of the wind trace and the sensor noise")
    p.add_argument("--duration", type=_seconds, help="seconds (default: the task's, figure8 42 as the paper, "
                   f"pumping 180; at most {MAX_SECONDS:g})")
    p.add_argument("--kite", help=f"a kite variant: {', '.join(KITES)} (default: the controller's own, "
                   "else the task's)")
    p.add_argument("--task", choices=("figure8", "pumping"), help="default: the controller's own, else figure8")


class _UsageError(Exception):
    """A bad command line, said in one line (argparse prints its whole usage and exits)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(f"{self.prog}: error: {message} (see {self.prog} --help)")


def _v3_geometry(pairs: list[str]):
    """The V3 model with --v3-option KEY=VALUE overrides of its numeric fields (V3Geometry checks the values)."""
    import dataclasses

    from kite_mj.v3 import V3Geometry

    kinds = {f.name: float if f.type in ("float", float) else int
             for f in dataclasses.fields(V3Geometry) if f.type in ("float", "int", float, int)}
    options = _task_options(pairs, "--v3-option")
    for key, value in options.items():
        if key not in kinds:
            raise ValueError(f"--v3-option {key}: not a numeric field of the V3 model; allowed: "
                             f"{', '.join(sorted(kinds))}")
        whole = kinds[key] is int
        if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                or (whole and value != int(value))):
            raise ValueError(f"--v3-option {key}={value}: the value must be {'an integer' if whole else 'a finite number'}")
        if whole:
            options[key] = int(value)  # (V3Geometry itself makes an int given for a float a float)
    return V3Geometry(**options)


def cmd_replay(args) -> int:
    """kite-mj replay: fly measured V3 pumping cycles (kite_mj.replay); issue 19."""
    from kite_mj.replay import ReplayConfig, replay_file, summarize
    from kite_mj.windprofile import WindProfile

    config = ReplayConfig(steer=args.steer, guidance=args.guidance,
                          profile=WindProfile(source=args.wind, smoothing=args.wind_smoothing))
    if args.wind_smoothing is not None and args.wind not in ("airspeed", "6m"):
        raise ValueError(f"--wind-smoothing applies to --wind airspeed and 6m; --wind {args.wind} is one wind a cycle")
    geometry = _v3_geometry(args.v3_option)
    out = pathlib.Path(args.out)
    if args.summary:
        result = summarize(args.summary, out, config, geometry, processes=args.processes)
        for key, value in result["headline"].items():
            print(f"{key}: {value:.3f}" if isinstance(value, float) else f"{key}: {value}")
        print(f"wrote {out / 'summary.csv'} and the cycles' records, figures and metrics ({result['replayed_now']} "
              f"replayed now, {result['read_back']} read back from an earlier run into {out})")
        return 0
    if not args.cycle:
        raise ValueError("give a cycle file (CYCLE.csv or CYCLE.csv.gz) or --summary DIR")
    from kite_mj.flightdata import load_cycle

    print(f"replaying {load_cycle(args.cycle).name}: wind {args.wind}, steering {args.steer}, guidance {args.guidance}, "
          f"the V3 model{' with ' + ', '.join(args.v3_option) if args.v3_option else ''}")
    m = replay_file(args.cycle, out, config, geometry)
    for phase, e in m["phases"].items():
        print(f"{phase:15s} force {e['force_mean_sim_N']:7.0f} N (measured {e['force_mean_measured_N']:7.0f}, "
              f"{e['force_mean_rel_error']:+.1%}), energy {e['energy_rel_error']:+.1%}, "
              f"r {e['force_correlation']:+.2f}, path {e['path_distance_mean_deg']:.1f} deg")
    print("(per phase, simulated against measured: r the tether force's correlation, path the mean angular "
          "distance from the measured path; docs/v3.md, \"Metrics\")")
    print(f"flown {m['seconds_flown']:.1f} of {m['duration_s']:.1f} s in {m['wall_seconds']:.1f} s"
          f"{', CRASHED' if m['crashed'] else ''}{', DIVERGED' if m['diverged'] else ''}; wrote {out}/")
    return 0


def parser() -> argparse.ArgumentParser:
    from kite_mj.geometry import KITES

    top = _Parser(prog="kite-mj", description="Fly and evolve controllers for a MuJoCo kite.")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("fly", help="fly one kite and write its record as NPZ")
    _add_flight_options(p)
    p.add_argument("--start", help="zenith or AZIMUTH,ELEVATION in degrees (default: the controller's own "
                   "start if it was evolved from one such place, else the zenith)")
    p.add_argument("--task-option", action="append", default=[], metavar="KEY=VALUE",
                   help="a pumping-task setting (a PumpingConfig field), over the controller's own; repeatable. "
                   "The field station: --task-option reel_out_law=force --task-option retraction_reference_wind=8")
    p.add_argument("--out", default="flight.npz", help="an .npz path (a directory gets flight.npz in it)")
    p.add_argument("--force", action="store_true", help="overwrite --out even if it is not a flight record")
    p.set_defaults(func=cmd_fly)

    p = sub.add_parser("plot", help="plot a flight NPZ, or a run directory's fitness per generation")
    p.add_argument("target")
    p.add_argument("--out", help="PNG path (default beside the input)")
    p.add_argument("--phases", type=_number(0.0, above=True),
                   help="also draw the path in stretches of this many seconds (Fig. 5; at most 12 of them)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("analyze", help="figure-eight analysis of a flight NPZ")
    p.add_argument("flight")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("assess", help="fly a controller on many fresh wind traces: crash rate, cycles, force")
    p.add_argument("--controller", required=True, help="a controller JSON, or a run directory (its champion.json)")
    p.add_argument("--wind", default="gusty", help="as for fly")
    p.add_argument("--wander", type=_number(0.0), default=0.0,
                   help="lateral wind direction wander, std in degrees (gust presets only)")
    p.add_argument("--traces", type=_number(1, int), default=20,
                   help="fresh wind traces, one flight each (default 20; the seeds are the task's test seeds, "
                   "kept apart from every seed evolution draws)")
    p.add_argument("--duration", type=_seconds, help="seconds per flight (default: the task's, 42 or 180)")
    p.add_argument("--kite", help=f"a kite variant: {', '.join(KITES)} (default: the controller's own, "
                   "else the task's)")
    p.add_argument("--start", help="zenith or AZIMUTH,ELEVATION in degrees, every flight (default: the "
                   "controller's own start if it was evolved from one such place, else the zenith)")
    p.set_defaults(func=cmd_assess)

    p = sub.add_parser("render", help="render a flight NPZ offscreen to an MP4 video (or a GIF)")
    p.add_argument("flight")
    p.add_argument("--out", default="flight.mp4", help="an .mp4 (default flight.mp4) or .gif path")
    p.add_argument("--camera", default="bar", help="a camera of models/scene.xml: bar (default) or side")
    p.add_argument("--fps", type=_number(0.0, above=True), default=25.0)
    p.add_argument("--size", default="480p", help="480p (640x480, default) or 720p (1280x720)")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("polar", help="plot the lift and drag polar (the paper's Fig. 3)")
    p.add_argument("--polar", action="append",
                   help="a polar CSV, a file in models/ or a path; repeat to compare "
                        "(default: polar.csv and polar_flat_plate.csv)")
    p.add_argument("--out", default="polar.png")
    p.set_defaults(func=cmd_polar)

    p = sub.add_parser("evolve", help="evolve controllers with the microbial GA (or CMA-ES)")
    p.add_argument("--config", help="a TOML file of the settings below (options override it)")
    p.add_argument("--out", default=DEFAULT_RUN, help=f"run directory (default {DEFAULT_RUN})")
    p.add_argument("--resume", metavar="RUNDIR", help="continue a run from its checkpoint")
    p.add_argument("--task", choices=("figure8", "pumping"),
                   help="figure8 (default, the paper's) or pumping (winch, depower; 180 s trials, power fitness)")
    p.add_argument("--controller", choices=("dtrnn", "ctrnn"),
                   help="the network: dtrnn (default, the paper's discrete-time one) or ctrnn")
    p.add_argument("--fitness", choices=("line", "total", "power"),
                   help="figure8: line (default) or total; pumping: power")
    p.add_argument("--wind", help="the training wind: " + _wind_help() + " (default gusty)")
    p.add_argument("--seed", type=_number(0, int), help="the run's seed: genomes, tournaments, traces (default 1)")
    p.add_argument("--population", type=int, help="genomes (default 20, the paper's)")
    p.add_argument("--generations", type=int, help="generations, P/2 tournaments each for the GA (default 200)")
    p.add_argument("--trial-seconds", dest="trial_seconds", type=_seconds,
                   help="seconds per trial (default: the task's, figure8 42, pumping 180)")
    p.add_argument("--mutation", type=float, help="MUT: mutation size, a share of each gene's range (default 0.05)")
    p.add_argument("--recombination", type=float, help="REC: probability a loser gene is copied")
    p.add_argument("--deme", type=int, help="a tournament's pairs within this many places on the population's "
                   "ring (default 0: anywhere)")
    p.add_argument("--mode", choices=("batch", "sequential"),
                   help="batch (default: a generation's P/2 tournaments flown at once) or sequential (one "
                   "tournament at a time, the next drawn after the last was settled: the faithful reference)")
    p.add_argument("--trials-per-tournament", dest="trials_per_tournament", type=int,
                   help="wind traces each pair of a tournament flies (default 1)")
    p.add_argument("--champion-traces", dest="champion_traces", type=int,
                   help="fresh traces the final population is re-flown on to choose the champion (default: the "
                   "task's, figure8 10, pumping 30); with --resume of a finished run it re-chooses")
    p.add_argument("--centre-crossing", dest="centre_crossing", action="store_const", const=True,
                   help="ctrnn only: start the first genomes at the centre-crossing condition")
    p.add_argument("--start", help="zenith (default), random, or AZIMUTH,ELEVATION in degrees")
    p.add_argument("--kite", help="a kite variant: default or flat-plate")
    p.add_argument("--optimizer", choices=("ga", "cmaes"), help="the microbial GA (default, the paper's) or CMA-ES")
    p.add_argument("--cma-sigma", dest="cma_sigma", type=float, help="CMA-ES initial step size in gene units")
    p.add_argument("--cma-protocol", dest="cma_protocol", choices=("shared", "fair"),
                   help="CMA-ES: shared (default; the first study's: one trace a generation) or fair (pairs on "
                   "their own traces as the GA's, the distribution mean a champion candidate)")
    p.add_argument("--init-from", dest="init_from", metavar="PATH",
                   help="start from this run directory's population (or a population file) instead of a random one")
    p.add_argument("--init-spread", dest="init_spread", type=float,
                   help="the first genomes' genes uniform in +-this share of their range (default 1: all of it); "
                   "small with a guided pumping task (guide): near-copies of the baseline")
    p.add_argument("--fixed-traces", dest="fixed_traces", action="store_const", const=True,
                   help="every generation flies the same --trials-per-tournament traces (common random numbers)")
    p.add_argument("--single-stage", dest="single_stage", action="store_true",
                   help="run the first stage only of a task that evolves in stages (pumping: 200 generations "
                   "without the second stage's crash cost; kite_mj/stages.py)")
    p.add_argument("--threads", type=_number(0, int), default=0,
                   help="batch threads (0: all cores); results do not depend on it")
    p.add_argument("--force", action="store_true",
                   help="write the run into an --out folder that holds other files (files of a run's names are replaced)")
    p.set_defaults(func=cmd_evolve)

    p = sub.add_parser("grid", help="run an experiment grid (conditions x seeds) on Ray; resumable")
    p.add_argument("grid", help="a GRID.toml (kite_mj/grid.py describes it)")
    p.add_argument("--out", required=True, help="the grid directory: DIR/<condition>/seed<S>/ per run")
    p.add_argument("--address", help="an existing Ray cluster (auto, or ray://HOST:PORT); default: a local "
                   "instance on 127.0.0.1 with one run per core")
    p.add_argument("--no-ray", action="store_true", help="run the cells one after another in this process")
    p.add_argument("--workers", type=int, help="the local instance's runs at once (default: one per core; more "
                   "lets the last runs finish together)")
    p.add_argument("--status", action="store_true", help="only say how far each condition is; run nothing")
    p.set_defaults(func=cmd_grid)

    p = sub.add_parser("report", help="write a grid's REPORT.md and figures from its run directories")
    p.add_argument("grid_dir")
    p.add_argument("--no-figures", action="store_true", help="skip Figs. 3-5 (which re-fly the best champion)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("view", help="watch a flight in the MuJoCo viewer (needs a screen)")
    _add_flight_options(p)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("replay", help="fly a measured Kitepower V3 pumping cycle (docs/v3.md)")
    p.add_argument("cycle", nargs="?", help="a cycle file, CYCLE.csv or CYCLE.csv.gz (the flight data's format)")
    p.add_argument("--summary", metavar="DIR", help="replay every cycle file in DIR and write one table (resumable: "
                   "cycles already replayed in --out on this model with these settings are read back)")
    p.add_argument("--out", default="replay", help="output directory (default: replay)")
    p.add_argument("--steer", choices=("track", "measured"), default="track",
                   help="track: steer closed loop on the measured path (default); measured: open loop")
    p.add_argument("--guidance", choices=("point", "los", "retraction"), default="point",
                   help="the tracker's wanted course: point (towards the measured kite 1 s ahead, default), los "
                   "(line of sight: the measured course plus a cross-track correction) or retraction (los over "
                   "the measured transition-out and reel-in, point elsewhere)")
    p.add_argument("--wind", choices=("kite", "airspeed", "6m", "kite-profile"), default="kite",
                   help="wind at the kite: kite (one wind per cycle from its airspeed and velocity over the "
                   "reel-out, carried over heights by the cited log profile; default), airspeed (reconstructed "
                   "per sample from them: gusts), 6m (the ground anemometer with the cited log profile) or "
                   "kite-profile (the cycle's own wind profile, measured by the kite in bands of height)")
    p.add_argument("--wind-smoothing", type=float, metavar="SECONDS",
                   help="running mean of the airspeed or 6m wind (default 2 s for airspeed, 30 s for 6m)")
    p.add_argument("--processes", type=int, default=2, help="parallel replays with --summary (default 2)")
    p.add_argument("--v3-option", action="append", default=[], metavar="KEY=VALUE",
                   help="a V3 model setting (a numeric V3Geometry field, kite_mj/v3.py) over the default's; "
                   "repeatable, e.g. --v3-option depowered_drag_area=2 (another model: its own model hash)")
    p.set_defaults(func=cmd_replay)
    top.commands = sub.choices  # name -> its parser: main names the subcommand an unknown option was given to
    return top


def main(argv=None) -> int:
    try:
        top = parser()
        args, unknown = top.parse_known_args(argv)
        if unknown:
            top.commands[args.command].error(f"unrecognized arguments: {' '.join(unknown)}")
    except _UsageError as err:
        print(err, file=sys.stderr)
        return 2
    if args.command == "render":
        import kite_mj.render  # noqa: F401  before anything imports mujoco
    try:
        return args.func(args)
    except ValueError as err:
        print(f"kite-mj {args.command}: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that stopped early (e.g. head)
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:  # Ctrl-C (kite-mj evolve catches its own, to say how to continue)
        print(f"\nkite-mj {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"kite-mj {args.command}: error: not enough memory for this; ask for fewer --traces or a shorter "
              "--duration", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
