"""The power references (kite_mj.references): the whole kite's polar, its lines' drag, Loyd's limit."""

import dataclasses

import numpy as np
import pytest

from kite_mj.geometry import kite_geometry
from kite_mj.kite import Kite
from kite_mj.references import PowerReference, ideal_pumping_cycle, loyd_limit, whole_kite_polar
from kite_mj.tasks.pumping import PumpingConfig

REFERENCE_FLOOR = 0.26  # kite_mj.references.DEPOWERED_LIFT's value for the pumping task's kite


@pytest.fixture(scope="module")
def kite():
    return Kite.build(kite_geometry("pumping-implicit"))


def test_the_whole_kite_is_its_tilted_slices(kite):
    # By hand: wind (cos t, 0, sin t) on slice k, whose leading edge is tilted by g_k out of the span,
    # meets it at alpha_k = atan(tan t cos g_k); its lift, along unit(wind) x e_k, has cos g_k of its
    # length in the symmetry plane; its drag is along the wind.
    angles = np.arange(-5.0, 20.0, 1.0)
    p = whole_kite_polar(kite, angles)
    lead = kite.reference_positions[kite.slice_leading_edge]  # (S, 2, 3)
    e = lead[:, 1] - lead[:, 0]
    cos_tilt = np.abs(e[:, 1]) / np.linalg.norm(e, axis=1)
    theta = np.radians(angles)[:, None]
    alpha = np.arctan(np.tan(theta) * cos_tilt[None])
    cl, cd = kite.polar.coefficients(alpha)
    a = kite.slice_areas / kite.slice_areas.sum()
    assert p.cl == pytest.approx(np.sum(a * cos_tilt * cl, axis=1), abs=1e-9)
    assert p.cd == pytest.approx(np.sum(a * cd, axis=1), abs=1e-9)
    assert sorted(np.round(np.degrees(np.arccos(cos_tilt)), 6)) == [22.5, 22.5, 67.5, 67.5]


def test_the_arched_kite_lifts_less_than_its_section(kite):
    p = whole_kite_polar(kite)
    cl, cd = kite.polar.coefficients(p.alpha)
    attached = (np.degrees(p.alpha) > 2) & (np.degrees(p.alpha) < 15)
    assert np.all(p.cl[attached] < cl[attached])
    assert np.max(p.cl / p.cd) < np.max(np.where(cl > 0, cl / cd, 0))
    assert p.area == pytest.approx(float(kite.slice_areas.sum()))


def test_loyd_of_the_whole_kite(kite):
    # issue 20 measured the arched kite's best Loyd point at CL 0.68, L/D 4.6: 4.9 kW at 8 m/s
    p = whole_kite_polar(kite)
    loyd = loyd_limit(p, 8.0, 1.225)
    assert loyd["power_W"] == pytest.approx(4 / 27 * 0.5 * 1.225 * p.area * 8.0**3 * loyd["CL"]**3 / loyd["CD"]**2)
    assert loyd["power_W"] == pytest.approx(4900, rel=0.02)
    assert loyd["CL"] == pytest.approx(0.68, abs=0.02) and loyd["lift_to_drag"] == pytest.approx(4.6, abs=0.1)
    assert loyd["traction_force_N"] == pytest.approx(loyd["power_W"] / (8.0 / 3))


def test_line_drag_enters_the_drag_coefficient(kite):
    ref = PowerReference.of(kite, PumpingConfig())
    lumped = ref.polar.with_tether_drag(4, 50.0, 0.002, 1.0)
    assert lumped.cd - ref.polar.cd == pytest.approx(np.full_like(ref.polar.cd, 4 * 0.002 * 50.0 / (4 * ref.polar.area)))
    powers = [ref.loyd(8.0, length)["power_W"] for length in (0.0, 25.0, 50.0)]
    assert powers[0] > powers[1] > powers[2]
    assert 4100 < powers[2] < powers[1] < 4600  # issue 20: 4.2-4.5 kW with 25-50 m of line
    none = PowerReference.of(kite, PumpingConfig(tether_drag=False))
    assert none.loyd(8.0, 50.0)["power_W"] == pytest.approx(powers[0])
    with pytest.raises(ValueError, match="length"):
        ref.polar.with_tether_drag(4, -1.0, 0.002, 1.0)


def test_the_ideal_cycle_reproduces_luchsinger_power_models_v3_example():
    # awegroup/LuchsingerPowerModel (commit 0b58a36), its 'original' model on its V3 settings: A 19.75 m^2,
    # CL 0.63, CD 0.14 plus 1/4 of 310 m of 6 mm tether at CD_t 1.1, reel-in CD 0.12, elevations 30 / 80 deg,
    # 10 m/s reel speeds, at its mean wind 3.85156 m/s: results/luchsinger_original.yml stores 445.89 W at
    # f_o 0.23777, f_i 1.33249.
    cd_eff = 0.14 + 0.25 * 1.1 * 0.006 * 310 / 19.75
    c = ideal_pumping_cycle(0.63, cd_eff, 0.12, 19.75, 1.225, 0.9534809109515056 / 0.247557038070796, 30, 80, 10.0)
    assert c["cycle_power_W"] == pytest.approx(445.89, abs=0.01)
    assert c["reel_out_factor"] == pytest.approx(0.23777, abs=2e-3) and c["reel_in_factor"] == pytest.approx(1.3325, abs=0.01)


def test_without_a_reel_in_cost_the_ideal_cycle_is_loyds_at_its_elevation():
    # a free reel-in at the fastest factor searched (10): by hand, (cos - f)^2 f 10 / (f + 10) over f
    c = ideal_pumping_cycle(1.0, 0.2, 1e-9, 10.0, 1.2, 8.0, elevation_out_deg=25.0)
    cos = np.cos(np.radians(25.0))
    f = np.linspace(1e-4, cos, 200001)
    by_hand = (cos - f) ** 2 * f * 10 / (f + 10)
    scale = 0.5 * 1.2 * 8.0**3 * 10.0 * 1.0**3 / 0.2**2
    assert c["reel_in_factor"] == pytest.approx(10.0)
    assert c["cycle_power_W"] == pytest.approx(scale * by_hand.max(), rel=1e-6)
    assert c["reel_out_factor"] == pytest.approx(f[np.argmax(by_hand)], abs=1e-4)
    # and near Loyd's at its elevation, f = cos / 3, 4/27 cos^3, as the reel-in gets faster
    assert c["cycle_power_W"] == pytest.approx(4 / 27 * scale * cos**3, rel=0.04)
    assert c["reel_out_factor"] == pytest.approx(cos / 3, abs=0.01) and c["duty_cycle"] > 0.97
    with pytest.raises(ValueError, match="wind_speed"):
        ideal_pumping_cycle(1.0, 0.2, 0.05, 10.0, 1.2, 0.0)
    with pytest.raises(ValueError, match="elevations"):
        ideal_pumping_cycle(1.0, 0.2, 0.05, 10.0, 1.2, 8.0, elevation_out_deg=95.0)


def test_the_paper_kites_ideal_cycle(kite):
    ref = PowerReference.of(kite, PumpingConfig())
    assert ref.depowered_drag() == pytest.approx(float(np.interp(0.0, ref.polar.cl[:80], ref.polar.cd[:80])), rel=0.05)
    c = ref.ideal_cycle(8.0)
    assert c["speed_in"] <= 8.0 + 1e-9 and 0 < c["reel_out_factor"] < np.cos(np.radians(30)) / 3
    assert c["cycle_power_W"] < ref.loyd(8.0, 37.5)["power_W"] * np.cos(np.radians(30)) ** 3


def test_a_depower_that_stops_at_some_lift_costs_the_ideal_cycle_its_reel_in_force_and_speed(kite):
    ref = PowerReference.of(kite, PumpingConfig())
    p = ref.polar
    k = int(np.flatnonzero(p.cl > 0.2)[0])  # the first polar point above CL 0.2
    assert ref.resultant_coefficient(float(p.cl[k])) == pytest.approx(float(np.hypot(p.cl[k], p.cd[k])), rel=1e-9)
    floor = ref.resultant_coefficient(0.2, 37.5)  # with the lines' drag at the stroke's mid length
    assert ref.depowered_drag() < ref.resultant_coefficient(0.2) < floor < 0.3
    full, held = ref.ideal_cycle(8.0), ref.ideal_cycle(8.0, reel_in_lift=0.2)
    assert ref.ideal_cycle(8.0, reel_in_lift=0.0) == full
    glide = 0.2 / np.sqrt(floor**2 - 0.2**2)  # L/D where CL is 0.2, the lines' drag included
    assert held["reel_in_glide_ratio"] == pytest.approx(glide, rel=1e-9)
    # a faster reel-in pays here, so it runs to the downwind bound 1 / (L/D), at the zenith
    assert held["reel_in_factor"] == pytest.approx(1 / glide, rel=1e-3)
    assert held["elevation_in_deg"] == pytest.approx(90, abs=0.5)
    assert held["reel_in_factor"] < full["reel_in_factor"]
    assert held["force_in_N"] == pytest.approx(0.5 * 1.225 * 8.0**2 * p.area * floor * (1 + (1 / glide) ** 2),
                                               rel=1e-2)
    assert held["cycle_power_W"] < 0.75 * full["cycle_power_W"]
    with pytest.raises(ValueError, match="cl must lie within"):
        ref.resultant_coefficient(5.0)
    with pytest.raises(ValueError, match="reel_in_lift must be >= 0"):
        ref.ideal_cycle(8.0, reel_in_lift=-0.1)
    with pytest.raises(ValueError, match="give reel_in_lift"):
        ref.ideal_cycle(8.0, reel_in_lift=0.2, reel_in_glide_ratio=2.0)


@pytest.mark.parametrize("max_speed", [1.0, 8.0])  # 1 m/s: below the bound, so the kite reels in lower down
def test_the_reel_in_holds_the_kite_in_radial_equilibrium(max_speed):
    # by vectors, in the elevation plane: wind (v, 0), the kite reeled in at f v along e_r; its drag along the
    # apparent wind, its lift across it at L/D 3 (rotated towards the zenith side); their sum must lie along
    # the tether, whatever the formula for the elevation
    c = ideal_pumping_cycle(1.0, 0.2, 0.3, 10.0, 1.2, 8.0, max_speed=max_speed, reel_in_glide_ratio=3.0)
    b, f = np.radians(c["elevation_in_deg"]), c["reel_in_factor"]
    e_r = np.array([np.cos(b), np.sin(b)])
    apparent = np.array([8.0, 0.0]) + f * 8.0 * e_r
    drag = apparent / np.linalg.norm(apparent)
    lift = np.array([-drag[1], drag[0]])
    total = drag + 3.0 * lift
    assert abs(total[0] * e_r[1] - total[1] * e_r[0]) < 1e-9 * np.linalg.norm(total)
    assert total @ e_r > 0  # it pulls the tether
    if max_speed == 1.0:
        assert f == pytest.approx(1.0 / 8.0, rel=1e-9) and c["elevation_in_deg"] < 88
    else:
        assert f == pytest.approx(1.0 / 3.0, rel=1e-3)
    # the force at that elevation: q A C_R |apparent / v|^2
    assert c["force_in_N"] == pytest.approx(0.5 * 1.2 * 10.0 * 0.3 * apparent @ apparent, rel=1e-6)
    # the same kite reeled in drag-only (no lift, Luchsinger's) reels in faster
    assert ideal_pumping_cycle(1.0, 0.2, 0.3, 10.0, 1.2, 8.0, max_speed=max_speed)["reel_in_factor"] >= f
    with pytest.raises(ValueError, match="reel_in_glide_ratio"):
        ideal_pumping_cycle(1.0, 0.2, 0.3, 10.0, 1.2, 8.0, reel_in_glide_ratio=-1.0)


def test_a_tiny_reel_in_bound_is_kept():
    c = ideal_pumping_cycle(1.0, 0.2, 0.3, 10.0, 1.2, 8.0, max_speed=1e-4, reel_in_glide_ratio=3.0)
    assert 0 < c["speed_in"] <= 1e-4 * (1 + 1e-9)


def test_the_pumping_kites_depower_floor_is_measured_in_flight(kite):
    # DEPOWERED_LIFT's measurement: held at 25 m in constant 8 m/s wind at full depower, no steering;
    # the whole kite's CL at the centre slices' mean angle of attack over 15-30 s
    from kite_mj.rollout import FixedCommands, fly
    from kite_mj.tasks import make_task
    from kite_mj.wind import Wind

    steps = int(round(30.0 / kite.timestep))
    flight = fly(kite, FixedCommands(0.0, 0.5), Wind.constant(8.0).traces(steps, kite.timestep, [0]), np.arange(1),
                 task=make_task("pumping", {"reel_out_factor": 0.0}), record=True)  # no steering, full depower
    centre = kite.geometry.n_slices // 2
    alpha = flight.record["alpha"][steps // 2:, 0, centre - 1:centre + 1].mean()
    ref = PowerReference.of(kite, PumpingConfig())
    assert not flight.crashed[0]
    assert float(np.interp(alpha, ref.polar.alpha, ref.polar.cl)) == pytest.approx(ref.depowered_lift, abs=0.01)
    assert ref.depowered_lift == REFERENCE_FLOOR
    # its reference: the ideal cycle with that floor, well below Luchsinger's kite of no lift
    own, free = ref.own_depower_cycle(8.0), ref.ideal_cycle(8.0)
    assert 0.5 * free["cycle_power_W"] < own["cycle_power_W"] < 0.7 * free["cycle_power_W"]
    # the paper's figure-eight kite (stiff lines): its floor is not measured
    assert PowerReference.of(Kite.build(), PumpingConfig()).own_depower_cycle(8.0) is None


def test_the_model_kite_reeled_in_past_the_cap_flies_over_the_zenith():
    # the reference's bound against the model (scripts/measure_pumping.py --reel-in-cap): the fully depowered
    # kite reeled in from 50 m in constant 8 m/s wind holds the downwind side below the bound (2.03 m/s; the
    # model holds to 2.25), and well above it its lift carries it over the zenith (azimuth 180 deg)
    from kite_mj.analysis import path_angles
    from kite_mj.rollout import FixedCommands, fly
    from kite_mj.tasks import make_task
    from kite_mj.wind import Wind

    kite = Kite.build(dataclasses.replace(kite_geometry("pumping-implicit"), line_length=50.0))
    cap = PowerReference.of(kite, PumpingConfig()).own_depower_cycle(8.0)["speed_in"]

    steps = int(round(10.0 / kite.timestep))
    for speed, over in ((0.9 * cap, False), (1.75 * cap, True)):
        task = make_task("pumping", {"reel_out_factor": 0.0, "min_length": 10.0, "max_length": 50.0,
                                     "reel_in_speed": speed, "min_force": 1e-3, "retraction_force": 1e9})
        flight = fly(kite, FixedCommands(0.0, 0.5), Wind.constant(8.0).traces(steps, kite.timestep, [0]), np.arange(1),
                     task=task, record=True)  # no steering, full depower
        azimuth, _ = path_angles(flight.record["positions"][steps // 10:, 0])
        assert not flight.crashed[0]
        assert flight.record["line_length"][-1, 0] < 50.0 - 0.5 * speed * 10.0  # it was reeled in
        assert bool(np.any(np.abs(azimuth) > np.pi / 2)) is over
