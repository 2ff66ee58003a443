"""The Kitepower / TU Delft V3 (25 m^2 LEI kite) as a kite_mj model: canopy, bridle, KCU, tether chain.

Every number is in `V3Geometry`, with its source beside it; models/v3/README.md gathers them.

Body frame of the kite (used to place it): x forward (trailing to leading edge), z up (from the KCU to the
canopy, away from the tether), y = z x x, the kite's own left. The Surfplan export models/v3/V3D_3d.txt gives
each rib's leading- and trailing-edge points in (X span, Y up, Z forward) = body (y, z, x), metres.

Particles, in qpos order (slide-joint triples, as kite_mj.kite lays them out):
  - canopy: row 0 the leading edge, row 1 the trailing edge, each `len(V3Geometry.ribs)` columns from the
    kite's left tip (body +y) to its right tip, as the aero kernel's slices need (n = chord x span points
    away from the lines); the canopy's links are equality-held tendons, as the default kite's;
  - the KCU (kite control unit) point mass at the bridle point, 10.3 m below the canopy's centre of mass;
  - the tether's inner nodes, from the ground up (kite_mj.tether_chain).
Bridle: one-way length-limited tendons from the KCU to the canopy, front (power) lines to leading-edge
columns, rear (steering) lines to trailing-edge columns. The power tape lengthens all rear lines (depower,
pitching the wing down), the steering tapes lengthen one side's rear lines and shorten the other's.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import pathlib

import mujoco
import numpy as np

from kite_mj.kite import slice_areas
from kite_mj.polar import Polar

V3_DIR = pathlib.Path(__file__).resolve().parent.parent / "models" / "v3"
RIBS_FILE = V3_DIR / "V3D_3d.txt"
POLAR_FILE = V3_DIR / "polar_v3.csv"


def read_ribs(path: pathlib.Path = RIBS_FILE) -> tuple[np.ndarray, np.ndarray]:
    """(24, 3) leading-edge and (24, 3) trailing-edge points, body frame (x fwd, y left, z up), m."""
    lines = pathlib.Path(path).read_text(encoding="latin-1").splitlines()
    try:
        start = next(i for i, s in enumerate(lines) if s.strip().startswith("3d rib positions")) + 3
        count = int(lines[start - 1])
    except (StopIteration, ValueError):
        raise ValueError(f"{path}: no '3d rib positions' table (a Surfplan 3-D export)") from None
    rows = [[float(v.replace(",", ".")) for v in s.split(";")[:6]] for s in lines[start:start + count]]
    surf = np.array(rows)
    to_body = lambda p: np.stack([p[:, 2], p[:, 0], p[:, 1]], axis=1)  # (X, Y, Z) -> (x=Z, y=X, z=Y)
    return to_body(surf[:, :3]), to_body(surf[:, 3:6])


@dataclasses.dataclass(frozen=True)
class V3Geometry:
    """The V3 model's numbers (SI). Sources: models/v3/README.md and the comments here."""

    # Ribs used as particle columns (indices into the 24 Surfplan ribs, left tip to right tip); 'c' is the
    # synthetic centre rib, the mean of ribs 11 and 12 (the kite has no centre rib: 24 is even).
    ribs: tuple = (0, 3, 6, 9, "c", 14, 17, 20, 23)
    # 14.2 kg wing: 11 kg canopy + 3.2 kg canopy-mounted sensors (flight data README; EKF-AWE
    # system_flown_2019.yaml). The chordwise share: the wing's centre of mass lies at 54 % of the chord
    # (TUDELFT_V3_KITE properties.yaml, cog_wing_x_dir_percent), so 46 % on the leading-edge row.
    wing_mass: float = 14.2
    leading_edge_share: float = 0.46
    # KCU 19.2 kg + 2.8 kg onboard turbine (flight data README); at the bridle point (EKF-AWE puts the KCU's
    # centre of mass there), 10.3 m below the wing's centre of mass and 0.0413 m behind it (EKF-AWE).
    kcu_mass: float = 22.0
    kcu_below_cg: float = 10.3
    kcu_behind_cg: float = 0.0413
    # KCU drag: 0.25 m^2 frontal area (flight data README) with CD 1.0, a bluff cylinder broadside
    # (Hoerner, Fluid-Dynamic Drag, 1965, ch. 3). The bridle's own drag, 79.5 m of 2.85 mm lines (EKF-AWE),
    # CD 1.0 normal to the flow, is lumped into the same point: 0.227 m^2.
    kcu_area: float = 0.25
    kcu_drag_coefficient: float = 1.0
    # Drag that grows with load: load_drag_area m^2 of drag area at the KCU per kN of tether tension (at the
    # KCU, low-passed with time constant load_drag_time s) above load_drag_onset N, and less below it, the
    # KCU's drag area never below zero (never a thrust relative to the air). A soft wing
    # deforms under load and its glide ratio falls (Oehler & Schmehl 2019, "Aerodynamic characterization of
    # a soft kite by in situ flow measurement", Wind Energ. Sci. 4): in the given cycles' reel-out the
    # measured tangential-over-radial apparent wind falls from 5.6 to 4.0 as the wind rises while the
    # rigid model's stays at about 4.5, and the resultant force coefficient matches within 6 % on every
    # cycle (docs/v3.md, "Where the force error comes from"). 0: off. The KCU is the bridle's pivot, so the
    # drag there does not pitch the canopy (extra canopy drag does, and raises its lift). FITTED on all 29
    # given cycles (`python scripts/measure_v3.py --load-drag-fit FLIGHTDATA`, docs/v3.md, "The
    # load-dependent drag"): of 0.5, 0.75 and 1.0 m^2/kN about 3 kN (the given cycles' median reel-out
    # force), 0.75 put the most cycles' reel-out force within 10 %. Below 2.36 kN the KCU's drag is zero: a
    # lumped correction of the whole system's drag, not a model of the KCU's; that lower branch has no
    # physical source (it is what cured the light-wind crashes). The 0.5 s settling time is assumed.
    load_drag_area: float = 0.75
    load_drag_onset: float = 3000.0
    load_drag_time: float = 0.5
    # The law is the powered wing's: it acts while the depower is below load_drag_depower (the flight set
    # 0.22 in traction and 0.30 in reel-in); at and above it the KCU has its own drag only. Measured
    # ungated, it took the reel-in force error from +11 % to +36 % (median of the cycles flown).
    load_drag_depower: float = 0.26
    # Drag area (m^2) added at the KCU while depowered (depower at or above load_drag_depower): a lumped
    # correction of the depowered soft wing's drag, as the load drag is of the powered one's. 0: off (the
    # default). Why one is wanted: in the kite's own measured wind (windprofile 'kite-profile') the
    # replayed reel-in flies at 19-23 m/s of airspeed where the real kite flies at 16-17 m/s, with less
    # force per dynamic pressure: the rigid model's depowered glide ratio is too high (docs/v3.md, "The wind
    # the kite measured"). Not fitted into the default.
    depowered_drag_area: float = 0.0
    bridle_line_length: float = 79.5
    bridle_line_diameter: float = 0.00285
    # Bridle attachments: columns (indices into `ribs`) of the front lines (leading edge) and of the rear
    # lines (trailing edge), each side; the V3's bridle spreads over all struts (Surfplan 3d Bridle), so
    # two attachments a side on each edge, at the struts near a quarter and three quarters of the half span.
    front_columns: tuple = (1, 3, 5, 7)
    rear_left_columns: tuple = (1, 3)
    rear_right_columns: tuple = (5, 7)
    # Tapes (SymbolicAWEModels.jl, V3 KCU calibration constants, J. Poland and B. van de Lint 2025, from
    # the KCU documentation): the depower tape runs 5.0 m over 0-100 %, each steering tape +-1.4 m at
    # +-100 % (the flight data's convention). How much of the depower tape reaches the rear lines: FITTED,
    # 0.75, between the two readings of the sources: through a pulley, half (KiteViewer's KCU_Sim, U.
    # Fechner), or all of it (SymbolicAWEModels.jl's tape segment). The design shape (the Surfplan export)
    # is taken as the kite at 23.6 % depower (KiteModels.jl's default settings, depower_offset 23.6, "the kite
    # is fully powered": its 10.2 m^2 kite on Kitepower's KCU1; the snapshot read has no V3 settings).
    depower_tape_range: float = 5.0
    depower_pulley_ratio: float = 0.75
    steering_tape_range: float = 1.4
    # Which lines a steering input moves. 'rear': the tapes as built, the rear lines of each side (+- the
    # tape). 'roll': each side's front and rear lines together (+- the tape), a sideways shift of the bridle
    # point that rolls the kite: the default, because this canopy is rigid. The real V3's steering line
    # twists the flexible wing's tips; on the rigid canopy the rear-only input also moves the bridle point
    # aft, raising the angle of attack on the pulled side, and stalled it at 0.2 of the range before it
    # turned the kite fast enough to follow the measured path (docs/v3.md, "Steering").
    steering_mode: str = "roll"
    design_depower: float = 0.236
    # Rig trim (m): added to every rear line's design length, positive pitching the wing down. FITTED with the
    # depower ratio above, on the damped bridle at 2 ms (below): 0 (the Surfplan shape at 23.6 % depower)
    # flew cycle 13 stalled; of trims 0.175-0.375 m x ratios 0.5, 0.75, 1.0 and then 0.19-0.21 m x 0.625,
    # 0.75, 0.875, (0.19, 0.75) gave the smallest sum of the reel-out and reel-in force errors on cycles 13
    # and 43 (docs/v3.md, "What was fitted"). The 27 other cycles did not.
    rig_trim: float = 0.19
    # Tether: 10 mm Dyneema SK78, 724 kg/m^3, E = 0.85 GPa (flight data README; EKF-AWE's as-flown
    # configuration). The flight's own stretch says stiffer (EA above about 170 kN, not 66.8), but the
    # rig trim and the load drag were fitted on this one, and a stiffer tether without a refit fits
    # worse (docs/v3.md, "The force's swings"): kept until a refit. Damping per unit length:
    # KiteModels.jl's 473 N s for its 4 mm tether, scaled by the cross-section (10/4)^2.
    # CD 0.958 (KiteModels.jl's cd_tether).
    tether_diameter: float = 0.010
    tether_density: float = 724.0
    tether_modulus: float = 0.85e9
    tether_damping: float = 473.0 * (10.0 / 4.0) ** 2
    tether_drag_coefficient: float = 0.958
    # Number of tether segments: chosen by measurement (scripts/measure_v3.py --segments: the mean
    # ground force changes by 0.06 % from 8 to 12 segments; 16 and more, stepped explicitly at 2 ms,
    # do not converge; docs/v3.md, "Model notes").
    tether_segments: int = 8
    # Length of the tether in the build pose (m); a replay sets the real one.
    build_tether_length: float = 250.0
    # The canopy's constraints as the default kite's (models/README.md). Timestep 2 ms, half the paper's: at
    # 4 ms the bridle's soft one-way limits make energy (a line snapping taut is pushed back with more than
    # it gave: +9 kJ on cycle 13 with the damped bridle below), at 2 ms they dissipate (-3 kJ; docs/v3.md,
    # "Energy"). A replay costs twice the steps.
    timestep: float = 0.002
    gravity: float = 9.81
    air_density: float = 1.225  # ISA sea level; the flight: 15 C at sea level (1.225)
    solref: tuple = (0.008, 1.0)
    # The bridle lines' one-way limits (MuJoCo solref: time constant s, damping ratio); None: `solref`.
    # Damped, 4: with `solref`'s ratio 1 the canopy bounced on its inextensible bridle at about 27 Hz (cycle
    # 58: lines slack 25-97 % of the time, the centre angle of attack +-4 deg), and the KCU's tapes, moving
    # taut and slack lines, pumped in 155 kJ on cycle 13, 0.9 times the winch's energy (docs/v3.md,
    # "The bridle's chatter", "Energy"). A real bridle (82 elastic lines) does not chatter.
    bridle_solref: tuple | None = (0.008, 4.0)
    solimp: tuple = (0.99, 0.999, 0.001, 0.5, 2.0)
    # Where along the chord the slice force acts (fraction from the leading edge): the quarter chord, as
    # the default kite (thin-airfoil theory). The V3 polar: scripts/make_v3_polar.py.
    pressure_centre: float = 0.25
    polar: str = str(POLAR_FILE)

    def __post_init__(self):
        for f in dataclasses.fields(self):  # 2 and 2.0 are one model, and one model hash
            value = getattr(self, f.name)
            if f.type in ("float", float) and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
        problems = []
        if len(self.ribs) < 3:
            problems.append("need at least 3 rib columns")
        if not 0 < self.leading_edge_share < 1:
            problems.append(f"leading_edge_share must be in (0, 1), got {self.leading_edge_share}")
        if self.steering_mode not in ("rear", "roll"):
            problems.append(f"steering_mode must be 'rear' or 'roll', got {self.steering_mode!r}")
        if self.tether_segments < 1:
            problems.append(f"tether_segments must be >= 1, got {self.tether_segments}")
        for name in ("wing_mass", "kcu_mass", "tether_diameter", "tether_modulus", "build_tether_length",
                     "timestep"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        if not (self.load_drag_area >= 0 and self.load_drag_onset >= 0 and self.load_drag_time > 0
                and 0 <= self.load_drag_depower <= 1 and 0 <= self.depowered_drag_area < math.inf):
            problems.append("need load_drag_area >= 0 m^2/kN, load_drag_onset >= 0 N, load_drag_time > 0 s, "
                            "load_drag_depower in [0, 1] and a finite depowered_drag_area >= 0 m^2, got "
                            f"{self.load_drag_area}, {self.load_drag_onset}, {self.load_drag_time}, "
                            f"{self.load_drag_depower}, {self.depowered_drag_area}")
        cols = len(self.ribs)
        for name in ("front_columns", "rear_left_columns", "rear_right_columns"):
            if any(not 0 <= c < cols for c in getattr(self, name)):
                problems.append(f"{name} must index the {cols} columns")
        if problems:
            raise ValueError("invalid V3Geometry: " + "; ".join(problems))

    # --- what KiteSim reads (KiteGeometry's names): the bridle is inextensible (MuJoCo's one-way limits);
    # the tether's elasticity is kite_mj.tether_chain's, outside KiteSim's four 'lines'
    elastic_lines = False
    line_stiffness = None
    line_damping = 0.0

    # --- what the aero kernel reads (KiteGeometry's names)
    @property
    def n_rows(self) -> int:
        return 2

    @property
    def n_cols(self) -> int:
        return len(self.ribs)

    @property
    def n_slices(self) -> int:
        return self.n_cols - 1

    @property
    def n_canopy(self) -> int:
        return 2 * self.n_cols

    @property
    def kcu_index(self) -> int:
        return self.n_canopy

    @property
    def n_particles(self) -> int:
        return self.n_canopy + 1 + (self.tether_segments - 1)

    @property
    def tether_area(self) -> float:
        return math.pi * self.tether_diameter ** 2 / 4

    @property
    def tether_stiffness(self) -> float:
        """EA, N."""
        return self.tether_modulus * self.tether_area

    @property
    def tether_mass_per_length(self) -> float:
        return self.tether_density * self.tether_area

    @property
    def kcu_drag_area(self) -> float:
        """CD A of the KCU plus the bridle lines, m^2."""
        return self.kcu_drag_coefficient * (self.kcu_area + self.bridle_line_length * self.bridle_line_diameter)

    def particle_name(self, row: int, col: int) -> str:
        return f"canopy_r{row}_c{col}"

    def particle_index(self, row: int, col: int) -> int:
        return (row % 2) * self.n_cols + col

    def canopy_body(self) -> np.ndarray:
        """(2, n_cols, 3) m, body frame, origin at the bridle point (KCU)."""
        le, te = read_ribs()
        pick = lambda pts, r: 0.5 * (pts[11] + pts[12]) if r == "c" else pts[int(r)]
        pos = np.array([[pick(le, r) for r in self.ribs], [pick(te, r) for r in self.ribs]])
        masses = self.canopy_masses()
        cg = np.einsum("rc,rcd->d", masses, pos) / masses.sum()
        kcu = cg + np.array([-self.kcu_behind_cg, 0.0, -self.kcu_below_cg])
        return pos - kcu

    def canopy_masses(self) -> np.ndarray:
        """(2, n_cols) kg: each row's share of the wing mass, by each column's share of the leading edge."""
        le, _ = read_ribs()
        pick = lambda r: 0.5 * (le[11] + le[12]) if r == "c" else le[int(r)]
        pts = np.array([pick(r) for r in self.ribs])
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        span = np.zeros(len(pts))
        span[:-1] += seg / 2
        span[1:] += seg / 2
        w = span / span.sum()
        return np.stack([self.leading_edge_share * w, (1 - self.leading_edge_share) * w]) * self.wing_mass

    def links(self) -> list:
        """Canopy links (pairs of (row, col)), as the default kite's (kite_mj.geometry.KiteGeometry.links)."""
        n = self.n_cols
        pairs = [((r, c), (r, c + 1)) for r in range(2) for c in range(n - 1)]
        pairs += [((0, c), (1, c)) for c in range(n)]
        pairs += [p for c in range(n - 1) for p in (((0, c), (1, c + 1)), ((0, c + 1), (1, c)))]
        pairs += [((r, c), (r, c + 2)) for r in range(2) for c in range(n - 2)]
        return pairs

    def bridle(self) -> dict[str, tuple[int, int]]:
        """Bridle line name -> canopy (row, col)."""
        out = {f"front_c{c}": (0, c) for c in self.front_columns}
        out |= {f"rear_left_c{c}": (1, c) for c in self.rear_left_columns}
        out |= {f"rear_right_c{c}": (1, c) for c in self.rear_right_columns}
        return out


def build_spec(g: V3Geometry = V3Geometry()) -> mujoco.MjSpec:
    """The V3 model in its build pose: the tether straight up along z, the kite above it facing -x."""
    spec = mujoco.MjSpec()
    spec.modelname = "kite_v3"
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = g.timestep
    opt.gravity = [0.0, 0.0, -g.gravity]
    # as the default kite (kite_mj.mjcf): Euler + Newton, no contacts, no autoreset, no islands
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = 10
    opt.tolerance = 1e-8
    opt.disableflags = (int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
                        | int(mujoco.mjtDisableBit.mjDSBL_ISLAND))
    world = spec.worldbody
    world.add_site(name="ground_station", pos=[0, 0, 0], size=[0.2, 0, 0])
    # body -> world in the build pose: facing upwind (-x), the kite's left at -y, up +z (as the default kite)
    to_world = np.diag([-1.0, -1.0, 1.0])
    top = g.build_tether_length
    canopy = g.canopy_body() @ to_world.T + np.array([0.0, 0.0, top])
    masses = g.canopy_masses()
    seg_mass = g.tether_mass_per_length * g.build_tether_length / g.tether_segments

    def particle(name, pos, mass, size):
        body = world.add_body(name=name, pos=[float(v) for v in pos])
        for axis, label in zip(([1, 0, 0], [0, 1, 0], [0, 0, 1]), "xyz"):
            body.add_joint(name=f"{name}_{label}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        body.add_site(name=name, size=[0.05, 0, 0])
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[size, 0, 0], mass=float(mass),
                      contype=0, conaffinity=0)

    for r in range(2):
        for c in range(g.n_cols):
            particle(g.particle_name(r, c), canopy[r, c], masses[r, c], 0.1)
    # the KCU carries half the top segment's mass, each node a whole segment's
    particle("kcu", [0, 0, top], g.kcu_mass + seg_mass / 2, 0.3)
    for k in range(g.tether_segments - 1):
        particle(f"tether_{k}", [0, 0, top * (k + 1) / g.tether_segments], seg_mass, 0.05)

    for a, b in g.links():
        name = f"link_r{a[0]}_c{a[1]}__r{b[0]}_c{b[1]}"
        t = spec.add_tendon(name=name, width=0.02)
        t.wrap_site(g.particle_name(*a))
        t.wrap_site(g.particle_name(*b))
        spec.add_equality(name=name, type=mujoco.mjtEq.mjEQ_TENDON, objtype=mujoco.mjtObj.mjOBJ_TENDON,
                          name1=name, solref=list(g.solref), solimp=list(g.solimp))
    for name, (r, c) in g.bridle().items():
        length = float(np.linalg.norm(canopy[r, c] - np.array([0.0, 0.0, top])))
        t = spec.add_tendon(name=name, limited=mujoco.mjtLimited.mjLIMITED_TRUE, range=[0.0, length],
                            solref_limit=list(g.bridle_solref or g.solref), solimp_limit=list(g.solimp), width=0.01)
        t.wrap_site("kcu")
        t.wrap_site(g.particle_name(r, c))
        spec.add_sensor(name=f"tension_{name}", type=mujoco.mjtSensor.mjSENS_TENDONLIMITFRC,
                        objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=name)
    return spec


@dataclasses.dataclass(frozen=True, eq=False)
class V3Kite:
    """The compiled V3 with the ids and constants the kernels read (kite_mj.kite.Kite's names)."""

    geometry: V3Geometry
    polar: Polar
    model: mujoco.MjModel
    xml: str

    @classmethod
    def build(cls, geometry: V3Geometry = V3Geometry(), polar: Polar | None = None) -> "V3Kite":
        spec = build_spec(geometry)
        model = spec.compile()
        kite = cls(geometry, polar or Polar.load(geometry.polar), model, spec.to_xml())
        if model.nq != 3 * geometry.n_particles or model.nv != model.nq:
            raise RuntimeError("V3 model has degrees of freedom other than its particles'")
        return kite

    @property
    def model_hash(self) -> str:
        h = hashlib.sha256(self.xml.encode())
        h.update(self.polar.table.tobytes())
        g = self.geometry
        h.update(repr((g.pressure_centre, g.air_density, g.tether_stiffness, g.tether_damping,
                       g.tether_drag_coefficient, g.kcu_drag_area, g.depower_tape_range, g.depower_pulley_ratio,
                       g.steering_tape_range, g.design_depower, g.rig_trim, g.steering_mode)).encode())
        if g.load_drag_area:  # (without it, the hash of the models before it existed)
            h.update(repr((g.load_drag_area, g.load_drag_onset, g.load_drag_time, g.load_drag_depower)).encode())
        if g.depowered_drag_area:  # (likewise; its gate is load_drag_depower, hashed above when the load drag is on)
            h.update(repr(("depowered_drag_area", g.depowered_drag_area)
                          + (() if g.load_drag_area else (g.load_drag_depower,))).encode())
        return h.hexdigest()

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @functools.cached_property
    def reference_positions(self) -> np.ndarray:
        names = ([self.geometry.particle_name(r, c) for r in range(2) for c in range(self.geometry.n_cols)]
                 + ["kcu"] + [f"tether_{k}" for k in range(self.geometry.tether_segments - 1)])
        return np.ascontiguousarray(self.model.body_pos[[self.model.body(n).id for n in names]])

    @functools.cached_property
    def body_ids(self) -> np.ndarray:
        names = ([self.geometry.particle_name(r, c) for r in range(2) for c in range(self.geometry.n_cols)]
                 + ["kcu"] + [f"tether_{k}" for k in range(self.geometry.tether_segments - 1)])
        return np.array([self.model.body(n).id for n in names])

    @property
    def n_particles(self) -> int:
        return self.geometry.n_particles

    @functools.cached_property
    def slice_leading_edge(self) -> np.ndarray:
        n = self.geometry.n_cols
        return np.array([[k, k + 1] for k in range(n - 1)])

    @functools.cached_property
    def slice_trailing_edge(self) -> np.ndarray:
        n = self.geometry.n_cols
        return np.array([[n + k, n + k + 1] for k in range(n - 1)])

    @functools.cached_property
    def slice_members(self) -> np.ndarray:
        n = self.geometry.n_cols
        return np.array([[k, k + 1, n + k, n + k + 1] for k in range(n - 1)])

    @functools.cached_property
    def slice_member_shares(self) -> np.ndarray:
        pc = self.geometry.pressure_centre
        row = np.array([(1 - pc) / 2, (1 - pc) / 2, pc / 2, pc / 2])
        return np.tile(row, (self.geometry.n_slices, 1))

    @functools.cached_property
    def slice_areas(self) -> np.ndarray:
        return slice_areas(self.reference_positions, self.slice_leading_edge, self.slice_trailing_edge)

    # --- KiteSim's four 'lines' (kite_mj.sim.LineConstants, kite_mj.kite.LINES order: front left, front right,
    # rear left, rear right): the outermost bridle lines of each group, seen from the ground station. KiteSim
    # reads their tensions and angles (its readings, unused by the replay) and books the aero force along
    # the direction from the ground station to them.
    @functools.cached_property
    def line_tendon_ids(self) -> np.ndarray:
        g = self.geometry
        names = (f"front_c{g.front_columns[0]}", f"front_c{g.front_columns[-1]}",
                 f"rear_left_c{g.rear_left_columns[0]}", f"rear_right_c{g.rear_right_columns[-1]}")
        return np.array([self.model.tendon(n).id for n in names])

    @functools.cached_property
    def line_tether_particles(self) -> np.ndarray:
        g = self.geometry
        return np.array([g.particle_index(0, g.front_columns[0]), g.particle_index(0, g.front_columns[-1]),
                         g.particle_index(1, g.rear_left_columns[0]), g.particle_index(1, g.rear_right_columns[-1])])

    @functools.cached_property
    def line_anchor_positions(self) -> np.ndarray:
        return np.zeros((4, 3))  # the ground station

    @functools.cached_property
    def line_rest_lengths(self) -> np.ndarray:
        return self.model.tendon_range[self.line_tendon_ids, 1].copy()

    @functools.cached_property
    def tension_sensor_adr(self) -> np.ndarray:
        names = [self.model.tendon(int(t)).name for t in self.line_tendon_ids]
        return np.array([self.model.sensor_adr[self.model.sensor(f"tension_{n}").id] for n in names])

    @functools.cached_property
    def chain_nodes(self) -> np.ndarray:
        """(n_segments + 1,) the tether chain from the ground: -1 (anchor), nodes, the KCU."""
        g = self.geometry
        return np.array([-1] + [g.kcu_index + 1 + k for k in range(g.tether_segments - 1)] + [g.kcu_index])

    @functools.cached_property
    def bridle_tendon_ids(self) -> dict[str, np.ndarray]:
        g = self.geometry
        ids = lambda cols, kind: np.array([self.model.tendon(f"{kind}_c{c}").id for c in cols])
        return {"front": ids(g.front_columns, "front"), "rear_left": ids(g.rear_left_columns, "rear_left"),
                "rear_right": ids(g.rear_right_columns, "rear_right")}

    @functools.cached_property
    def bridle_rest_lengths(self) -> np.ndarray:
        """(ntendon,) the build lengths (design shape, design depower, no steering)."""
        return self.model.tendon_range[:, 1].copy()

    def tape_offsets(self, depower: float, steering: float) -> tuple[float, float]:
        """(left, right) rear-line lengthening (m) at depower (fraction) and steering (fraction)."""
        g = self.geometry
        d = (depower - g.design_depower) * g.depower_tape_range * g.depower_pulley_ratio + g.rig_trim
        s = steering * g.steering_tape_range
        return d + s, d - s

    @functools.cached_property
    def bridle_groups(self) -> tuple[np.ndarray, ...]:
        """Tendon ids: front left, front right, rear left, rear right (left: the kite's own, body +y)."""
        g = self.geometry
        half = g.n_cols // 2
        fl = np.array([self.model.tendon(f"front_c{c}").id for c in g.front_columns if c < half])
        fr = np.array([self.model.tendon(f"front_c{c}").id for c in g.front_columns if c > half])
        return fl, fr, self.bridle_tendon_ids["rear_left"], self.bridle_tendon_ids["rear_right"]

    def set_bridle(self, tendon_range: np.ndarray, depower: float, steering: float) -> None:
        """Write the bridle lines' length limits (m) into tendon_range (ntendon, 2) for depower and steering
        (fractions; positive steering lengthens the kite's left lines)."""
        g = self.geometry
        base = self.bridle_rest_lengths
        left, right = self.tape_offsets(depower, steering)
        fl, fr, rl, rr = self.bridle_groups
        tendon_range[rl, 1] = base[rl] + left
        tendon_range[rr, 1] = base[rr] + right
        if g.steering_mode == "roll":
            s = steering * g.steering_tape_range
            tendon_range[fl, 1] = base[fl] + s
            tendon_range[fr, 1] = base[fr] - s

    def projected_area(self) -> float:
        """m^2: the canopy's slices projected on the body x-y plane (the build pose's horizontal)."""
        p = self.reference_positions
        le, te = self.slice_leading_edge, self.slice_trailing_edge
        span = p[le[:, 1]] - p[le[:, 0]]
        chord = 0.5 * (p[te[:, 0]] + p[te[:, 1]] - p[le[:, 0]] - p[le[:, 1]])
        return float(np.abs(np.cross(span, chord)[:, 2]).sum())

    def inertia_about_cg(self) -> np.ndarray:
        """(3,) kg m^2 of the canopy particles about their centre of mass, body axes (x fwd, y left, z up)."""
        g = self.geometry
        pos = g.canopy_body().reshape(-1, 3)
        m = g.canopy_masses().reshape(-1)
        r = pos - (m[:, None] * pos).sum(0) / m.sum()
        return np.array([np.sum(m * (r[:, 1] ** 2 + r[:, 2] ** 2)), np.sum(m * (r[:, 0] ** 2 + r[:, 2] ** 2)),
                         np.sum(m * (r[:, 0] ** 2 + r[:, 1] ** 2))])
