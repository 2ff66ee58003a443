"""The V3 model (kite_mj.v3), its tether chain (kite_mj.tether_chain) and wind profile (kite_mj.windprofile)."""

import math
import pathlib

import numpy as np
import pytest

from kite_mj.kite import Kite
from kite_mj.tether_chain import chain_forces
from kite_mj.v3 import V3Geometry, V3Kite, read_ribs
from kite_mj.windprofile import WindProfile, fitted_kite_wind, kite_wind_estimate


@pytest.fixture(scope="module")
def kite():
    return V3Kite.build()


def test_ribs_read_in_the_body_frame():
    le, te = read_ribs()
    assert le.shape == te.shape == (24, 3)
    assert np.all(le[:, 0] > te[:, 0])  # leading edge forward (body x)
    assert le[0, 1] > 0 > le[-1, 1]  # rib 0 on the kite's left (body +y)
    assert le[11, 2] > le[0, 2]  # the arc: the centre is higher than the tips


def test_masses_areas_and_layout(kite):
    g = kite.geometry
    m = kite.model
    masses = m.body_mass[kite.body_ids]
    assert masses[:g.n_canopy].sum() == pytest.approx(14.2)  # the wing
    seg = g.tether_mass_per_length * g.build_tether_length / g.tether_segments
    assert masses[g.kcu_index] == pytest.approx(22.0 + seg / 2)  # KCU and half the top segment
    assert g.tether_stiffness == pytest.approx(0.85e9 * math.pi * 0.005**2)
    assert g.tether_mass_per_length == pytest.approx(724 * math.pi * 0.005**2)
    # published: 25 m^2 flat, 19.75 m^2 projected; the particle canopy's slices within 2 %
    assert kite.slice_areas.sum() == pytest.approx(25.0, rel=0.02)
    assert kite.projected_area() == pytest.approx(19.75, rel=0.02)
    assert m.nq == m.nv == 3 * g.n_particles
    assert len(kite.chain_nodes) == g.tether_segments + 1 and kite.chain_nodes[-1] == g.kcu_index


def test_kcu_below_the_wing_centre_of_mass():
    g = V3Geometry()
    pos = g.canopy_body()
    mass = g.canopy_masses()
    cg = np.einsum("rc,rcd->d", mass, pos) / mass.sum()
    assert cg[2] == pytest.approx(10.3)  # the bridle point 10.3 m below (EKF-AWE)
    assert cg[0] == pytest.approx(0.0413)


def test_slice_normals_point_away_from_the_lines(kite):
    p = kite.reference_positions
    le, te = kite.slice_leading_edge, kite.slice_trailing_edge
    e = p[le[:, 1]] - p[le[:, 0]]
    c = 0.5 * (p[te[:, 0]] + p[te[:, 1]] - p[le[:, 0]] - p[le[:, 1]])
    n = np.cross(c, e)
    assert n[len(n) // 2, 2] > 0  # build pose: the KCU below, the suction side up
    # every slice's normal points away from the KCU (the lines' end), the arc's tips too
    middle = 0.25 * (p[le[:, 0]] + p[le[:, 1]] + p[te[:, 0]] + p[te[:, 1]])
    assert np.all(np.einsum("sd,sd->s", n, middle - p[kite.geometry.kcu_index]) > 0)


def test_depower_and_steering_move_the_right_lines(kite):
    r = kite.model.tendon_range.copy()
    g = kite.geometry
    kite.set_bridle(r, g.design_depower + 0.1, 0.0)
    rear = np.concatenate([kite.bridle_tendon_ids["rear_left"], kite.bridle_tendon_ids["rear_right"]])
    front = kite.bridle_tendon_ids["front"]
    expect = 0.1 * g.depower_tape_range * g.depower_pulley_ratio + g.rig_trim
    assert np.allclose(r[rear, 1] - kite.bridle_rest_lengths[rear], expect)
    assert np.allclose(r[front, 1], kite.bridle_rest_lengths[front])
    kite.set_bridle(r, g.design_depower, 0.2)
    base = kite.bridle_rest_lengths
    left = kite.bridle_tendon_ids["rear_left"]
    right = kite.bridle_tendon_ids["rear_right"]
    assert np.allclose(r[left, 1] - base[left], g.rig_trim + 0.2 * g.steering_tape_range)
    assert np.allclose(r[right, 1] - base[right], g.rig_trim - 0.2 * g.steering_tape_range)
    # roll steering (the default) moves each side's front lines with its rear lines
    assert g.steering_mode == "roll"
    front_left = [t for t in front if kite.model.tendon(int(t)).name in ("front_c1", "front_c3")]
    assert np.allclose(r[front_left, 1] - base[front_left], 0.2 * g.steering_tape_range)


def test_default_kite_model_hash_unchanged():
    # the study's kite: its hash at main a0dc235 (measured there); the V3 work must not touch it
    assert Kite.build().model_hash == "fdb0eb0d1bfc6f5a4c31ca04908feb08c6f3ecee7bc25ce52c74eb9db91f7ee0"
    assert V3Kite.build().model_hash != Kite.build().model_hash


def test_chain_hangs_with_the_right_tension():
    """A straight vertical chain stretched by T / EA carries T in every segment, pulls its top down by T,
    leaves its inner nodes no net pull, and carries nothing when slack (no mass, gravity or drag here)."""
    n, length = 4, 100.0
    nodes = np.array([-1, 1, 2, 3, 0])  # particle 0 the top mass, 1..3 the nodes
    ea = 1e5
    tension_top = 100.0
    l0 = length / n
    stretched = l0 * (1 + tension_top / ea)
    reference = np.array([[0, 0, 4 * stretched], [0, 0, stretched], [0, 0, 2 * stretched], [0, 0, 3 * stretched]])
    q = np.zeros((1, 12))
    force = np.zeros((1, 12))
    tension = np.zeros((1, n))
    profile = np.ones(10)
    chain_forces(q, q, reference, nodes, np.array([length]), ea, 0.0, np.zeros((1, 3)), profile, 100.0, 1.225,
                 1.0, 0.01, 0, 0.0, force, tension)
    assert np.allclose(tension, tension_top)
    assert force[0, 2] == pytest.approx(-tension_top)  # the top mass is pulled down
    assert np.allclose(force[0, 5::3], 0.0)  # inner nodes: equal pulls both ways
    slack = np.zeros((1, n))
    chain_forces(q, q, reference, nodes, np.array([2 * length]), ea, 0.0, np.zeros((1, 3)), profile, 100.0, 1.225,
                 1.0, 0.01, 0, 0.0, force, slack)
    assert np.all(slack == 0.0)  # a slack tether pulls nothing


def test_chain_drag_is_normal_to_the_segment():
    nodes = np.array([-1, 0])
    reference = np.array([[0.0, 0.0, 100.0]])
    q = np.zeros((1, 3))
    force = np.zeros((1, 3))
    tension = np.zeros((1, 1))
    wind = np.array([[10.0, 0.0, 0.0]])
    chain_forces(q, q, reference, nodes, np.array([200.0]), 1e5, 0.0, wind, np.ones(400), 1.0, 1.225, 1.0,
                 0.01, 0, 0.0, force, tension)
    # half of 0.5 rho CD d l |w| w on the top end (the anchor's half is lost)
    assert force[0, 0] == pytest.approx(0.5 * 0.5 * 1.225 * 1.0 * 0.01 * 100.0 * 10.0 * 10.0)
    assert force[0, 2] == pytest.approx(0.0)


def test_log_profile_cited_and_monotone():
    p = WindProfile()
    assert p.roughness == 0.03 and not p.fitted
    assert p.factor(6.0) == pytest.approx(1.0)
    z = np.array([10.0, 50.0, 150.0, 300.0])
    f = p.factor(z)
    assert np.all(np.diff(f) > 0)
    assert f[2] == pytest.approx(math.log(150 / 0.03) / math.log(6 / 0.03))
    with pytest.raises(ValueError, match="roughness"):
        WindProfile(roughness=-1.0)


def test_kite_wind_estimates_recover_a_known_wind():
    rng = np.random.default_rng(1)
    # crosswind flight: the kite's downwind speed below the wind's, every direction across it
    v = np.stack([rng.uniform(-3, 3, 400), rng.normal(0, 15, 400), rng.normal(0, 8, 400)], axis=1)
    wind = np.array([7.0, 0.0, 0.0])
    va = np.linalg.norm(wind - v, axis=1)
    w = kite_wind_estimate(v, va)
    ok = np.isfinite(w)
    assert ok.mean() > 0.5
    assert np.allclose(w[ok], 7.0)
    # the least-squares wind gets the direction too, from noisy airspeeds
    veered = np.array([6.5, 1.2, 0.0])
    va = np.linalg.norm(veered - v, axis=1) + rng.normal(0, 0.5, 400)
    assert np.allclose(fitted_kite_wind(v, va), veered[:2], atol=0.15)


def _gusty_cycle(n=1200):
    """A synthetic FlightCycle (10 Hz) flying figure-eights in a known gusty wind veered 10 deg, with the
    airspeed the kite would measure: |W(t) f(z) d - v_k| (the 'airspeed' source's model, exactly)."""
    from kite_mj.flightdata import FlightCycle

    t = np.arange(n) * 0.1
    d = np.array([math.cos(math.radians(10)), math.sin(math.radians(10))])
    w_ref = 4.5 + 0.8 * np.sin(2 * math.pi * t / 15.0) + 0.3 * np.sin(2 * math.pi * t / 3.7)  # m/s at 6 m
    z = 160.0 + 30.0 * np.sin(2 * math.pi * t / 6.0)
    v = np.stack([1.0 + 11.0 * np.sin(2 * math.pi * t / 6.0), 18.0 * np.sin(2 * math.pi * t / 12.0),
                  8.0 * np.cos(2 * math.pi * t / 6.0)], axis=1)
    f = WindProfile().factor(z)
    wind = np.concatenate([(w_ref * f)[:, None] * d[None, :], np.zeros((n, 1))], axis=1)
    airspeed = np.linalg.norm(wind - v, axis=1)
    ones = np.ones(n)
    cycle = FlightCycle(name="synthetic", time=t, position=np.stack([250 * ones, 0 * ones, z], axis=1), velocity=v,
                        ground_force=3000 * ones, reel_speed=ones, mech_power=3000 * ones, wind_speed_6m=4 * ones,
                        wind_direction_6m=0 * ones, upwind_direction=0.0, depower=0.22 * ones, steering=0 * ones,
                        course=0 * ones, heading=0 * ones, airspeed=airspeed, angle_of_attack=0.2 * ones,
                        phase=np.ones(n, dtype=np.int64))
    return cycle, w_ref, d


def test_airspeed_wind_recovers_a_known_gusty_wind():
    """The per-sample reconstruction ('airspeed' source) on a synthetic cycle with a known wind: exact at the
    samples it solves (the right root of the two), close between them (interpolated), and the direction
    the one the cycle's least-squares fit finds; a wind of the wrong root or not carried down by the
    profile fails this."""
    from kite_mj.windprofile import airspeed_wind, reference_speed

    cycle, w_ref, d = _gusty_cycle()
    f = WindProfile().factor(cycle.position[:, 2])
    speed, solved = airspeed_wind(cycle.velocity, cycle.airspeed, d, 4.5 * f, 1)
    assert 0.2 < solved.mean() < 0.95  # crosswind flight: part of the samples cannot be solved
    assert np.allclose(speed[solved], (w_ref * f)[solved], atol=1e-9)
    assert np.median(np.abs(speed - w_ref * f)) < 0.1
    ref = reference_speed(WindProfile(source="airspeed", smoothing=0.5), cycle)
    assert ref.shape == (cycle.n, 2)
    assert np.allclose(ref / np.linalg.norm(ref, axis=1, keepdims=True), d, atol=0.02)  # the fitted direction
    err = np.linalg.norm(ref, axis=1) - w_ref
    assert np.median(np.abs(err)) < 0.1 and np.percentile(np.abs(err), 90) < 0.4
    # the constant 'kite' wind misses the gusts the per-sample wind follows
    const = np.linalg.norm(reference_speed(WindProfile(source="kite"), cycle), axis=1)
    assert np.median(np.abs(const - w_ref)) > 2 * np.median(np.abs(err))


def _climbing_cycle(wind_at, n=2400):
    """A synthetic FlightCycle (10 Hz) flying figure-eights while it climbs from 100 to 300 m, in a steady wind
    veered 10 deg whose speed at height z is wind_at(z), with the airspeed the kite would measure."""
    from kite_mj.flightdata import FlightCycle

    t = np.arange(n) * 0.1
    d = np.array([math.cos(math.radians(10)), math.sin(math.radians(10))])
    z = 100.0 + 200.0 * t / t[-1] + 15.0 * np.sin(2 * math.pi * t / 6.0)
    v = np.stack([1.0 + 11.0 * np.sin(2 * math.pi * t / 6.0), 18.0 * np.sin(2 * math.pi * t / 12.0),
                  np.gradient(z, t)], axis=1)
    wind = np.concatenate([wind_at(z)[:, None] * d[None, :], np.zeros((n, 1))], axis=1)
    ones = np.ones(n)
    return FlightCycle(name="climbing", time=t, position=np.stack([250 * ones, 0 * ones, z], axis=1), velocity=v,
                       ground_force=3000 * ones, reel_speed=ones, mech_power=3000 * ones, wind_speed_6m=6 * ones,
                       wind_direction_6m=0 * ones, upwind_direction=0.0, depower=0.22 * ones, steering=0 * ones,
                       course=0 * ones, heading=0 * ones, airspeed=np.linalg.norm(wind - v, axis=1),
                       angle_of_attack=0.2 * ones, phase=np.ones(n, dtype=np.int64)), d


def test_kite_profile_recovers_a_known_sheared_wind():
    """The 'kite-profile' source on a synthetic cycle whose wind is 5 m/s up to 130 m and then rises by
    0.03 m/s per m (no log or power law has that shape): each band's speed near the wind at its mean height, the 6 m point the anemometer's, and the replay's reference wind along the fitted
    direction; a profile carried up by the log law from one fitted wind misses the top by metres a second."""
    from kite_mj.windprofile import kite_profile, reference_speed, resolved

    def wind_at(z):
        return 5.0 + 0.03 * np.maximum(np.asarray(z) - 130.0, 0.0)

    cycle, d = _climbing_cycle(wind_at)
    request = WindProfile(source="kite-profile")
    profile = resolved(request, cycle)
    assert profile == kite_profile(cycle) and profile.law == "table" and resolved(profile, cycle) == profile
    h, f = np.array(profile.heights), np.array(profile.factors)
    assert h[0] == 0 and h[1] == 6.0 and f[0] == 0 and f[1] == 1.0 and len(h) >= 9
    # a band the climb crosses whole is its mean height's wind; the top ones, reached at the eights' crests
    # only, weight the samples unevenly (within 0.35 m/s)
    assert np.allclose(6.0 * f[2:-2], wind_at(h[2:-2]), atol=0.05)
    assert np.allclose(6.0 * f[-2:], wind_at(h[-2:]), atol=0.35)
    assert np.isclose(6.0 * profile.factor(1000.0), 6.0 * f[-1])  # constant above the top band
    ref = reference_speed(request, cycle)  # the anemometer's speed along the one wind's direction: 1 deg off here
    assert np.allclose(np.linalg.norm(ref, axis=1), 6.0) and np.all(ref @ d / 6.0 > math.cos(math.radians(1)))
    assert request.describe() == profile.describe()  # a replay's JSON names it the same before and after
    log = WindProfile(source="kite")
    at_top = np.linalg.norm(reference_speed(log, cycle)[0]) * log.factor(h[-1])
    assert abs(at_top - wind_at(h[-1])) > 1.0


def test_kite_profile_errors_name_what_is_missing():
    from kite_mj.windprofile import kite_profile

    cycle, _ = _climbing_cycle(lambda z: 6.0 + 0 * z, n=40)  # 4 s: no band has 5 s of data
    with pytest.raises(ValueError, match="needs 50 samples in one 25 m band"):
        kite_profile(cycle)
    import dataclasses

    calm = dataclasses.replace(_climbing_cycle(lambda z: 6.0 + 0 * z)[0], wind_speed_6m=np.full(2400, np.nan))
    with pytest.raises(ValueError, match="needs the 6 m anemometer's wind; it read a mean of nan"):
        kite_profile(calm)
    with pytest.raises(ValueError, match="a table needs two or more increasing heights from 0 m"):
        WindProfile(law="table", heights=(0.0, 10.0, 5.0), factors=(0.0, 1.0, 1.0))


def test_wind_profile_sources_and_smoothing_named_in_errors():
    assert WindProfile(source="airspeed").window == 2.0 and WindProfile().window == 30.0
    assert WindProfile(source="6m", smoothing=10).window == 10.0
    with pytest.raises(ValueError, match="source must be one of 6m, kite, airspeed, kite-profile, got 'pitot'"):
        WindProfile(source="pitot")
    with pytest.raises(ValueError, match="smoothing must be >= 0 s, got -1"):
        WindProfile(source="airspeed", smoothing=-1)


def test_v3_model_hash_is_the_values_not_their_spelling():
    """An int where a float is meant is the same model: V3Geometry stores floats, so 2 and 2.0 hash alike."""
    assert V3Geometry(depowered_drag_area=2).depowered_drag_area == 2.0
    assert (V3Kite.build(V3Geometry(depowered_drag_area=2)).model_hash
            == V3Kite.build(V3Geometry(depowered_drag_area=2.0)).model_hash != V3Kite.build().model_hash)
    with pytest.raises(ValueError, match="a finite depowered_drag_area >= 0 m"):
        V3Geometry(depowered_drag_area=math.inf)


def test_v3_default_model_is_the_one_the_committed_results_flew():
    """results/v3's kite-wind, 6m-wind, kite-profile and the V3's own pumping cycles and curves were flown on this model hash;
    the bridle's solref and the timestep change the model (and its hash): the default's bridle is damped
    (ratio 4), its step 2 ms."""
    import csv
    import json
    import pathlib

    results = pathlib.Path(__file__).parent.parent / "results" / "v3"
    default = V3Kite.build()
    for folder in ("kite-wind", "6m-wind", "kite-profile"):
        assert default.model_hash == json.loads((results / folder / "summary.json").read_text())["model_hash"]
    for table in ("pumping/cycles/summary.csv", "pumping/curve/curve.csv", "pumping-scaled/curve/curve.csv"):
        with open(results / table) as f:
            assert {row["model_hash"] for row in csv.DictReader(f)} == {default.model_hash}, table
    rear = default.model.tendon("rear_left_c1").id
    assert tuple(default.model.tendon_solref_lim[rear]) == (0.008, 4.0) and default.timestep == 0.002
    undamped = V3Kite.build(V3Geometry(bridle_solref=None))
    assert tuple(undamped.model.tendon_solref_lim[rear]) == V3Geometry().solref
    assert undamped.model_hash != default.model_hash
    assert V3Kite.build(V3Geometry(timestep=0.004)).model_hash != default.model_hash


def test_the_stretch_study_recovers_a_known_tether_stiffness():
    """scripts/v3_force_swings.py part 1 on a synthetic reel-out: the kite's distance is the reeled-out length
    plus the stretch T L / EA; the regression of its swings on T x L gives EA back, and the stretch the
    model's EA would make of the same tension is what it says."""
    import dataclasses
    import importlib.util

    path = pathlib.Path(__file__).parent.parent / "scripts" / "v3_force_swings.py"
    spec = importlib.util.spec_from_file_location("v3_force_swings", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    cycle, _, _ = _gusty_cycle()
    t = cycle.time
    reel = 1.0 + 0.2 * np.sin(2 * math.pi * t / 10.0)
    tension = 3000.0 + 800.0 * np.sin(2 * math.pi * t / 10.0 + 0.7) + 300.0 * np.sin(2 * math.pi * t / 4.0)
    reeled = 240.0 + np.concatenate([[0.0], np.cumsum(reel[:-1] * np.diff(t))])
    for ea in (66.8e3, 400e3):
        distance = reeled * (1.0 + tension / ea)
        direction = cycle.position / np.linalg.norm(cycle.position, axis=1, keepdims=True)
        c = dataclasses.replace(cycle, position=direction * distance[:, None], ground_force=tension, reel_speed=reel)
        r = script.stretch_study(c, 66.8e3)
        assert r["ea_N"] == pytest.approx(ea, rel=0.03) and r["correlation"] > 0.99
        assert r["model_stretch_std_m"] == pytest.approx(r["residual_std_m"] * ea / 66.8e3, rel=0.05)
    ramp = np.linspace(0.0, 50.0, 1000)
    assert np.abs(script.high_pass(ramp)[200:-200]).max() < ramp[1] - ramp[0]  # a trend drops out (to half a sample)


def test_the_shifted_speed_airspeed_moves_only_the_speed_along_the_path():
    """scripts/v3_force_swings.py's shifted_airspeed: unshifted it is |wind - v|; shifted, the kite keeps its
    course and radial speed and takes the speed along the path of `shift` samples later."""
    import importlib.util

    path = pathlib.Path(__file__).parent.parent / "scripts" / "v3_force_swings.py"
    spec = importlib.util.spec_from_file_location("v3_force_swings", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    t = np.arange(0.0, 20.0, 0.1)
    position = np.stack([250.0 * np.ones_like(t), 30.0 * np.sin(t), 150.0 + 10.0 * np.cos(t)], axis=1)
    speed = 20.0 + 3.0 * np.sin(0.7 * t)
    course = np.stack([np.zeros_like(t), np.cos(t), -np.sin(t)], axis=1)  # tangent-ish, radial part removed below
    radial = position / np.linalg.norm(position, axis=1, keepdims=True)
    course -= np.sum(course * radial, axis=1)[:, None] * radial
    course /= np.linalg.norm(course, axis=1, keepdims=True)
    velocity = course * speed[:, None] + 0.5 * radial
    wind = np.tile([9.0, 0.0, 0.0], (len(t), 1))
    assert script.shifted_airspeed(position, velocity, wind, 0) == pytest.approx(np.linalg.norm(wind - velocity, axis=1))
    moved = course * np.concatenate([speed[3:], np.repeat(speed[-1], 3)])[:, None] + 0.5 * radial
    assert script.shifted_airspeed(position, velocity, wind, 3) == pytest.approx(np.linalg.norm(wind - moved, axis=1))
