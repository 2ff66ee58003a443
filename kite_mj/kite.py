"""The compiled kite: MjModel plus every id and constant the simulation needs.

Names are resolved to ids here, once; the rest of the package uses the arrays
of a `Kite` instead of index arithmetic. The particle state is laid out as
qpos = (positions - reference positions).ravel(), qvel = velocities.ravel(),
one (x, y, z) slide-joint triple per particle in particle order; `Kite`
checks that layout on construction.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib

import mujoco
import numpy as np

from kite_mj.geometry import KiteGeometry
from kite_mj.mjcf import build_spec
from kite_mj.polar import Polar, polar_path

LINES = ("front_left", "front_right", "rear_left", "rear_right")
REAR_LEFT, REAR_RIGHT = 2, 3


def slice_areas(positions: np.ndarray, leading: np.ndarray, trailing: np.ndarray) -> np.ndarray:
    """(S,) m^2: each slice's leading-edge segment times its mean chord (positions (P, 3) m;
    leading, trailing (S, 2) particle indices), the area the aero kernel's slices carry."""
    span = positions[leading[:, 1]] - positions[leading[:, 0]]
    chord = 0.5 * (positions[trailing[:, 0]] + positions[trailing[:, 1]] - positions[leading[:, 0]]
                   - positions[leading[:, 1]])
    return np.linalg.norm(np.cross(span, chord), axis=1)


@dataclasses.dataclass(frozen=True, eq=False)
class Kite:
    """A kite model ready to fly. Build one with `Kite.build(geometry)`."""

    geometry: KiteGeometry
    polar: Polar
    model: mujoco.MjModel
    xml: str

    @classmethod
    def build(cls, geometry: KiteGeometry = KiteGeometry(), polar: Polar | None = None) -> "Kite":
        """Compile `geometry`; its polar file unless `polar` is given."""
        spec = build_spec(geometry)
        model = spec.compile()
        kite = cls(geometry, polar or Polar.load(polar_path(geometry.polar)), model, spec.to_xml())
        kite._check_layout()
        return kite

    def _check_layout(self) -> None:
        g, m = self.geometry, self.model
        for r in range(g.n_rows):
            for c in range(g.n_cols):
                p = g.particle_index(r, c)
                for k, axis in enumerate("xyz"):
                    jid = m.joint(f"{g.particle_name(r, c)}_{axis}").id
                    if m.jnt_qposadr[jid] != 3 * p + k or m.jnt_dofadr[jid] != 3 * p + k:
                        raise RuntimeError("kite model does not have the particle-major slide-joint layout")
        if m.nq != 3 * g.n_particles or m.nv != 3 * g.n_particles:
            raise RuntimeError("kite model has degrees of freedom other than the particles'")

    @property
    def model_hash(self) -> str:
        """sha256 of what a run was flown on: the MJCF, the polar table and the
        aero settings that live outside the MJCF."""
        h = hashlib.sha256(self.xml.encode())
        h.update(self.polar.table.tobytes())
        g = self.geometry
        h.update(repr((g.pressure_centre, g.air_density)).encode())
        if g.elastic_lines:  # outside the MJCF too; absent for inextensible lines (older hashes hold)
            h.update(repr((g.line_stiffness, g.line_damping)).encode())
            if g.line_model != "explicit":  # absent for the first model (its hashes hold)
                h.update(g.line_model.encode())
        return h.hexdigest()

    @property
    def n_particles(self) -> int:
        return self.geometry.n_particles

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @functools.cached_property
    def reference_positions(self) -> np.ndarray:
        """(P, 3) m, world frame: particle positions at qpos = 0 (zenith)."""
        g = self.geometry
        ids = [self.model.body(g.particle_name(r, c)).id for r in range(g.n_rows) for c in range(g.n_cols)]
        return np.ascontiguousarray(self.model.body_pos[ids])

    @functools.cached_property
    def particle_masses(self) -> np.ndarray:
        """(P,) kg, read back from the compiled model."""
        g = self.geometry
        ids = [self.model.body(g.particle_name(r, c)).id for r in range(g.n_rows) for c in range(g.n_cols)]
        return self.model.body_mass[ids].copy()

    @functools.cached_property
    def slice_leading_edge(self) -> np.ndarray:
        """(S, 2) int: the leading-edge particles of each slice, right to left."""
        g = self.geometry
        return np.array([[g.particle_index(0, k), g.particle_index(0, k + 1)] for k in range(g.n_slices)])

    @functools.cached_property
    def slice_trailing_edge(self) -> np.ndarray:
        """(S, 2) int: the trailing-edge particles of each slice."""
        g = self.geometry
        return np.array([[g.particle_index(-1, k), g.particle_index(-1, k + 1)] for k in range(g.n_slices)])

    @functools.cached_property
    def slice_members(self) -> np.ndarray:
        """(S, 2 * n_rows) int: the particles that share each slice's force."""
        g = self.geometry
        return np.array(
            [[g.particle_index(r, c) for r in range(g.n_rows) for c in (k, k + 1)] for k in range(g.n_slices)]
        )

    @functools.cached_property
    def slice_member_shares(self) -> np.ndarray:
        """(S, 2 * n_rows): each member's share of its slice's force (sums to 1).

        Half of the row's share (KiteGeometry.row_force_shares) to each of the
        slice's two columns, in the order of slice_members.
        """
        rows = np.repeat(self.geometry.row_force_shares() / 2, 2)
        return np.tile(rows, (self.geometry.n_slices, 1))

    @functools.cached_property
    def slice_areas(self) -> np.ndarray:
        """(S,) m^2: leading-edge segment length times chord, at the build pose."""
        return slice_areas(self.reference_positions, self.slice_leading_edge, self.slice_trailing_edge)

    @functools.cached_property
    def line_tendon_ids(self) -> np.ndarray:
        """(4,) int: tendon ids of LINES."""
        return np.array([self.model.tendon(name).id for name in LINES])

    @functools.cached_property
    def line_tether_particles(self) -> np.ndarray:
        """(4,) int: the particle each line of LINES is tied to."""
        lines = self.geometry.lines()
        return np.array([self.geometry.particle_index(*lines[name][0]) for name in LINES])

    @functools.cached_property
    def line_anchor_positions(self) -> np.ndarray:
        """(4, 3) m, world frame: the ground end of each line of LINES."""
        lines = self.geometry.lines()
        return np.array([self.model.site(lines[name][1]).pos for name in LINES])

    @functools.cached_property
    def line_rest_lengths(self) -> np.ndarray:
        """(4,) m: each line's length limit with the steering motor centred."""
        return self.model.tendon_range[self.line_tendon_ids, 1].copy()

    @functools.cached_property
    def tension_sensor_adr(self) -> np.ndarray:
        """(4,) int: sensordata index of each line's tension (N); inextensible lines only."""
        if self.geometry.elastic_lines:
            raise ValueError("elastic lines have no tension sensor: kite_mj.tether computes their tension")
        return np.array([self.model.sensor_adr[self.model.sensor(f"tension_{name}").id] for name in LINES])

    @functools.cached_property
    def zenith_key(self) -> np.ndarray:
        """(nq,) the zenith start: every particle at its reference position."""
        return np.zeros(self.model.nq)
