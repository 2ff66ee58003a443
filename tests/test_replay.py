"""kite_mj.replay: the V3 flies a stretch cut from a measured cycle (tests/data, see test_flightdata.py)."""

import dataclasses
import json
import math
import pathlib

import numpy as np
import pytest

from kite_mj.cli import main
from kite_mj.flightdata import load_cycle
from kite_mj.replay import TURN_SIGN, ReplayConfig, replay, write_outputs
from kite_mj.windprofile import WindProfile

DATA = pathlib.Path(__file__).parent / "data" / "v3_20191008_0019_60-75s.csv.gz"
# The stated tolerance: the replayed mean force within 25 % of the measured one on this 15 s stretch of cycle 19
# (measured at commit time: +9.0 %, the wind from the kite's airspeed over the stretch; +8.0 % before the
# load-dependent drag, +13.4 % before the damped bridle at 2 ms). Other 15 s stretches started mid-traction, measured the same way on that
# earlier model: cycle 19 at 30 s +24 %, cycle 67 at 10 s -10 %, at 40 s +31 %, cycle 73 at 20 s +1 %; the
# whole-cycle errors are in docs/v3.md.
FORCE_TOLERANCE = 0.25


@pytest.fixture(scope="module")
def stretch():
    cycle = load_cycle(DATA)
    return cycle, replay(cycle)


def test_replayed_force_matches_the_measurement(stretch):
    cycle, result = stretch
    ro = result.metrics["phases"]["reel-out"]
    assert not result.metrics["crashed"] and not result.metrics["diverged"]
    assert abs(ro["force_mean_rel_error"]) <= FORCE_TOLERANCE, ro
    assert result.metrics["path_distance_mean_deg"] < 5.0
    assert np.isfinite(result.samples["ground_force"]).all()


def test_outputs_record_figure_metrics(stretch, tmp_path):
    _, result = stretch
    paths = write_outputs(result, tmp_path)
    record = np.load(paths["record"])
    assert record["line_force"].shape == (result.cycle.n, 1)
    assert record["positions"].shape[1:] == (1, result.samples["particles"].shape[1], 3)
    assert str(record["model_hash"]) == result.model_hash
    assert json.loads(paths["metrics"].read_text())["phases"]["reel-out"]["seconds"] == pytest.approx(15.0)
    assert paths["figure"].stat().st_size > 10_000


def _course_after(cycle, steering, seconds=2.0):
    c = dataclasses.replace(cycle, steering=np.full(cycle.n, steering))
    r = replay(c, ReplayConfig(steer="measured"), seconds=seconds)
    p, v = r.samples["position"][-1], r.samples["velocity"][-1]
    er = p / np.linalg.norm(p)
    up = np.array([0.0, 0.0, 1.0]) - er[2] * er
    up /= np.linalg.norm(up)
    side = np.cross(er, up)
    return math.atan2(v @ side, v @ up)


def test_turn_sign(stretch):
    """TURN_SIGN is the sign with which the model's positive steering turns the course (kite_mj.replay's
    docstring), so that the tracker's u = TURN_SIGN * gain * error turns the course towards the target."""
    cycle, _ = stretch
    delta = _course_after(cycle, +0.2) - _course_after(cycle, -0.2)
    delta = (delta + math.pi) % (2 * math.pi) - math.pi
    assert np.sign(delta) == TURN_SIGN and abs(delta) > math.radians(5)


def test_cli_replay_and_bad_input(tmp_path, capsys):
    assert main(["replay", str(DATA), "--out", str(tmp_path)]) == 0
    assert "reel-out" in capsys.readouterr().out
    assert (tmp_path / "v3_20191008_0019_60-75s.json").is_file()
    assert main(["replay", str(tmp_path / "nope.csv"), "--out", str(tmp_path)]) == 2
    assert "no flight cycle file" in capsys.readouterr().err
    assert main(["replay", "--out", str(tmp_path)]) == 2
    capsys.readouterr()
    # what a user may give instead: a folder, a flight record; and a replay's record to plot
    assert main(["replay", str(tmp_path), "--out", str(tmp_path)]) == 2
    assert "--summary" in capsys.readouterr().err
    record = tmp_path / "v3_20191008_0019_60-75s.npz"
    assert main(["replay", str(record), "--out", str(tmp_path)]) == 2
    assert "not a flight cycle file" in capsys.readouterr().err
    assert main(["plot", str(record)]) == 2
    assert "replay's record" in capsys.readouterr().err


def test_airspeed_wind_option_flies_the_stretch(stretch, tmp_path, capsys):
    """--wind airspeed (the wind per sample from the kite's Pitot, kite_mj.windprofile) drives a replay end to
    end; its recorded wind varies where the default's is one per cycle. A bad --wind is a one-line error."""
    cycle, default = stretch
    r = replay(cycle, ReplayConfig(profile=WindProfile(source="airspeed")))
    assert not r.metrics["crashed"] and r.metrics["path_distance_mean_deg"] < 5.0
    assert "per sample" in r.metrics["wind_profile"]
    ref = lambda res: np.linalg.norm(res.samples["wind"], axis=1) / WindProfile().factor(res.samples["position"][:, 2])
    # (the wind is taken at a canopy particle's height, not the centre of mass's: hence 0.05, not 0)
    assert np.ptp(ref(r)) > 0.5 and np.ptp(ref(default)) < 0.05
    capsys.readouterr()
    assert main(["replay", str(DATA), "--wind", "gusts", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gusts" in err and "Traceback" not in err


def test_line_of_sight_guidance_tracks_the_stretch_and_bad_options_fail(stretch):
    """The 'los' tracker (an option, docs/v3.md) follows the measured path of the stretch as the default does;
    a bad guidance is a one-line error."""
    cycle, _ = stretch
    r = replay(cycle, ReplayConfig(guidance="los"))
    assert not r.metrics["crashed"] and r.metrics["guidance"] == "los"
    assert r.metrics["path_distance_mean_deg"] < 5.0
    assert abs(r.metrics["phases"]["reel-out"]["force_mean_rel_error"]) <= FORCE_TOLERANCE
    with pytest.raises(ValueError, match="guidance must be one of point, los, retraction, got 'ahead'"):
        ReplayConfig(guidance="ahead")
    with pytest.raises(ValueError, match="damping must be a finite number >= 0, got nan"):
        ReplayConfig(damping=float("nan"))


def test_retraction_guidance_switches_on_the_measured_phase(stretch):
    """'retraction' flies line of sight exactly over the samples labelled transition-out or reel-in."""
    from kite_mj.flightdata import REEL_IN, REEL_OUT, TRANSITION_OUT
    from kite_mj.replay import _los_steps

    cycle, _ = stretch
    phase = np.full(cycle.n, REEL_OUT)
    phase[50:80], phase[80:120] = TRANSITION_OUT, REEL_IN
    c = dataclasses.replace(cycle, phase=phase)
    t = np.arange(0, cycle.time[-1], 0.004)
    los = _los_steps("retraction", c, t)
    sample = np.floor(t / 0.1 + 1e-6).astype(int)
    assert np.array_equal(los > 0.5, (sample >= 50) & (sample < 120))
    assert np.all(_los_steps("point", c, t) == 0) and np.all(_los_steps("los", c, t) == 1)


def test_energy_books_close_and_watching_changes_nothing():
    """kite_mj.v3_energy's books over 3 s of the committed stretch: every term named, the kinetic identity
    closes (residual below 1e-6 of the largest term), and the observed replay is the unobserved one."""
    from kite_mj.v3_energy import Recorder

    cycle = load_cycle(DATA)
    recorder = Recorder()
    watched = replay(cycle, seconds=3.0, observer=recorder)
    plain = replay(cycle, seconds=3.0)
    np.testing.assert_array_equal(watched.samples["ground_force"], plain.samples["ground_force"])
    books = recorder.books
    b = books.close()
    largest = max(abs(v) for k, v in b.items() if k != "residual")
    assert largest > 1e3  # a real flight's worth of joules
    assert abs(b["residual"]) < 1e-6 * largest
    assert b["winch_springs"] < 0 < b["ground_winch"]  # reeling out: the ground station receives
    assert b["winch_springs"] == pytest.approx(-b["ground_winch"], rel=0.05)  # the springs' loss is the winch's gain
    assert b["links"] < 0  # the canopy's links dissipate
    # the scratch solve behind the tapes' T_before gives, with the step's own limits, the simulator's forces
    tapes = books.tapes  # the last step's: its start state and limits, the forces MuJoCo solved there
    np.testing.assert_allclose(tapes.limit_forces(tapes.limits, books.q0, books.v0, books.applied),
                               books.sim.sensordata[0, tapes.sensors], atol=1e-6)


def test_the_default_bridle_makes_no_energy():
    """Over 5 s of the committed stretch the default V3's bridle limits and canopy links dissipate, and the
    KCU's tapes put in a few per cent of the winch's energy. Measured at commit time, kJ: limits -0.22, links
    -0.14, tapes +0.64 of the winch's 17.3. The models this replaced fail it: the undamped bridle at 4 ms
    (tapes +8.9, 51 % of the winch: a chattering bridle pumped by the tapes) and the damped one at 4 ms
    (limits +0.19: lines snapping taut pushed back with more than they gave)."""
    from kite_mj.v3_energy import Recorder

    recorder = Recorder()
    replay(load_cycle(DATA), seconds=5.0, observer=recorder)
    b = recorder.books.close()
    assert b["ground_winch"] > 1e4
    assert b["bridle_limits"] < 0 and b["links"] < 0, b
    assert abs(b["tapes"]) < 0.1 * b["ground_winch"], b


def test_the_load_dependent_drag_follows_the_load_and_acts_only_while_powered():
    """V3Geometry.load_drag_area: an onset below the stretch's load (about 3 kN) adds drag at the KCU and
    takes force; one far above it takes the KCU's drag away and adds force; with the depower gate at 0 the
    law never acts and the replay is the one without it, to the last bit."""
    from kite_mj.v3 import V3Geometry

    cycle = load_cycle(DATA)
    plain = dataclasses.replace(V3Geometry(), load_drag_area=0.0)
    force = lambda **k: replay(cycle, geometry=dataclasses.replace(plain, **k), seconds=5.0).samples["ground_force"]
    none = force()
    np.testing.assert_array_equal(force(load_drag_area=0.75, load_drag_depower=0.0), none)
    assert np.mean(force(load_drag_area=0.75, load_drag_onset=1000.0)) < 0.97 * np.mean(none)
    assert np.mean(force(load_drag_area=0.75, load_drag_onset=10000.0)) > 1.01 * np.mean(none)
    with pytest.raises(ValueError, match="load_drag_area >= 0"):
        V3Geometry(load_drag_area=-1.0)


def test_a_stopped_summary_resumes_and_refuses_other_settings(tmp_path):
    """kite_mj.replay.summarize reads back a cycle already replayed in its folder (a stopped summary picks up
    where it stopped) and refuses a folder replayed with other settings or for part of a cycle."""
    from kite_mj.replay import summarize

    data = tmp_path / "data"
    data.mkdir()
    (data / DATA.name).write_bytes(DATA.read_bytes())
    first = summarize(data, tmp_path / "out", processes=1)
    assert (first["replayed_now"], first["read_back"]) == (1, 0)
    again = summarize(data, tmp_path / "out", processes=1)
    assert (again["replayed_now"], again["read_back"]) == (0, 1)
    assert json.dumps(again["rows"]) == json.dumps(first["rows"])  # (NaN for the stretch's missing reel-in)
    assert json.dumps(again["headline"]) == json.dumps(first["headline"])
    with pytest.raises(ValueError, match="with other replay settings"):
        summarize(data, tmp_path / "out", ReplayConfig(lookahead=0.5), processes=1)
    write_outputs(replay(load_cycle(DATA), seconds=2.0), tmp_path / "part")
    with pytest.raises(ValueError, match="for part of its cycle only"):
        summarize(data, tmp_path / "part", processes=1)


def test_a_summary_replays_again_what_an_earlier_version_wrote(tmp_path):
    """Metrics without the replay's settings (written before summaries resumed, as the committed results
    were) are replayed again, not refused."""
    from kite_mj.replay import summarize

    data = tmp_path / "data"
    data.mkdir()
    (data / DATA.name).write_bytes(DATA.read_bytes())
    summarize(data, tmp_path / "out", processes=1)
    path = tmp_path / "out" / (DATA.name.split(".")[0] + ".json")
    old = json.loads(path.read_text())
    del old["replay_config"], old["whole_cycle"]
    path.write_text(json.dumps(old))
    assert summarize(data, tmp_path / "out", processes=1)["replayed_now"] == 1


def test_depowered_drag_acts_at_the_kcu_only_while_depowered(stretch):
    """V3Geometry.depowered_drag_area (off in the default) is drag area at the KCU while the depower is at or
    above the load drag's gate: 4 s of the stretch flown at 30 % depower with 0.5 m^2 of it fly as a KCU
    with 0.5 m^2 more frontal area does (CD 1), to rounding; at the flight's 22 % the extra drag is off."""
    from kite_mj.v3 import V3Geometry, V3Kite

    cycle, _ = stretch
    depowered = dataclasses.replace(cycle, depower=np.full(cycle.n, 0.30))
    fly = lambda c, **kw: replay(c, geometry=V3Geometry(**kw), seconds=4.0).samples["ground_force"]
    base = V3Geometry()
    with_drag = fly(depowered, depowered_drag_area=0.5)
    assert np.allclose(with_drag, fly(depowered, kcu_area=base.kcu_area + 0.5), rtol=1e-9, atol=1e-6)
    assert np.max(np.abs(with_drag - fly(depowered))) > 1.0  # N: it does something
    assert np.array_equal(fly(cycle, depowered_drag_area=0.5), fly(cycle))  # powered: off
    assert V3Kite.build(V3Geometry(depowered_drag_area=0.5)).model_hash != V3Kite.build(base).model_hash


def test_replay_flies_a_v3_variant_and_the_measured_wind_profile(tmp_path, capsys):
    """`kite-mj replay --v3-option KEY=VALUE` flies another V3 model (its own hash in the metrics) and
    `--wind kite-profile` the cycle's own profile (its table in the metrics); bad options are one-line errors
    that name what is allowed."""
    from kite_mj.v3 import V3Geometry, V3Kite

    out = tmp_path / "variant"
    assert main(["replay", str(DATA), "--out", str(out), "--wind", "kite-profile",
                 "--v3-option", "depowered_drag_area=2", "--v3-option", "rig_trim=0.2"]) == 0
    m = json.loads((out / "v3_20191008_0019_60-75s.json").read_text())
    assert m["model_hash"] == V3Kite.build(V3Geometry(depowered_drag_area=2.0, rig_trim=0.2)).model_hash
    assert m["model_changes"] == {"depowered_drag_area": 2.0, "rig_trim": 0.2}
    assert m["wind_profile"] == WindProfile(source="kite-profile").describe()
    table = m["wind_profile_table"]
    assert table["height_m"][:2] == [0.0, 6.0] and len(table["height_m"]) == len(table["wind_m_s"]) >= 3
    capsys.readouterr()
    assert main(["replay", str(DATA), "--out", str(out), "--v3-option", "rig_trimm=0.2"]) == 2
    assert "not a numeric field of the V3 model; allowed: air_density" in capsys.readouterr().err
    assert main(["replay", str(DATA), "--out", str(out), "--v3-option", "steering_mode=rear"]) == 2
    assert "not a numeric field" in capsys.readouterr().err
    assert main(["replay", str(DATA), "--out", str(out), "--v3-option", "rig_trim"]) == 2
    assert "--v3-option must be KEY=VALUE" in capsys.readouterr().err
    assert main(["replay", str(DATA), "--out", str(out), "--v3-option", "tether_segments=inf"]) == 2
    assert "tether_segments=inf: the value must be an integer" in capsys.readouterr().err
    assert main(["replay", str(DATA), "--out", str(out), "--wind", "kite-profile", "--wind-smoothing", "5"]) == 2
    assert "--wind-smoothing applies to --wind airspeed and 6m" in capsys.readouterr().err


def test_a_kite_profile_summary_resumes_and_so_do_the_committed_ones(tmp_path):
    """A summary in the kite-profile wind reads its replays back when run again (its metrics record the
    request, not the cycle's table); the default's settings are recorded as the committed results' were, so
    their folders resume too."""
    import shutil

    from kite_mj.replay import config_record, summarize

    folder = tmp_path / "cycles"
    folder.mkdir()
    shutil.copy(DATA, folder)
    config = ReplayConfig(profile=WindProfile(source="kite-profile"))
    first = summarize(folder, tmp_path / "out", config, processes=1)
    again = summarize(folder, tmp_path / "out", config, processes=1)
    assert (first["replayed_now"], again["replayed_now"], again["read_back"]) == (1, 0, 1)
    assert json.dumps(again["rows"]) == json.dumps(first["rows"])  # (NaN for the stretch's missing reel-in)
    committed = pathlib.Path(__file__).parent.parent / "results" / "v3" / "tether-5GPa" / "20191008_0013.json"
    assert json.loads(committed.read_text())["replay_config"] == config_record(ReplayConfig())
