"""A long tether as a chain of particles, and the drag of the kite control unit (KCU) hanging at its top.

Forces on the chain's particles, world frame, SI, computed for N kites between MuJoCo steps and written with
the aero forces to qfrc_applied (a Batch takes no callbacks), the way kite_mj.tether does for the short lines.

Chain: the ground anchor a, then the nodes p_0 .. p_{n-2}, then the KCU particle: n segments. Segment k between
its lower end r_lo and upper end r_hi: l = |r_hi - r_lo|, u = (r_hi - r_lo) / l, ldot = u . (v_hi - v_lo). With
the unstretched length L / n of a tether of length L:
  T = max(0, EA / l0 (l - l0) + c / l0 ldot)  if l > l0, else 0       (l0 = L / n)
one-way (a slack tether pushes nothing), EA and c per unit length as KiteModels.jl scales them; +T u pulls the
lower end up, -T u the upper end down. T of segment 0 is the force the ground station measures.
Drag of segment k: the apparent wind at its midpoint w = v_wind(z_mid) - (v_lo + v_hi) / 2 with its component
along u removed (a cylinder's drag acts on the normal flow only):
  D = 0.5 rho CD_t d l |w| w, half to each end (the anchor's half is lost to the ground).
The wind varies with height: v_wind(z) = wind_ref * f(z), f the profile's shape (kite_mj.windprofile), passed
as a table of f on an even height grid.
KCU drag: 0.5 rho CD_kcu A_kcu |w| w with w the apparent wind at the KCU (full vector: a bluff body).
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True)
def profile_factor(table, dz, z):
    """f(z) from a table of the profile on heights 0, dz, 2 dz, ... (linear, clamped at both ends)."""
    x = z / dz
    if x <= 0.0:
        return table[0]
    lo = int(x)
    if lo >= table.shape[0] - 1:
        return table[-1]
    w = x - lo
    return table[lo] + w * (table[lo + 1] - table[lo])


@numba.njit(cache=True, nogil=True)
def chain_forces(qpos, qvel, reference, nodes, rest_length, stiffness, damping, wind_ref, profile, profile_dz,
                 air_density, drag_coefficient, diameter, kcu, kcu_drag_area, force, tension):
    """Add the tether chain's and the KCU's forces of N kites to force (N, 3P), N.

    nodes: (n + 1,) int, the chain from the bottom: -1 for the ground anchor at the origin, then the node
    particles, last the KCU particle. rest_length: (N,) m, the whole tether's unstretched length.
    stiffness EA (N), damping c (N s), per unit length. wind_ref: (N, 3) m/s, the wind at the profile's
    reference height. profile: (m,) f(z) at z = 0, dz, 2 dz, ... kcu: the KCU particle; kcu_drag_area:
    CD * A (m^2). Output, overwritten: tension (N, n) N, each segment's, from the ground up.
    """
    n_seg = nodes.shape[0] - 1
    for i in range(qpos.shape[0]):
        l0 = rest_length[i] / n_seg
        for k in range(n_seg):
            lo, hi = nodes[k], nodes[k + 1]
            r = [0.0, 0.0, 0.0]
            vl = [0.0, 0.0, 0.0]
            vh = [0.0, 0.0, 0.0]
            zl = 0.0
            for d in range(3):
                ph = reference[hi, d] + qpos[i, 3 * hi + d]
                vh[d] = qvel[i, 3 * hi + d]
                if lo >= 0:
                    pl = reference[lo, d] + qpos[i, 3 * lo + d]
                    vl[d] = qvel[i, 3 * lo + d]
                else:
                    pl = 0.0
                r[d] = ph - pl
                if d == 2:
                    zl = pl
                    zh = ph
            length = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
            t = 0.0
            if length > 1e-9:
                u0, u1, u2 = r[0] / length, r[1] / length, r[2] / length
                if length > l0:
                    rate = u0 * (vh[0] - vl[0]) + u1 * (vh[1] - vl[1]) + u2 * (vh[2] - vl[2])
                    t = max(0.0, (stiffness * (length - l0) + damping * rate) / l0)
                # drag at the midpoint
                f = profile_factor(profile, profile_dz, 0.5 * (zl + zh))
                w0 = wind_ref[i, 0] * f - 0.5 * (vl[0] + vh[0])
                w1 = wind_ref[i, 1] * f - 0.5 * (vl[1] + vh[1])
                w2 = wind_ref[i, 2] * f - 0.5 * (vl[2] + vh[2])
                along = w0 * u0 + w1 * u1 + w2 * u2
                w0, w1, w2 = w0 - along * u0, w1 - along * u1, w2 - along * u2
                speed = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
                q = 0.5 * air_density * drag_coefficient * diameter * length * speed * 0.5  # half per end
                force[i, 3 * hi] += q * w0 - t * u0
                force[i, 3 * hi + 1] += q * w1 - t * u1
                force[i, 3 * hi + 2] += q * w2 - t * u2
                if lo >= 0:
                    force[i, 3 * lo] += q * w0 + t * u0
                    force[i, 3 * lo + 1] += q * w1 + t * u1
                    force[i, 3 * lo + 2] += q * w2 + t * u2
            tension[i, k] = t
        # the KCU: a bluff body in the apparent wind at its height
        z = reference[kcu, 2] + qpos[i, 3 * kcu + 2]
        f = profile_factor(profile, profile_dz, z)
        w0 = wind_ref[i, 0] * f - qvel[i, 3 * kcu]
        w1 = wind_ref[i, 1] * f - qvel[i, 3 * kcu + 1]
        w2 = wind_ref[i, 2] * f - qvel[i, 3 * kcu + 2]
        speed = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        q = 0.5 * air_density * kcu_drag_area * speed
        force[i, 3 * kcu] += q * w0
        force[i, 3 * kcu + 1] += q * w1
        force[i, 3 * kcu + 2] += q * w2
