import math
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from kite_mj.cli import main

from kite_mj.energy import TERMS  # noqa: E402

FLIGHT_KEYS = {"time", "positions", "velocities", "alpha", "slice_force", "aero_force", "line_force", "tensions",
               "wind", "command", "motor", "readings", "flying", "crashed", "diverged", "crash_time", "timestep",
               "model_hash", "wind_name", "steering", "seed", "steps_asked", "task"}
PUMPING_KEYS = {"line_length", "reel_speed", "phase", "steer", "depower", "winch_tension", "power", "winch_power",
                "actuator_power"}


def test_fly_writes_the_documented_record_then_plot_and_analyze_read_it(tmp_path, capsys):
    out = tmp_path / "f.npz"
    assert main(["fly", "--steer", "sine:0.2:8", "--wind", "constant", "--duration", "3", "--out", str(out)]) == 0
    with np.load(out) as z:
        assert {k for k in z.files if not k.startswith("ledger_")} == FLIGHT_KEYS
        assert {f"ledger_{t}" for t in TERMS} <= set(z.files)
        assert z["positions"].shape == (750, 1, 10, 3) and z["alpha"].shape == (750, 1, 4)
    assert main(["analyze", str(out)]) == 0
    assert "figure-eight cycles" in capsys.readouterr().out
    assert main(["plot", str(out), "--phases", "1"]) == 0
    assert (tmp_path / "f.png").stat().st_size > 10_000
    assert (tmp_path / "f_phases.png").stat().st_size > 10_000


def test_pumping_evolve_fly_analyze_plot_assess(tmp_path, capsys):
    run = tmp_path / "pump"
    assert main(["evolve", "--task", "pumping", "--out", str(run), "--population", "4", "--generations", "1",
                 "--trial-seconds", "2", "--champion-traces", "1", "--single-stage"]) == 0
    import json

    info = json.loads((run / "run.json").read_text())
    assert info["config"]["task"] == "pumping" and info["config"]["kite"] == "pumping-implicit"
    assert info["config"]["fitness"] == "power" and info["task_config"]["outputs"] == 2
    out = tmp_path / "p.npz"
    assert main(["fly", "--controller", str(run / "champion.json"), "--duration", "3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "task pumping" in text and "net power" in text and "Loyd" in text
    with np.load(out) as z:
        assert {k for k in z.files if not k.startswith("ledger_")} == FLIGHT_KEYS | PUMPING_KEYS
        assert {f"ledger_{t}" for t in TERMS} <= set(z.files) and str(z["task"]) == "pumping"
    assert main(["plot", str(out)]) == 0 and (tmp_path / "p_pumping.png").stat().st_size > 10_000
    assert main(["assess", "--controller", str(run / "champion.json"), "--traces", "2", "--duration", "2"]) == 0
    assert "positive, no crash" in capsys.readouterr().out
    # the shipped figure-eight champion on the pumping task is the baseline
    assert main(["fly", "--task", "pumping", "--controller", "models/controllers/dtrnn_seed2.json".replace(
        "models", str(pathlib.Path(__file__).resolve().parent.parent / "models")), "--duration", "2",
                 "--out", str(tmp_path / "b.npz")]) == 0
    assert "pumping baseline" in capsys.readouterr().out
    assert main(["fly", "--task", "pumping", "--steer", "heading", "--duration", "2",
                 "--out", str(tmp_path / "h.npz")]) == 0
    assert "heading baseline" in capsys.readouterr().out
    assert main(["fly", "--task", "pumping", "--steer", "flightpath", "--duration", "2",
                 "--out", str(tmp_path / "fp.npz")]) == 0
    text = capsys.readouterr().out
    assert "flight-path baseline" in text and "Luchsinger 2013" in text
    assert "with this kite's own depower" in text  # the task's kite: its depower floor is measured
    assert main(["fly", "--task", "pumping", "--kite", "pumping-inboard", "--steer", "flightpath", "--duration", "1",
                 "--out", str(tmp_path / "in.npz")]) == 0
    assert "own depower" not in capsys.readouterr().out  # the inboard kite's is not
    assert main(["fly", "--steer", "heading", "--duration", "1", "--out", str(tmp_path / "h8.npz")]) == 2
    assert "--task pumping" in capsys.readouterr().err
    # a pumping controller cannot fly the figure-eight task
    assert main(["fly", "--task", "figure8", "--controller", str(run / "champion.json"), "--duration", "1",
                 "--out", str(tmp_path / "x.npz")]) == 2
    assert "another task" in capsys.readouterr().err


def test_evolve_then_resume_then_fly_the_champion(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["evolve", "--out", str(run), "--population", "4", "--generations", "1", "--trial-seconds", "0.5",
            "--champion-traces", "1"]
    assert main(args) == 0
    assert main(["evolve", "--resume", str(run), "--generations", "2"]) == 0
    log = (run / "log.csv").read_text().splitlines()
    assert len(log) == 3
    capsys.readouterr()
    assert main(["evolve", "--resume", str(run), "--champion-traces", "2"]) == 0  # re-choose, no generation more
    assert "0 generations" in (out := capsys.readouterr().out) and "of 2 fresh traces" in out
    assert len((run / "log.csv").read_text().splitlines()) == 3
    assert main(["plot", str(run)]) == 0 and (run / "fitness.png").exists()
    assert main(["fly", "--controller", str(run / "champion.json"), "--duration", "1", "--out",
                 str(tmp_path / "c.npz")]) == 0


def test_the_command_that_started_a_run_carries_it_on(tmp_path, capsys, monkeypatch):
    """Rerunning the command that started a run resumes it (the README's main command, run again after a
    stop, picks up where it stopped); a command with other settings is refused and the run kept."""
    from kite_mj.evolve import Evolution

    run = tmp_path / "run"
    args = ["evolve", "--out", str(run), "--population", "4", "--generations", "2", "--trial-seconds", "0.5",
            "--champion-traces", "1"]
    save = Evolution.save

    def save_then_stop(self):  # Ctrl-C just after generation 1's checkpoint
        save(self)
        if self.generation == 1:
            raise KeyboardInterrupt

    monkeypatch.setattr(Evolution, "save", save_then_stop)
    assert main(args) == 130
    monkeypatch.undo()
    assert len((run / "log.csv").read_text().splitlines()) == 2 and not (run / "champion.json").exists()
    capsys.readouterr()
    assert main(args) == 0
    assert "holds this run" in capsys.readouterr().out
    assert len((run / "log.csv").read_text().splitlines()) == 3 and (run / "champion.json").exists()
    assert main(args + ["--seed", "2"]) == 2
    assert "started with other settings (its seed differ" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["fly", "--steer", "zigzag"], "--steer must be none, sine"),
    (["fly", "--steer", "sine:0.9:5"], "amplitude must be in"),
    (["fly", "--wind", "tornado"], "unknown wind 'tornado'"),
    (["fly", "--duration", "-1"], "argument --duration: must be in (0, 3600] s, got -1"),
    (["fly", "--duration", "inf"], "argument --duration: must be in (0, 3600] s, got inf"),
    (["fly", "--duration", "1e12"], "must be in (0, 3600] s, got 1e12"),
    (["assess", "--controller", "c.json", "--duration", "inf"], "must be in (0, 3600] s"),
    (["evolve", "--threads", "-3"], "argument --threads: must be >= 0, got -3"),
    (["evolve", "--trial-seconds", "0.001", "--out", "r"], "shorter than one step (0.004 s)"),
    (["evolve", "--out", "notes.txt"], "--out notes.txt is a file"),
    (["grid", "g.toml", "--out", "notes.txt"], "--out notes.txt is a file"),
    (["grid", "escape.toml", "--out", "g", "--no-ray"], "name '../escape' must be letters"),
    (["grid", "g.toml", "--out", "g", "--address", "127.0.0.1:1"], "nothing answers at --address 127.0.0.1:1"),
    (["grid", "g.toml", "--out", "g", "--address", "nowhere"], "--address must be auto, HOST:PORT"),
    (["fly", "--controller", "under.json"], "evolved_under must be a table"),
    (["fly", "--wind", "w.csv", "--wander", "20"], "--wander 20 applies to the gust presets"),
    (["fly", "--wind", "short_row.csv"], "data row 2 has 2 values, the first 3"),
    (["fly", "--out", "myflight"], "--out must name a .npz file, got 'myflight'"),
    (["fly", "--out", "notes.npz"], "exists and is not a kite-mj flight record: not overwritten"),
    (["plot", "f.npz", "--phases", "0"], "argument --phases: must be > 0, got 0"),
    (["plot", "f.npz", "--phases", "0.01"], "at most 12: give at least"),
    (["plot", "f.npz", "--out", "f.txt"], "--out must name a .png or .pdf or .svg file"),
    (["fly", "--dureation", "3"], "kite-mj fly: error: unrecognized arguments: --dureation 3 (see kite-mj fly --help)"),
    (["fly", "--seed", "-1"], "argument --seed: must be >= 0, got -1"),
    (["fly", "--controller", "missing.json"], "cannot read controller"),
    (["fly", "--start", "10"], "--start must be zenith or AZIMUTH,ELEVATION in degrees (random is evolve's alone), "
                               "got '10'"),
    (["fly", "--start", "random"], "--start must be zenith or AZIMUTH,ELEVATION in degrees (random is evolve's "
                                   "alone), got 'random'"),
    (["assess", "--controller", "c.json", "--start", "10"], "--start must be zenith or AZIMUTH,ELEVATION"),
    (["analyze", "missing.npz"], "no flight file missing.npz"),
    (["analyze", "notes.txt"], "notes.txt is not a flight record"),
    (["render", "notes.txt"], "notes.txt is not a flight record"),
    (["render", "notes.txt", "--size", "4k"], "--size must be one of 480p, 720p"),
    (["grid", "missing.toml", "--out", "g"], "cannot read grid missing.toml"),
    (["report", "nowhere"], "not a grid directory"),
    (["evolve", "--optimizer", "cmaes", "--mode", "sequential"], "mode must be batch"),
    (["fly", "--kite", "box"], "unknown kite 'box'"),
    (["evolve", "--population", "5"], "population must be an even number"),
    (["evolve", "--config", "missing.toml"], "cannot read config"),
    (["evolve", "--resume", "nowhere"], "not a run directory"),
    (["evolve", "--resume", "x", "--seed", "3"], "--resume takes its settings from the run"),
    (["view"], "the viewer needs a screen"),
])
def test_bad_input_is_one_clear_line(argv, message, capsys, tmp_path, monkeypatch, small_flight):
    import json

    from kite_mj.controllers import NetworkSpec, save_controller

    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("not a flight\n")
    (tmp_path / "notes.npz").write_text("the user's own file\n")
    shutil.copy(small_flight, tmp_path / "f.npz")
    spec = NetworkSpec()
    save_controller(tmp_path / "c.json", spec, np.zeros(spec.genome_size))
    doc = json.loads((tmp_path / "c.json").read_text())
    (tmp_path / "under.json").write_text(json.dumps({**doc, "evolved_under": "flat-plate"}))
    (tmp_path / "g.toml").write_text("seeds = [1]\n[base]\ngenerations = 1\n[conditions.a]\n")
    (tmp_path / "escape.toml").write_text('seeds = [1]\n[conditions."../escape"]\n')
    (tmp_path / "w.csv").write_text("time,speed,direction\n0,8,0\n100,8,10\n")
    (tmp_path / "short_row.csv").write_text("time,speed,direction\n0,8,0\n100,8\n")
    monkeypatch.delenv("DISPLAY", raising=False)  # so that `view` has no screen here
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "notes.npz").read_text() == "the user's own file\n"
    assert not (tmp_path / "r").exists()  # a refused run leaves no directory behind


@pytest.fixture(scope="module")
def small_flight(tmp_path_factory):
    out = tmp_path_factory.mktemp("flight") / "f.npz"
    assert main(["fly", "--duration", "2", "--out", str(out)]) == 0
    return out


def test_outputs_go_where_asked_and_no_user_file_is_overwritten(tmp_path, capsys, monkeypatch, small_flight):
    """--out FOLDER/ and missing folders are what the user meant; a user's files are kept unless --force."""
    monkeypatch.chdir(tmp_path)
    assert main(["fly", "--duration", "0.2", "--out", "new/"]) == 0
    assert "wrote new/flight.npz" in capsys.readouterr().out and (tmp_path / "new" / "flight.npz").is_file()
    assert main(["fly", "--duration", "0.2", "--out", "new"]) == 0  # an existing folder: flight.npz in it
    capsys.readouterr()
    assert main(["fly", "--duration", "0.2", "--out", "new/flight.npz"]) == 0  # a flight record is replaced
    assert "wrote new/flight.npz (it replaced the file there)" in capsys.readouterr().out
    (tmp_path / "mine.npz").write_text("mine")
    assert main(["fly", "--duration", "0.2", "--out", "mine.npz"]) == 2
    assert (tmp_path / "mine.npz").read_text() == "mine"
    assert main(["fly", "--duration", "0.2", "--out", "mine.npz", "--force"]) == 0
    assert main(["plot", str(small_flight), "--out", "a/b/x.png", "--phases", "1"]) == 0
    assert (tmp_path / "a/b/x.png").is_file() and (tmp_path / "a/b/x_phases.png").is_file()
    assert main(["polar", "--out", "c/p.png"]) == 0 and (tmp_path / "c/p.png").is_file()
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "log.csv").write_text("my own log\n")
    assert main(["evolve", "--out", "folder", "--population", "4", "--generations", "1"]) == 2
    assert "already holds files (log.csv) and no kite-mj run" in capsys.readouterr().err
    assert (folder / "log.csv").read_text() == "my own log\n" and sorted(os.listdir(folder)) == ["log.csv"]


def test_render_makes_missing_folders(tmp_path, small_flight):
    assert main(["render", str(small_flight), "--out", str(tmp_path / "no" / "dir" / "x.gif"), "--fps", "2"]) == 0
    assert (tmp_path / "no" / "dir" / "x.gif").stat().st_size > 0


def test_hints_are_commands_that_run_as_printed(tmp_path, capsys, monkeypatch):
    """The hint names kite-mj as it was invoked (.venv/bin/kite-mj after README's install) and quotes paths."""
    import shlex

    from kite_mj import cli

    monkeypatch.setattr(sys, "argv", [".venv/bin/kite-mj", "evolve"])
    assert cli._hint("evolve", "--resume", "runs/my run") == ".venv/bin/kite-mj evolve --resume 'runs/my run'"
    monkeypatch.setattr(sys, "argv", ["kite-mj"])
    assert cli._hint("fly") == "kite-mj fly"  # found on PATH
    monkeypatch.setattr(sys, "argv", ["/usr/lib/python3/pytest"])
    words = shlex.split(cli._hint("report", "a b"))
    assert words[-2:] == ["report", "a b"] and (words[0].endswith("kite-mj") or words[1:3] == ["-m", "kite_mj.cli"])
    run = tmp_path / "my run"
    assert main(["evolve", "--out", str(run), "--population", "4", "--generations", "3", "--trial-seconds", "0.2",
                 "--champion-traces", "1"]) == 0
    out, err = capsys.readouterr()
    hint = next(line for line in out.splitlines() if line.startswith("fly it: ")).removeprefix("fly it: ")
    assert shlex.split(hint)[-4:] == ["--controller", str(run / "champion.json"), "--out", "flight.npz"]
    assert "numba compiling" in err and "measured" in err and "s a generation" in err


def test_resumed_progress_counts_only_its_own_generations(monkeypatch):
    """The ETA after --resume: the generations done before are tqdm's `initial`, not a burst of speed;
    the best/mean note is the generation's own, set before the bar redraws."""
    from kite_mj.cli import _Progress

    bar = _Progress("evolve", initial=150)
    bar(151, 200, "best 7 N mean 3 N")
    assert bar.bar.format_dict["initial"] == 150 and bar.bar.n == 151
    assert "best 7 N" in bar.bar.format_dict["postfix"]
    bar.bar.close()


def test_a_controller_flown_on_another_kite_is_said(tmp_path, capsys):
    models = pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers"
    assert main(["fly", "--controller", str(models / "flat_plate_dtrnn_seed4.json"), "--kite", "default",
                 "--duration", "0.2", "--out", str(tmp_path / "f.npz")]) == 0
    assert "was evolved on the flat-plate kite; flying it on the default kite" in capsys.readouterr().err
    assert main(["fly", "--controller", str(models / "flat_plate_dtrnn_seed4.json"), "--duration", "0.2",
                 "--out", str(tmp_path / "f.npz")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_polar_plot(tmp_path):
    assert main(["polar", "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 10_000


def test_assess_reports_crash_rate_and_cycles(tmp_path, capsys):
    from kite_mj.controllers import NetworkSpec, save_controller

    spec = NetworkSpec()
    save_controller(tmp_path / "c.json", spec, np.zeros(spec.genome_size))
    assert main(["assess", "--controller", str(tmp_path / "c.json"), "--traces", "2", "--duration", "1"]) == 0
    out = capsys.readouterr().out
    assert "crash rate" in out and "figure-eight cycles" in out
    assert main(["assess", "--controller", str(tmp_path / "c.json"), "--traces", "0"]) == 2


def test_render_writes_video_and_gif(tmp_path):
    from kite_mj.render import render_flight

    out = tmp_path / "f.npz"
    assert main(["fly", "--duration", "0.4", "--out", str(out)]) == 0
    with np.load(out) as z:
        record = {k: z[k] for k in z.files}
    gif = render_flight(record, tmp_path / "f.gif", width=64, height=48, fps=25, max_frames=3, progress=False)
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 3 and im.size == (64, 48)
    import imageio_ffmpeg

    mp4 = render_flight(record, tmp_path / "f.mp4", width=160, height=120, fps=25, max_frames=5, progress=False)
    frames = imageio_ffmpeg.read_frames(str(mp4))
    meta = next(frames)
    assert meta["size"] == (160, 120) and sum(1 for _ in frames) == 5
    with pytest.raises(ValueError, match="unknown camera"):
        render_flight(record, tmp_path / "g.gif", camera="drone")
    with pytest.raises(ValueError, match=".mp4 or .gif"):
        render_flight(record, tmp_path / "g.avi")


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian: apt-get install xvfb)")
def test_viewer_runs_under_xvfb(tmp_path):
    """`kite-mj view` for real, on a virtual screen with Mesa's software OpenGL."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 800x600x24", sys.executable, "-m", "kite_mj.cli",
                          "view", "--duration", "0.5"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and "viewed 0.5 s of flight" in out.stdout, out.stderr[-2000:]


def test_ctrl_c_and_memory_errors_are_one_line(monkeypatch, capsys):
    from kite_mj import cli

    def interrupted(args):
        raise KeyboardInterrupt

    def too_big(args):
        raise MemoryError

    monkeypatch.setattr(cli, "cmd_analyze", interrupted)
    assert main(["analyze", "f.npz"]) == 130 and "kite-mj analyze: interrupted" in capsys.readouterr().err
    monkeypatch.setattr(cli, "cmd_analyze", too_big)
    assert main(["analyze", "f.npz"]) == 2 and "not enough memory" in capsys.readouterr().err


def test_fly_warns_when_the_model_made_energy(tmp_path, capsys):
    # the shipped pumping champion on its own kite: the explicit elastic lines that snap (docs/energy.md)
    champion = str(pathlib.Path(__file__).resolve().parent.parent / "models/controllers/pumping_dtrnn_seed5.json")
    assert main(["fly", "--controller", champion, "--duration", "60", "--out", str(tmp_path / "p.npz")]) == 0
    assert "warning: the model made energy" in capsys.readouterr().err
    assert main(["fly", "--steer", "sine:0.2:8", "--duration", "5", "--out", str(tmp_path / "f.npz")]) == 0
    assert "warning: the model made energy" not in capsys.readouterr().err


def test_fly_takes_task_options_over_the_defaults_and_refuses_bad_ones(tmp_path, capsys):
    """--task-option KEY=VALUE sets a PumpingConfig field for one flight: a 26 m stroke ends the first
    reel-out within 20 s where the default 50 m does not; unknown keys and bad values are one clear error."""
    from kite_mj.cli import _task_options

    assert _task_options(["reel_out_law=force", "max_length=26", "tether_drag=false", "depower_max=0.5"]) == {
        "reel_out_law": "force", "max_length": 26, "tether_drag": False, "depower_max": 0.5}
    lengths = {}
    for extra in ([], ["--task-option", "max_length=26"]):
        out = tmp_path / f"p{len(extra)}.npz"
        assert main(["fly", "--task", "pumping", "--steer", "flightpath", "--duration", "20", "--out", str(out),
                     *extra]) == 0
        lengths[len(extra)] = np.load(out)["line_length"][:, 0].max()
    assert lengths[2] <= 26.0 + 1e-6 < lengths[0]
    capsys.readouterr()
    for bad, message in ((["--task-option", "bogus=1"], "unknown pumping option(s) bogus"),
                         (["--task-option", "max_length"], "--task-option must be KEY=VALUE"),
                         (["--task-option", "max_length=long"], "max_length must be a float")):
        assert main(["fly", "--task", "pumping", "--duration", "5", "--out", str(tmp_path / "x.npz"), *bad]) == 2
        assert message in capsys.readouterr().err


@pytest.mark.parametrize("command", ["fly", "assess"])
def test_a_v3_controller_is_refused_with_the_command_that_flies_it(tmp_path, capsys, command):
    v3 = pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers" / "v3_steering_seed1.json"
    out = ["--out", str(tmp_path / "x.npz")] if command == "fly" else []
    assert main([command, "--controller", str(v3), *out]) == 2
    err = capsys.readouterr().err
    assert "Kitepower V3" in err and "scripts/v3_pumping.py" in err and "Traceback" not in err


def test_an_unfinished_runs_champion_points_to_its_best(tmp_path, capsys):
    (tmp_path / "best.json").write_text("{}")
    for controller in (tmp_path / "champion.json", tmp_path):  # the file, or the run directory
        assert main(["fly", "--controller", str(controller), "--out", str(tmp_path / "x.npz")]) == 2
        err = capsys.readouterr().err
        assert "best.json is its best so far" in err and f"kite-mj evolve --resume {tmp_path})" in err


def test_a_run_directory_flies_its_champion(tmp_path, capsys):
    shipped = pathlib.Path(__file__).resolve().parent.parent / "models" / "controllers" / "dtrnn_seed2.json"
    (tmp_path / "champion.json").write_text(shipped.read_text())
    for controller, out in ((shipped, "file.npz"), (tmp_path, "dir.npz")):
        assert main(["fly", "--controller", str(controller), "--duration", "2", "--out", str(tmp_path / out)]) == 0
    with np.load(tmp_path / "file.npz") as a, np.load(tmp_path / "dir.npz") as b:
        assert np.array_equal(a["positions"], b["positions"])  # the same controller flown


@pytest.mark.parametrize("command", ["evolve", "assess", "fly"])
def test_every_option_says_what_it_is(command):
    from kite_mj.cli import parser

    options = [a for a in parser().commands[command]._actions if a.option_strings]
    assert len(options) > 5 and [a.option_strings[-1] for a in options if not a.help] == []


@pytest.mark.parametrize("script", sorted((pathlib.Path(__file__).resolve().parent.parent / "scripts").glob("*.py")),
                         ids=lambda p: p.stem)
def test_every_script_answers_help_without_starting_its_work(script):
    """A new user's first try: `python scripts/X.py --help` prints what X does and exits 0 (the timeout
    catches a script that ignores its arguments and starts a run)."""
    out = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-500:]
    assert len(out.stdout.strip().splitlines()) >= 2 and "Traceback" not in out.stderr


def test_a_pumping_stroke_beyond_the_kites_lines_builds_the_kite_on_longer_lines(tmp_path, capsys):
    """--task-option min_length=50: the kite is built on 50 m lines (task.fit_geometry), where the winch
    starts; the aimed baseline flies (baseline_target_elevation)."""
    out = tmp_path / "long.npz"
    # docs/pumping.md's command, for 2 s
    assert main(["fly", "--task", "pumping", "--steer", "flightpath", "--start", "0,45", "--duration", "2",
                 "--task-option", "reel_out_law=force", "--task-option", "retraction_reference_wind=8",
                 "--task-option", "min_length=50", "--task-option", "max_length=100",
                 "--task-option", "reel_in_speed=2.25", "--task-option", "baseline_target_elevation=0.5",
                 "--out", str(out)]) == 0
    with np.load(out) as record:
        assert record["line_length"][0, 0] == pytest.approx(50.0, abs=0.01)
        from kite_mj.geometry import kite_geometry
        from kite_mj.kite import Kite

        assert str(record["model_hash"]) != Kite.build(kite_geometry("pumping-implicit")).model_hash
    from kite_mj.evolve import Evolution, EvolutionConfig

    config = EvolutionConfig(task="pumping", task_options={"min_length": 50.0, "max_length": 100.0},
                             kite="pumping-implicit", fitness="power", trial_seconds=180.0)
    assert Evolution(config, tmp_path / "run").kite.geometry.line_length == 50.0


def test_a_controller_flies_from_where_it_was_evolved_to_start(tmp_path, capsys):
    """fly and assess start a controller evolved from a fixed AZ,EL there unless --start says otherwise
    (a long-stroke pumping run starts at 45 deg; flown from the zenith it would be judged on another task)."""
    from kite_mj.controllers import NetworkSpec, save_controller

    spec = NetworkSpec()
    save_controller(tmp_path / "c.json", spec, np.zeros(spec.genome_size), evolved_under={"start": "0,45"})
    height = {}
    for start in (None, "zenith"):
        out = tmp_path / f"{start}.npz"
        assert main(["fly", "--controller", str(tmp_path / "c.json"), "--duration", "0.1", "--out", str(out)]
                    + (["--start", start] if start else [])) == 0
        with np.load(out) as z:
            centre = z["positions"][0, 0].mean(axis=0)
        height[start] = math.degrees(math.asin(centre[2] / np.linalg.norm(centre)))
    assert height[None] == pytest.approx(45.0, abs=1.0) and height["zenith"] > 80.0
    assert "start: 0,45" in capsys.readouterr().err
    assert main(["assess", "--controller", str(tmp_path / "c.json"), "--traces", "1", "--duration", "0.2"]) == 0
    assert "from its own start" in capsys.readouterr().out
