"""The kite's geometry: one frozen description from which the MJCF is built.

Frame (world, SI): x points downwind (the base wind blows along +x), z points
up, y = z cross x points to the left of an observer looking downwind. The
ground anchors sit at z = 0 near the origin; the ground is the plane z = 0.

The canopy is `n_rows` rows of `n_cols` particles. Row 0 is the leading edge
(upwind), row n_rows-1 the trailing edge. Seen from the front each row is a
semicircular arc of radius `arc_radius` (the paper's Fig. 2); column 0 is the
right wingtip (y < 0), column n_cols-1 the left one. Slice k, the canopy
between columns k and k+1, is one aerodynamic element (the zigzag cuts).

Sources of the defaults are given beside each field and in models/README.md.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class KiteGeometry:
    """Everything that fixes the kite model's numbers (SI units)."""

    # Paper, Fig. 2: "the default setup of two rows of 5 particles".
    n_rows: int = 2
    n_cols: int = 5
    # A 4-line LEI kite of about 7 m^2 (a common mid-size sport kite):
    # arc radius 2 m gives a 4 m projected span and a 6.3 m flat leading edge.
    arc_radius: float = 2.0
    # Root-to-tip mean chord of such a kite (area / flat span = 7.35 / 6.3).
    chord: float = 1.2
    # Mass of each row, leading edge first. A 7 m^2 LEI kite weighs about
    # 2 kg; its inflatable leading edge and struts carry most of it (60 %).
    row_masses: tuple[float, ...] = (1.2, 0.8)
    # Paper, section 3: "25m here".
    line_length: float = 25.0
    # Extra length of both rear lines (m), the trim strap of a 4-line bar:
    # negative pulls the trailing edge down and raises the canopy's angle of
    # attack. With the LEI polar and the quarter-chord centre of pressure, 0
    # puts the uncontrolled kite's slices at 5 deg (outer; the polar's best
    # L/D is at 6 deg) and 13 deg (inner, 11 deg below stall) at 8 m/s; -0.1
    # gives 8 and 19 deg, -0.15 stalls and flips at launch, +0.06 gives 4 and
    # 10 deg (scripts/measure_model.py --trim-sweep; models/README.md).
    rear_trim: float = 0.0
    # Half the distance between the left and right ground anchors (m):
    # the ends of a 0.5 m control bar.
    anchor_half_spacing: float = 0.25
    # Paper, section 2.2: the extremes of the motor output correspond to a
    # 1 m difference in rear-line lengths.
    steer_length_difference: float = 1.0
    # Which row the front and rear lines attach to (their wingtip particles).
    front_row: int = 0
    rear_row: int = -1
    # Which column each front line attaches to, counted from its wingtip
    # inward: 0 the wingtips (the paper's), 1 on the 5-column arc the leading
    # edge 45 deg up it. A real LEI kite's front bridle spreads along its
    # leading edge, so the line pulls inboard of the tip. It sets how far the
    # kite depowers: hung from the front lines alone (rear lines slack) the
    # kite pitches about the line through the front attachments, and the arc's
    # crown, 2 m above the wingtips, has drag that pitches it up. From the tips
    # that stops it at about 3 deg (whole-kite CL 0.15-0.25); from column 1 the
    # aero moment is nose-down down to about -5 deg, so the rear lines stay
    # taut and the depower sets the angle (scripts/measure_pumping.py
    # --depower-only; docs/pumping.md). The rear lines' rest length adds what
    # keeps the zenith pose's chord level (rear_line_length).
    front_line_column: int = 0
    # Paper, section 2.1: "the time step ... is kept relatively small at 0.004".
    timestep: float = 0.004
    gravity: float = 9.81
    # ISA sea-level air density (kg/m^3).
    air_density: float = 1.225
    # Where along the chord each slice's aero force acts, as a fraction of
    # the chord from the leading edge; the rows share the force so that its
    # moment about the slice is that of this point. 0.25: an attached
    # airfoil's quarter-chord centre of pressure (thin-airfoil theory;
    # Anderson, Fundamentals of Aerodynamics, ch. 4). 0.5 is the paper's
    # equal sharing. It sets the kite's pitch stability off its lines: with
    # 0.5 the cambered kite launched from zenith glides off at 1 deg angle of
    # attack on slack lines and crashes (scripts/measure_model.py).
    pressure_centre: float = 0.25
    # The lift and drag table: a file in models/ or a path. Default: the
    # cambered LEI traction-kite polar; 'polar_flat_plate.csv' is the earlier
    # symmetric flat plate (scripts/make_polar.py writes both, with sources).
    polar: str = "polar.csv"
    # Constraint stiffness: solref time constant 2 * timestep (MuJoCo's
    # minimum) and a hard impedance; measured on this model, 1.4 mm link
    # drift and 15.6 mm line overshoot under ~1 kN with these.
    solref: tuple[float, float] = (0.008, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    # Elastic lines: axial stiffness EA (N) of each line, and its damping
    # coefficient (N s), both per unit length as KiteModels.jl scales them
    # (spring EA / L, N/m; damper c / L, N s/m, for a line of rest length L).
    # None: the paper's inextensible one-way lines (MuJoCo tendon limits).
    # When set, the lines are free tendons and kite_mj.tether applies a
    # one-way spring-damper (taut only) along each one (MuJoCo's tendon
    # damper would also act on a slack line). Values: KITES['pumping'].
    line_stiffness: float | None = None
    line_damping: float = 0.0
    # How the elastic lines are stepped (kite_mj.tether, docs/energy.md):
    # 'explicit' (the first model: creates energy at every slack-to-taut snap),
    # 'predicted' (an explicit discrete gradient: measured to create energy
    # too), 'implicit' (a linearised discrete gradient integrated by MuJoCo's
    # implicit integrator: its ledger residual was negative, a loss, on every
    # flight measured). Ignored for inextensible lines.
    line_model: str = "explicit"

    def __post_init__(self):
        problems = []
        if self.n_rows < 2:
            problems.append(f"n_rows must be >= 2 (leading and trailing edge), got {self.n_rows}")
        if self.n_cols < 3:
            problems.append(f"n_cols must be >= 3, got {self.n_cols}")
        if len(self.row_masses) != self.n_rows:
            problems.append(f"row_masses needs one mass per row ({self.n_rows}), got {len(self.row_masses)}")
        if any(m <= 0 for m in self.row_masses):
            problems.append(f"row_masses must be positive, got {self.row_masses}")
        for name in ("arc_radius", "chord", "line_length", "timestep", "air_density"):
            if getattr(self, name) <= 0:
                problems.append(f"{name} must be positive, got {getattr(self, name)}")
        if not -self.n_rows <= self.front_row < self.n_rows or not -self.n_rows <= self.rear_row < self.n_rows:
            problems.append(f"front_row and rear_row must index one of the {self.n_rows} rows")
        column = self.front_line_column
        if not isinstance(column, int) or not 0 <= column < (self.n_cols - 1) / 2:
            problems.append(f"front_line_column must be a whole number in [0, {(self.n_cols - 1) / 2:g}) (from the "
                            f"wingtip to short of the centre), got {self.front_line_column!r}")
        if self.anchor_half_spacing < 0 or self.anchor_half_spacing >= self.arc_radius:
            problems.append("anchor_half_spacing must be in [0, arc_radius)")
        if not 0 <= self.pressure_centre <= 1:
            problems.append(f"pressure_centre must be in [0, 1] (fraction of the chord), got {self.pressure_centre}")
        if not abs(self.rear_trim) < self.line_length / 2:
            problems.append(f"rear_trim must be within +-line_length / 2, got {self.rear_trim}")
        if self.steer_length_difference < 0 or self.steer_length_difference / 2 >= self.line_length:
            problems.append("steer_length_difference must be in [0, 2 * line_length)")
        if self.line_stiffness is not None and not self.line_stiffness > 0:
            problems.append(f"line_stiffness must be > 0 N (EA) or None (inextensible), got {self.line_stiffness}")
        if not self.line_damping >= 0:
            problems.append(f"line_damping must be >= 0 N s, got {self.line_damping}")
        if self.line_damping and self.line_stiffness is None:
            problems.append("line_damping needs elastic lines (line_stiffness)")
        if self.line_model not in ("explicit", "predicted", "implicit"):
            problems.append(f"line_model must be explicit, predicted or implicit, got {self.line_model!r}")
        if not isinstance(self.polar, str) or not self.polar:
            problems.append(f"polar must name a polar CSV file, got {self.polar!r}")
        if problems:
            raise ValueError("invalid KiteGeometry: " + "; ".join(problems))

    @property
    def elastic_lines(self) -> bool:
        return self.line_stiffness is not None

    @property
    def n_particles(self) -> int:
        return self.n_rows * self.n_cols

    @property
    def n_slices(self) -> int:
        return self.n_cols - 1

    @property
    def total_mass(self) -> float:
        return float(sum(self.row_masses))

    @property
    def rear_line_length(self) -> float:
        """Rest length of the rear lines (m): line_length + rear_trim, plus, for front lines
        inboard of the tips, what the rear lines need to hold the zenith pose's chord level."""
        if self.front_line_column == 0:  # equal lines by symmetry (the older models' numbers, bit for bit)
            return self.line_length + self.rear_trim
        tip = self._attachment_offset(0)
        height = self._height_for(self.line_length, self._attachment_offset(self.front_line_column))
        return math.hypot(self.chord / 2, tip[0], height + tip[1]) + self.rear_trim

    def _attachment_offset(self, column: int) -> tuple[float, float]:
        """(dy, dz) m of the right-hand particle `column` from its anchor sideways and from the
        arc centre's height (dz >= 0: up the arc)."""
        y, z = self.arc_offsets()[column]
        return abs(y) - self.anchor_half_spacing, z

    def _height_for(self, length: float, offset: tuple[float, float]) -> float:
        """Arc centre's height (m) at zenith with a line of `length` exactly taut to a particle
        at `offset` (_attachment_offset) half a chord from the anchor along x."""
        return math.sqrt(length**2 - (self.chord / 2) ** 2 - offset[0] ** 2) - offset[1]

    def row_force_shares(self) -> np.ndarray:
        """(n_rows,) each row's share of a slice's force, summing to 1.

        Rows sit evenly along the chord (0 leading edge, 1 trailing edge); the
        two rows around `pressure_centre` share the force in inverse
        proportion to their distance from it (the lever rule).
        """
        x = self.pressure_centre * (self.n_rows - 1)
        lo = min(int(x), self.n_rows - 2)
        shares = np.zeros(self.n_rows)
        shares[lo], shares[lo + 1] = lo + 1 - x, x - lo
        return shares

    def particle_index(self, row: int, col: int) -> int:
        return (row % self.n_rows) * self.n_cols + col

    def particle_name(self, row: int, col: int) -> str:
        return f"particle_r{row % self.n_rows}_c{col}"

    def particle_masses(self) -> np.ndarray:
        """(n_particles,) kg: each row's mass shared equally by its particles."""
        return np.repeat(np.asarray(self.row_masses) / self.n_cols, self.n_cols)

    def arc_offsets(self) -> np.ndarray:
        """(n_cols, 2) (y, z) of each column relative to the arc centre, m."""
        phi = np.linspace(-math.pi / 2, math.pi / 2, self.n_cols)
        return np.stack([self.arc_radius * np.sin(phi), self.arc_radius * np.cos(phi)], axis=1)

    def tether_height(self) -> float:
        """Height (m) of the wingtips at zenith with the shorter lines exactly taut."""
        if self.front_line_column == 0:
            dy = self.arc_radius - self.anchor_half_spacing
            dx = self.chord / 2
            return math.sqrt(min(self.line_length, self.rear_line_length) ** 2 - dx**2 - dy**2)
        return min(self._height_for(self.line_length, self._attachment_offset(self.front_line_column)),
                   self._height_for(self.rear_line_length, self._attachment_offset(0)))

    def zenith_positions(self) -> np.ndarray:
        """(n_rows, n_cols, 3) m: the kite directly above the anchors, lines taut.

        Rows are equally spaced along x from -chord/2 (leading edge) to
        +chord/2 (trailing edge); the wingtips sit at the arc centre's height.
        The longer pair of lines starts slack by |rear_trim|.
        """
        yz = self.arc_offsets()
        xs = np.linspace(-self.chord / 2, self.chord / 2, self.n_rows)
        pos = np.zeros((self.n_rows, self.n_cols, 3))
        pos[:, :, 0] = xs[:, None]
        pos[:, :, 1] = yz[None, :, 0]
        pos[:, :, 2] = yz[None, :, 1] + self.tether_height()
        return pos

    def links(self) -> list[tuple[tuple[int, int], tuple[int, int]]]:
        """Pairs of (row, col) held at fixed distance (the paper's Fig. 2).

        Along each row, between neighbouring rows of each column, the two
        diagonals of every cell (shear), and along each row the links that
        skip one particle: those keep the arc, as an LEI kite's inflatable
        leading edge and struts do, and stop 'jellyfish' flapping.
        """
        pairs = []
        for r in range(self.n_rows):
            pairs += [((r, c), (r, c + 1)) for c in range(self.n_cols - 1)]
        for r in range(self.n_rows - 1):
            pairs += [((r, c), (r + 1, c)) for c in range(self.n_cols)]
            for c in range(self.n_cols - 1):
                pairs += [((r, c), (r + 1, c + 1)), ((r, c + 1), (r + 1, c))]
        for r in range(self.n_rows):
            pairs += [((r, c), (r, c + 2)) for c in range(self.n_cols - 2)]
        return pairs

    def lines(self) -> dict[str, tuple[tuple[int, int], str]]:
        """Line name -> (tether particle (row, col), anchor site name).

        Left is +y (column n_cols-1), right is -y (column 0).
        """
        last, f = self.n_cols - 1, self.front_line_column
        return {
            "front_left": ((self.front_row, last - f), "anchor_front_left"),
            "front_right": ((self.front_row, f), "anchor_front_right"),
            "rear_left": ((self.rear_row, last), "anchor_rear_left"),
            "rear_right": ((self.rear_row, 0), "anchor_rear_right"),
        }

    def anchors(self) -> dict[str, np.ndarray]:
        """Anchor site name -> world position (m): the two ends of the bar."""
        a = self.anchor_half_spacing
        return {
            "anchor_front_left": np.array([0.0, a, 0.0]),
            "anchor_front_right": np.array([0.0, -a, 0.0]),
            "anchor_rear_left": np.array([0.0, a, 0.0]),
            "anchor_rear_right": np.array([0.0, -a, 0.0]),
        }


# Named kite variants, for runs, flights and comparisons: small factories of
# one geometry, never copies of it.
KITES = {
    "default": KiteGeometry,
    # The model before the LEI polar: symmetric flat plate, force shared
    # equally by a slice's particles (the paper's simplification).
    "flat-plate": lambda: KiteGeometry(polar="polar_flat_plate.csv", pressure_centre=0.5),
    # The pumping task's kite: the default kite on elastic 2 mm Dyneema
    # lines. KiteModels.jl's 4 mm tether has EA = 614,600 N (c_spring) and
    # damping 473 N s; both scale with the cross-section, (2/4)^2. 2 mm
    # (about 300 kg breaking strength) is a common line for a 7 m^2 4-line kite.
    "pumping": lambda: KiteGeometry(line_stiffness=614_600.0 * 0.25, line_damping=473.0 * 0.25),
    # The same lines on the model that makes no energy (docs/energy.md): flown by kite_mj.sim.KiteSim
    # only (MuJoCo's implicit integrator, per-kite tendon dampers).
    "pumping-implicit": lambda: KiteGeometry(line_stiffness=614_600.0 * 0.25, line_damping=473.0 * 0.25,
                                             line_model="implicit"),
    # pumping-implicit with the front lines on the leading edge 45 deg up the arc (front_line_column 1),
    # as an LEI kite's front bridle pulls inboard of the tips: it depowers to no lift with its rear
    # lines still taut (docs/pumping.md, "A depower that depowers").
    "pumping-inboard": lambda: KiteGeometry(line_stiffness=614_600.0 * 0.25, line_damping=473.0 * 0.25,
                                            line_model="implicit", front_line_column=1),
}


def kite_geometry(name: str) -> KiteGeometry:
    """The KiteGeometry of a named variant (KITES)."""
    try:
        return KITES[name]()
    except KeyError:
        raise ValueError(f"unknown kite {name!r}; known: {', '.join(KITES)}") from None
