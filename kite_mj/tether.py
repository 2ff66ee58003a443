"""What long lines add: elastic one-way tension and the tethers' own air drag.

Both are forces on the lines' tether particles (world frame, SI), computed
for N kites between MuJoCo steps and added to the aero forces in
qfrc_applied, like the aero (a Batch takes no callbacks).

Elastic lines (KiteGeometry.line_stiffness set). Line j runs straight from
its ground anchor a to its tether particle p: r = x_p - a, l = |r|,
u = r / l, ldot = u . v_p, stretch s = l - L with rest length L (the line's
tendon range, which the winch and the steering set every step). A one-way
spring-damper: a slack line pulls nothing and damps nothing; the force on
the particle is -T u; EA and c are per unit length (KiteModels.jl's scaling:
a longer line is softer), k = EA / L. Three models (KiteGeometry.line_model):

  explicit  T = max(0, k s + c / L ldot) if s > 0, else 0, from the state at
            the step's start (the pumping kite's first model). MuJoCo's
            semi-implicit Euler then moves the particle with no force over a
            step in which the line goes from slack to taut by ds: the line
            stores 1/2 k ds^2 it was never given (the energy ledger's
            residual: +17 kJ per 180 s flight of the shipped pumping
            champion; docs/energy.md).
  predicted the spring's force over the step is the discrete gradient of its
            one-way energy E(s) = 1/2 k max(s, 0)^2 between the stretch now
            and the stretch predicted at the step's end, s1 = s + dt sdot,
            sdot = ldot - Ldot (Ldot: the rest length's rate over the last
            step): T_spring = (E(s1) - E(s)) / (s1 - s). Over a step that
            takes the line from slack to taut the kite then pays exactly
            1/2 k s1^2, the energy the line stores: the slack-to-taut event
            is treated exactly as far as the prediction holds, and a taut
            line is a spring plus k dt / 2 of damping. Its damper acts on
            the stretch rate, c / L sdot, taut only; T = max(0, spring +
            damper). Measured to create more energy than explicit: a tether
            particle's velocity changes by metres per second within a step.
  implicit  the same discrete gradient between the stretch now and the
            stretch at the step's END, linearised about the prediction;
            the part proportional to the end velocity is a tendon damper
            that MuJoCo's implicit integrator integrates
            (implicit_line_terms; kite_mj.sim flies it). Chosen: its
            ledger residual is a loss on every flight measured.

Tether drag, lumped at the kite. A straight line pivoting about its ground
end sees at distance s the apparent wind of the kite scaled by s / l, so its
drag per length grows as (s / l)^2; the force at the kite that has the same
moment about the anchor is the integral of (s / l)^3 over the line: a
quarter of the drag the whole line would have at the kite's apparent wind
(Houska & Diehl 2007; Fechner et al. 2015 use the same lumping):
  D = 1/4 * 0.5 rho CD_t d l |w| w,   w = the apparent wind at the particle
with its component along the line removed (a cylinder's drag acts on the
normal flow only). Each of the four lines gets its own.
"""

from __future__ import annotations

import math

import numba

LINE_MODELS = ("explicit", "predicted", "implicit")  # KiteGeometry.line_model; index = the model number
EXPLICIT, PREDICTED, IMPLICIT = 0, 1, 2


@numba.njit(cache=True, nogil=True)
def _line_vector(qpos, reference, anchors, i, j, p):
    """Kite i's line j, anchor to tether particle p: (x, y, z) m and its length."""
    rx = reference[p, 0] + qpos[i, 3 * p] - anchors[j, 0]
    ry = reference[p, 1] + qpos[i, 3 * p + 1] - anchors[j, 1]
    rz = reference[p, 2] + qpos[i, 3 * p + 2] - anchors[j, 2]
    return rx, ry, rz, math.sqrt(rx * rx + ry * ry + rz * rz)


@numba.njit(cache=True, nogil=True)
def one_way_spring(stiffness, s, s1):
    """The discrete gradient of E(s) = 1/2 k max(s, 0)^2 between s and s1, N: (E(s1) - E(s)) / (s1 - s)."""
    a, b = max(s, 0.0), max(s1, 0.0)
    if abs(s1 - s) < 1e-12:
        return stiffness * 0.5 * (a + b)
    return stiffness * 0.5 * (b * b - a * a) / (s1 - s)


@numba.njit(cache=True, nogil=True)
def line_forces(model, qpos, qvel, reference, tether, anchors, line_ids, tendon_range, last_rest, stiffness,
                damping, dt, force, tensions, damper):
    """The four lines of N kites under `model` (EXPLICIT or PREDICTED, module docstring).

    qpos, qvel: (N, 3P); reference (P, 3); tether (4,) particle per line;
    anchors (4, 3) m; line_ids (4,) tendon ids, whose tendon_range[i, id, 1]
    is the rest length (m); last_rest (N, 4) m, the rest lengths of the
    previous call (for Ldot), updated to this call's; stiffness EA (N);
    damping c (N s); dt s. Outputs, overwritten: force (N, 3P) N, tensions
    (N, 4) N, damper (N, 4) N: the part of each tension that is the damper's
    (what the energy ledger books as dissipated).
    """
    for i in range(qpos.shape[0]):
        for j in range(force.shape[1]):
            force[i, j] = 0.0
        for j in range(4):
            p = tether[j]
            rx, ry, rz, length = _line_vector(qpos, reference, anchors, i, j, p)
            rest = tendon_range[i, line_ids[j], 1]
            rest_rate = (rest - last_rest[i, j]) / dt
            last_rest[i, j] = rest
            ux, uy, uz = rx / length, ry / length, rz / length
            rate = ux * qvel[i, 3 * p] + uy * qvel[i, 3 * p + 1] + uz * qvel[i, 3 * p + 2]
            k = stiffness / rest
            s = length - rest
            t = 0.0
            spring = 0.0
            if model == EXPLICIT:
                if s > 0.0:
                    t = max(0.0, (stiffness * s + damping * rate) / rest)
                    spring = k * s
            else:
                sdot = rate - rest_rate
                spring = one_way_spring(k, s, s + dt * sdot)
                if spring > 0.0:
                    t = max(0.0, spring + damping / rest * sdot)
            damper[i, j] = t - spring
            if t > 0.0:
                force[i, 3 * p] -= t * ux
                force[i, 3 * p + 1] -= t * uy
                force[i, 3 * p + 2] -= t * uz
            tensions[i, j] = t


@numba.njit(cache=True, nogil=True)
def line_drag_forces(qpos, qvel, wind, reference, tether, anchors, air_density, drag_coefficient, diameter,
                     force):
    """Add each line's lumped drag (module docstring) to force (N, 3P), N.

    wind: (N, 3) m/s at the kite, world frame.
    """
    for i in range(qpos.shape[0]):
        for j in range(4):
            p = tether[j]
            rx, ry, rz, length = _line_vector(qpos, reference, anchors, i, j, p)
            if length <= 0.0:
                continue
            rx, ry, rz = rx / length, ry / length, rz / length
            wx = wind[i, 0] - qvel[i, 3 * p]
            wy = wind[i, 1] - qvel[i, 3 * p + 1]
            wz = wind[i, 2] - qvel[i, 3 * p + 2]
            along = wx * rx + wy * ry + wz * rz
            wx, wy, wz = wx - along * rx, wy - along * ry, wz - along * rz
            speed = math.sqrt(wx * wx + wy * wy + wz * wz)
            k = 0.25 * 0.5 * air_density * drag_coefficient * diameter * length * speed
            force[i, 3 * p] += k * wx
            force[i, 3 * p + 1] += k * wy
            force[i, 3 * p + 2] += k * wz


@numba.njit(cache=True, nogil=True)
def one_way_spring_slope(stiffness, s, s1):
    """d one_way_spring(k, s, s1) / d s1, N/m (>= 0: the energy is convex)."""
    a, b = max(s, 0.0), max(s1, 0.0)
    d = s1 - s
    if abs(d) < 1e-12:
        return stiffness * (0.5 if s1 > 0.0 else 0.0)
    db = b if s1 > 0.0 else 0.0  # d(b^2 / 2) / ds1
    return stiffness * (db * d - 0.5 * (b * b - a * a)) / (d * d)


@numba.njit(cache=True, nogil=True)
def implicit_line_terms(qpos, qvel, reference, tether, anchors, line_ids, tendon_range, rest_before, stiffness,
                        damping, dt, force, damping_out, explicit_out, direction, damper_rate):
    """The 'implicit' model's step (scripts/measure_lines.py): over the step each line pulls with
    the discrete gradient of its one-way energy between the stretch now, s, and the stretch at the
    step's end, s1 = s + dt (ldot1 - Ldot), ldot1 the line rate at the END velocity (MuJoCo's
    semi-implicit Euler moves q by dt v1, so this is the end state), linearised about the predicted
    s1* = s + dt (ldot0 - Ldot):
      T = G(s1*) + G'(s1*) (s1 - s1*) + c / L (ldot1 - Ldot) [damper when taut],
    G = one_way_spring. The part proportional to ldot1, b = dt G' + c / L, is a tendon damper that
    MuJoCo's implicit integrator integrates implicitly; the rest, T0, is applied along -u here. A taut line
    (G linear) is exact whatever the prediction; a slack-to-taut or taut-to-slack step is exact to
    second order in the prediction's error. Ldot = (L_next - L) / dt from this step's rest lengths:
    rest_before (N, 4) is L, tendon_range holds L_next. Outputs, overwritten: force (N, nv) the T0
    forces; damping_out (N, 4) b, N s/m; explicit_out (N, 4) T0, N (T = T0 + b ldot1); direction
    (N, 4, 3) u; damper_rate (N, 4) c / L where the damper acts this step, else 0, N s/m."""
    for i in range(qpos.shape[0]):
        for j in range(force.shape[1]):
            force[i, j] = 0.0
        for j in range(4):
            p = tether[j]
            rx, ry, rz, length = _line_vector(qpos, reference, anchors, i, j, p)
            rest = rest_before[i, j]
            rest_rate = (tendon_range[i, line_ids[j], 1] - rest) / dt
            ux, uy, uz = rx / length, ry / length, rz / length
            rate = ux * qvel[i, 3 * p] + uy * qvel[i, 3 * p + 1] + uz * qvel[i, 3 * p + 2]
            k = stiffness / rest
            s = length - rest
            predicted = s + dt * (rate - rest_rate)
            g = one_way_spring(k, s, predicted)
            slope = one_way_spring_slope(k, s, predicted)
            b = dt * slope
            # T = g + slope (s + dt ldot1 - dt Ldot - predicted) = t0 + b ldot1
            t0 = g + slope * (s - dt * rest_rate - predicted)
            c = 0.0
            if s > 0.0 or predicted > 0.0:
                c = damping / rest
                b += c
                t0 -= c * rest_rate
            damper_rate[i, j] = c
            direction[i, j, 0], direction[i, j, 1], direction[i, j, 2] = ux, uy, uz
            damping_out[i, j] = b
            explicit_out[i, j] = t0
            force[i, 3 * p] -= t0 * ux
            force[i, 3 * p + 1] -= t0 * uy
            force[i, 3 * p + 2] -= t0 * uz
