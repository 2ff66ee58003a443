"""The V3 replay as a task on KiteSim: a measured cycle's winch, depower and wind drive the kite, and a path
tracker steers it (kite_mj.replay is the door: loading, start state, records, metrics).

Per physics step i (one kite, world frame, SI), `ReplayRun.step(i)`, one compiled call:
  1. steering: the tracker's command (closed loop on the measured path, kite_mj.replay's docstring) or the
     measured steering (open loop), plus the step's steering offset (a controller's residual, zero in a
     replay; with the tracker the sum is clipped to its range), then the KCU's rate limit;
  2. bridle: the rear lines' (and with roll steering the front lines') length limits from depower and
     steering (kite_mj.v3.V3Kite.set_bridle, the same arithmetic) into tendon_range;
  3. forces into qfrc_applied: the aero (kite_mj.sim.push, in the wind at the canopy's height) plus the
     tether chain and the KCU's drag (kite_mj.tether_chain), with the tether's unstretched length L(t).
KiteSim.advance() then steps MuJoCo and keeps the books.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from kite_mj.sim import push
from kite_mj.tether_chain import chain_forces, profile_factor


@numba.njit(cache=True, nogil=True)
def track_command(qpos, reference, members, masses, qvel, target, gain, damping, limit, sign, last_course, dt,
                  los, lookahead):
    """(command, course) of the path tracker for kite 0: turn the course towards the wanted course.

    qpos, qvel (3P,); target (9,): the measured kite's direction `lookahead` s ahead (unit), its direction
    now (unit) and its velocity `lookahead` s ahead (m/s). Course: the velocity's angle in the tangent plane
    from 'up' (towards the zenith), about the outward radial. Wanted course: los False ('point'), towards
    the direction ahead; los True ('los', line of sight on the measured path), the measured course ahead
    (its velocity in the simulated kite's tangent plane) turned towards the path by atan(e / (|v_t|
    lookahead / r)), e the cross-track angle from the simulated to the measured kite now, |v_t| the
    simulated tangential speed, r its distance: the along-track error is not steered (a kite cannot fly
    backwards; a kite ahead of the measured one was turned round by 'point'). The command is
    sign * (gain * (wanted - course) - damping * course rate), clipped to +-limit.
    """
    m_total = 0.0
    p = np.zeros(3)
    v = np.zeros(3)
    for j in range(members.shape[0]):
        k = members[j]
        m_total += masses[j]
        for d in range(3):
            p[d] += masses[j] * (reference[k, d] + qpos[3 * k + d])
            v[d] += masses[j] * qvel[3 * k + d]
    p /= m_total
    v /= m_total
    r = math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2)
    er = p / r
    up = np.array([0.0, 0.0, 1.0]) - er[2] * er
    up /= math.sqrt(up[0] ** 2 + up[1] ** 2 + up[2] ** 2)
    side = np.array([er[1] * up[2] - er[2] * up[1], er[2] * up[0] - er[0] * up[2], er[0] * up[1] - er[1] * up[0]])
    course = math.atan2(v[0] * side[0] + v[1] * side[1] + v[2] * side[2], v[0] * up[0] + v[1] * up[1] + v[2] * up[2])
    if los:
        want = math.atan2(target[6] * side[0] + target[7] * side[1] + target[8] * side[2],
                          target[6] * up[0] + target[7] * up[1] + target[8] * up[2])
        # the unit normal to the measured course in the tangent plane, towards increasing course angle
        n_up, n_side = -math.sin(want), math.cos(want)
        cross = 0.0
        for d in range(3):
            cross += (target[3 + d] - er[d]) * (n_up * up[d] + n_side * side[d])
        vr = v[0] * er[0] + v[1] * er[1] + v[2] * er[2]
        vt = math.sqrt(max(v[0] ** 2 + v[1] ** 2 + v[2] ** 2 - vr * vr, 0.0))
        want += math.atan2(cross, max(vt, 1.0) * lookahead / r)
    else:
        want = math.atan2(target[0] * side[0] + target[1] * side[1] + target[2] * side[2],
                          target[0] * up[0] + target[1] * up[1] + target[2] * up[2])
    err = (want - course + math.pi) % (2 * math.pi) - math.pi
    rate = ((course - last_course + math.pi) % (2 * math.pi) - math.pi) / dt
    u = sign * (gain * err - damping * rate)
    return min(limit, max(-limit, u)), course


@numba.njit(cache=True, nogil=True)
def _set_bridle(tendon_range, base, groups, depower, steering, tapes):
    """V3Kite.set_bridle's arithmetic for kite 0 (kite_mj.v3)."""
    fl, fr, rl, rr = groups
    design, tape_range, pulley, trim, steer_range, roll = tapes
    d = (depower - design) * tape_range * pulley + trim
    s = steering * steer_range
    for t in rl:
        tendon_range[0, t, 1] = base[t] + d + s
    for t in rr:
        tendon_range[0, t, 1] = base[t] + d - s
    if roll:
        for t in fl:
            tendon_range[0, t, 1] = base[t] + s
        for t in fr:
            tendon_range[0, t, 1] = base[t] - s


@numba.njit(cache=True, nogil=True)
def replay_step(i, state, lines, aero, chain, bridle, tracker, inputs, kite_wind):
    """One step's actuation and forces (module docstring). Writes state's tendon_range and qfrc_applied."""
    qpos, qvel, applied, sensordata, tendon_range = state[0], state[1], state[2], state[3], state[4]
    reference, nodes, rest, stiffness, damping, air_density, cd_t, d_t, kcu, kcu_cda, tension, dz, profile, load = chain
    base, groups, tapes = bridle
    track, gain, damp, limit, sign, max_step, members, masses, memory, dt, lookahead = tracker
    wind_ref, length, depower, steer_meas, target, los, offset = inputs
    if track:
        # no course history at the first step: no damping term there
        cmd, course = track_command(qpos[0], reference, members, masses, qvel[0], target[i], gain,
                                    damp if i > 0 else 0.0, limit, sign, memory[1], dt, los[i] > 0.5, lookahead)
        memory[1] = course
        cmd = min(limit, max(-limit, cmd + offset[i]))
    else:
        cmd = steer_meas[i] + offset[i]
    memory[0] += min(max_step, max(-max_step, cmd - memory[0]))
    _set_bridle(tendon_range, base, groups, depower[i], memory[0], tapes)
    f = profile_factor(profile, dz, reference[0, 2] + qpos[0, 2])
    for k in range(3):
        kite_wind[0, k] = wind_ref[i, k] * f
    push(state, lines, aero, kite_wind)
    rest[0] = length[i]
    # the load-dependent drag (V3Geometry.load_drag_area): from the last step's top tension, low-passed,
    # while powered (depower below the gate); depowered, the fixed V3Geometry.depowered_drag_area
    per_newton, onset, share, gate, tension_filtered, depowered_cda = load
    tension_filtered[0] += share * (tension[0, tension.shape[1] - 1] - tension_filtered[0])
    cda = kcu_cda + depowered_cda
    if depower[i] < gate:
        cda = max(0.0, kcu_cda + per_newton * (tension_filtered[0] - onset))
    chain_forces(qpos, qvel, reference, nodes, rest, stiffness, damping, wind_ref[i:i + 1], profile, dz,
                 air_density, cd_t, d_t, kcu, cda, applied, tension)


class ReplayRun:
    """One replay's inputs per physics step, bound to a KiteSim of the V3 (one kite)."""

    def __init__(self, sim, inputs: dict, config, turn_sign: float, start_tension: float):
        """inputs: per-step arrays (kite_mj.replay.replay's), "steering_offset" optional (zeros).
        start_tension (N): the tether's tension at the start (kite_mj.replay.start_state sets the tether
        so that it is the measured ground force), where the load-dependent drag's filter starts."""
        kite = sim.kite
        g = kite.geometry
        self.sim, self.kite = sim, kite
        self.tension = np.zeros((1, g.tether_segments))
        self.tension_filtered = np.array([float(start_tension)])  # N: the top tension the load drag reads
        self.kite_wind = np.zeros((1, 3))
        self.memory = np.zeros(2)  # the steering's position (fraction) and the last course (rad)
        self.rest = np.zeros(1)
        zs = np.arange(0.0, config.profile_top + config.profile_step, config.profile_step)
        self.profile = np.ascontiguousarray(config.profile.factor(zs))
        self.chain = (kite.reference_positions, kite.chain_nodes, self.rest, g.tether_stiffness, g.tether_damping,
                      float(g.air_density), g.tether_drag_coefficient, g.tether_diameter, g.kcu_index,
                      g.kcu_drag_area, self.tension, float(config.profile_step), self.profile,
                      (g.load_drag_area / 1000.0, g.load_drag_onset, min(1.0, kite.timestep / g.load_drag_time),
                       g.load_drag_depower, self.tension_filtered, float(g.depowered_drag_area)))
        groups = tuple(np.ascontiguousarray(a, dtype=np.int64) for a in kite.bridle_groups)
        self.bridle = (kite.bridle_rest_lengths, groups,
                       (g.design_depower, g.depower_tape_range, g.depower_pulley_ratio, g.rig_trim,
                        g.steering_tape_range, g.steering_mode == "roll"))
        dt = kite.timestep
        self.tracker = (config.steer == "track", config.gain, config.damping, config.limit, float(turn_sign),
                        config.steering_rate * dt, np.arange(g.n_canopy), g.canopy_masses().ravel(), self.memory,
                        dt, float(config.lookahead))
        inputs = {"steering_offset": np.zeros(len(inputs["length"])), **inputs}
        self.inputs = tuple(np.ascontiguousarray(inputs[k], dtype=float)
                            for k in ("wind_ref", "length", "depower", "steering", "target", "los", "steering_offset"))
        self.groups = (sim.state, sim.lines, sim.aero, self.chain, self.bridle, self.tracker, self.inputs,
                       self.kite_wind)
        self._body_mass = sim.batch.expand("body_mass")
        self.masses_set = 0  # how many times carry_tether has set the masses
        self._tether_bodies, self._kcu_body = kite.body_ids[g.kcu_index + 1:], kite.body_ids[g.kcu_index]
        masses = g.canopy_masses().ravel()
        self._canopy_weights = masses / masses.sum()

    def carry_tether(self, length: float) -> None:
        """Give the tether's segments the mass of `length` m of it (the KCU half a segment's more)."""
        g = self.kite.geometry
        segment = g.tether_mass_per_length * length / g.tether_segments
        self._body_mass[0, self._tether_bodies] = segment
        self._body_mass[0, self._kcu_body] = g.kcu_mass + segment / 2
        self.sim.batch.set_const()
        self.masses_set += 1  # observers that keep a copy of the masses read this, not the masses, every step

    def body_masses(self) -> np.ndarray:
        """(nbody,) kg: the model's body masses as the tether's length now gives them."""
        return self._body_mass[0].copy()

    def dof_masses(self) -> np.ndarray:
        """(3P,) kg: each particle's mass on its three slide joints."""
        return np.repeat(self._body_mass[0, self.kite.body_ids], 3)

    def canopy(self) -> tuple[np.ndarray, np.ndarray]:
        """The canopy's centre of mass, world frame: position (3,) m and velocity (3,) m/s."""
        g = self.kite.geometry
        position = self._canopy_weights @ (self.kite.reference_positions + self.sim.qpos[0].reshape(-1, 3))[:g.n_canopy]
        return position, self._canopy_weights @ self.sim.qvel[0].reshape(-1, 3)[:g.n_canopy]

    def step(self, i: int) -> None:
        replay_step(i, *self.groups)

    @property
    def ground_force(self) -> float:
        """N: the tension of the lowest tether segment, the force the ground station measures."""
        return float(self.tension[0, 0])

    @property
    def steering(self) -> float:
        return float(self.memory[0])
