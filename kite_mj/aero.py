"""Per-slice lift and drag (the paper's Eqs. 3-5): one kernel, two doors.

`aero_forces` is the only implementation. It works on arrays with a leading
batch axis and serves both
  - `passive_callback(kite)`: a context manager installing a MuJoCo passive
    force callback (batch of 1) that reads the wind from `data.userdata[:3]`
    and adds the aero forces to `qfrc_passive`; for single rollouts, the
    viewer and dm_control;
  - the batched rollout, which calls the kernel between steps and writes the
    result to `qfrc_applied` (a Batch refuses Python callbacks).

Slice model (world frame, SI). For slice k between columns k and k+1:
  e  unit leading-edge direction (column k to k+1, right to left wingtip),
  c  unit chord, leading to trailing edge, made perpendicular to e,
  n  = c x e, the canopy normal on the suction side (away from the lines).
  Apparent wind  va = wind - (mean velocity of the slice's particles).
  Angle of attack  alpha = atan2(va.n, va.c), the angle of va's projection
  on the chord plane: positive when the air meets the pressure side (the
  side facing the lines).
  Lift  0.5 rho CL(alpha) |va|^2 A  along  unit(va) x e  (Eqs. 3-4 as
  written: perpendicular to va, on the suction side at positive CL).
  Drag  0.5 rho CD(alpha) |va|^2 A  along unit(va)  (Eq. 5).
  Spanwise flow: it adds to the dynamic pressure and to the drag, so a slice
  sliding along its span is damped; it does not change alpha, and it
  shortens the lift vector, |unit(va) x e| = cos(sweep angle), so a slice
  in pure spanwise flow makes drag only.
  The slice's force is shared by its particles so that it acts at the
  centre of pressure (KiteGeometry.pressure_centre, along the chord; half to
  each side of the slice); interior columns receive a share from both
  slices. The paper shares it equally (pressure_centre 0.5). The apparent
  wind is taken at the mean velocity of all the slice's particles.
"""

from __future__ import annotations

import contextlib
import math

import mujoco
import numba
import numpy as np

TINY = 1e-12


@numba.njit(cache=True, nogil=True)
def aero_forces(qpos, qvel, wind, reference, leading, trailing, members, shares, areas, air_density, polar,
                alpha_step,
                force, alpha_out, slice_force):
    """Aerodynamic forces on N kites.

    qpos, qvel: (N, 3P) particle displacements (m) and velocities (m/s).
    wind: (N, 3) m/s, world frame.
    reference: (P, 3) m, particle positions at qpos = 0.
    leading, trailing: (S, 2) int, each slice's leading/trailing-edge particles.
    members: (S, M) int, the particles sharing each slice's force;
    shares: (S, M) their shares of it (each row sums to 1).
    areas: (S,) m^2. air_density: kg/m^3.
    polar: (n, 3) rows of (alpha rad from -pi, CL, CD) on a grid of alpha_step.
    Outputs, overwritten: force (N, 3P) N per particle dof; alpha_out (N, S)
    rad; slice_force (N, S, 3) N, world frame.
    """
    n_kites = qpos.shape[0]
    n_slices = areas.shape[0]
    n_members = members.shape[1]
    n_table = polar.shape[0]
    e = np.empty(3)  # scratch, fully rewritten for every slice
    c = np.empty(3)
    va = np.empty(3)
    for i in range(n_kites):
        for j in range(force.shape[1]):
            force[i, j] = 0.0
        for s in range(n_slices):
            a0, a1 = leading[s, 0], leading[s, 1]
            b0, b1 = trailing[s, 0], trailing[s, 1]
            for k in range(3):
                pa0 = reference[a0, k] + qpos[i, 3 * a0 + k]
                pa1 = reference[a1, k] + qpos[i, 3 * a1 + k]
                pb0 = reference[b0, k] + qpos[i, 3 * b0 + k]
                pb1 = reference[b1, k] + qpos[i, 3 * b1 + k]
                e[k] = pa1 - pa0
                c[k] = 0.5 * (pb0 + pb1 - pa0 - pa1)
                v = 0.0
                for m in range(n_members):
                    v += qvel[i, 3 * members[s, m] + k]
                va[k] = wind[i, k] - v / n_members
            e_norm = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) + TINY
            for k in range(3):
                e[k] /= e_norm
            ce = c[0] * e[0] + c[1] * e[1] + c[2] * e[2]
            for k in range(3):
                c[k] -= ce * e[k]
            c_norm = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + TINY
            for k in range(3):
                c[k] /= c_norm
            nx = c[1] * e[2] - c[2] * e[1]
            ny = c[2] * e[0] - c[0] * e[2]
            nz = c[0] * e[1] - c[1] * e[0]
            speed2 = va[0] * va[0] + va[1] * va[1] + va[2] * va[2]
            if speed2 <= TINY:  # still air: no force (NaN passes on, so MuJoCo flags it)
                alpha_out[i, s] = 0.0
                for k in range(3):
                    slice_force[i, s, k] = 0.0
                continue
            speed = math.sqrt(speed2)
            alpha = math.atan2(va[0] * nx + va[1] * ny + va[2] * nz, va[0] * c[0] + va[1] * c[1] + va[2] * c[2])
            alpha_out[i, s] = alpha
            # linear interpolation in the table, alpha in [-pi, pi]
            x = (alpha - polar[0, 0]) / alpha_step
            lo = min(max(int(math.floor(x)), 0), n_table - 2)
            w = x - lo
            cl = polar[lo, 1] + w * (polar[lo + 1, 1] - polar[lo, 1])
            cd = polar[lo, 2] + w * (polar[lo + 1, 2] - polar[lo, 2])
            u0, u1, u2 = va[0] / speed, va[1] / speed, va[2] / speed
            # Eq. 4 as written: unit(va) x e, of length cos(sweep)
            l0 = u1 * e[2] - u2 * e[1]
            l1 = u2 * e[0] - u0 * e[2]
            l2 = u0 * e[1] - u1 * e[0]
            q = 0.5 * air_density * speed2 * areas[s]
            f0 = q * (cl * l0 + cd * u0)
            f1 = q * (cl * l1 + cd * u1)
            f2 = q * (cl * l2 + cd * u2)
            slice_force[i, s, 0] = f0
            slice_force[i, s, 1] = f1
            slice_force[i, s, 2] = f2
            for m in range(n_members):
                p = members[s, m]
                share = shares[s, m]
                force[i, 3 * p] += f0 * share
                force[i, 3 * p + 1] += f1 * share
                force[i, 3 * p + 2] += f2 * share


class AeroKernel:
    """The kite's constants bound to `aero_forces`, with output buffers for N kites."""

    def __init__(self, kite, n_kites: int):
        self.constants = (
            kite.reference_positions,
            kite.slice_leading_edge,
            kite.slice_trailing_edge,
            kite.slice_members,
            kite.slice_member_shares,
            kite.slice_areas,
            float(kite.geometry.air_density),
            kite.polar.table,
            kite.polar.alpha_step,
        )
        self.force = np.zeros((n_kites, kite.model.nv))
        self.alpha = np.zeros((n_kites, kite.geometry.n_slices))
        self.slice_force = np.zeros((n_kites, kite.geometry.n_slices, 3))

    def __call__(self, qpos: np.ndarray, qvel: np.ndarray, wind: np.ndarray, force: np.ndarray | None = None):
        """Compute into `force` (default self.force), (N, nv); returns it."""
        out = self.force if force is None else force
        aero_forces(qpos, qvel, wind, *self.constants, out, self.alpha, self.slice_force)
        return out


@contextlib.contextmanager
def passive_callback(kite):
    """Install the aero forces as MuJoCo's (process-global) passive callback.

    Inside the block every mj_step/mj_forward of `kite.model` adds the aero
    forces for the wind in data.userdata[:3] (m/s, world frame) to
    qfrc_passive. The previous callback is restored on exit, whatever happens.
    The kernel's latest angles of attack and slice forces stay readable on
    the yielded AeroKernel (batch of 1).
    """
    kernel = AeroKernel(kite, 1)
    nv = kite.model.nv
    views = {}  # id(data) -> (data, its arrays): MjData hands out new views on each access

    def add_aero(m, d):
        if m.nv != nv:
            return  # another model stepped inside the block: not this kite (copies of it are)
        cached = views.get(id(d))
        if cached is None or cached[0] is not d:
            cached = views[id(d)] = (d, d.qpos[None, :], d.qvel[None, :], d.userdata[None, :3], d.qfrc_passive)
        _, qpos, qvel, wind, passive = cached
        kernel(qpos, qvel, wind)
        passive += kernel.force[0]

    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(add_aero)
    try:
        yield kernel
    finally:
        mujoco.set_mjcb_passive(previous)
