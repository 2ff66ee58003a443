"""What a kite could make: the power references every power report stands beside.

The whole kite, as the model flies it. `whole_kite_polar` blows a uniform
wind at the kite in its build pose (world frame: chord along +x, span along
y, lines below) through the model's own aero kernel (kite_mj.aero: every
slice's tilt, its lift and drag rules, spanwise flow), turning the wind
about the span from below (positive angle: air meeting the side that faces
the lines), and sums the slices' forces. Lift is the sum's part
perpendicular to the wind in the symmetry plane, drag its part along the
wind, each over q A with A the slices' total area
and q = 1/2 rho v^2. The angle it is reported at is the centre slice's
angle of attack. An arched kite's whole-kite L/D is below its section's:
its outer slices' lift is tilted out of the symmetry plane.

Tether drag (kite_mj.tether's lumped model: a quarter of a line's drag at
the kite's apparent wind, the flow normal to the line) adds to the kite's
drag coefficient, in crosswind flight where the apparent wind is nearly
normal to the lines,
    CD_eff = CD + n_lines * CD_t d l / (4 A)
(Houska & Diehl 2007; Fechner et al. 2015 lump it so; for one line of
length l this is the effective drag of Schmehl et al. 2013, eq. 2.57 with
the same 1/4).

The ideal pumping cycle (Luchsinger 2013, "Pumping cycle kite power", in
Ahrens, Diehl, Schmehl (eds.), Airborne Wind Energy, Springer, ch. 3; as
awegroup/LuchsingerPowerModel implements it, its 'original' model): a
massless kite in steady flight, reeling out at f_o = v_o / v_w at elevation
b_o with the force F_o = q A CL^3 / CD_eff^2 (cos b_o - f_o)^2, and in at
f_i = v_i / v_w at elevation b_i, depowered to drag only,
F_i = q A CD_i (1 + 2 f_i cos b_i + f_i^2); over a stroke the cycle's mean
power is (F_o - F_i) v_o v_i / (v_o + v_i), maximised over f_o and f_i.
Schmehl et al. 2013 ("Traction power generation with tethered wings", same
book, ch. 2) derive the same traction force with the resultant
coefficient (about 10 % more at L/D 4); the lift form is kept, as in Loyd's.

A depower that leaves lift ties the reel-in's elevation to its speed. Reeled
in along its tether, with no motion across the wind window, a massless
kite's aero force lies along the tether only where its apparent wind's part
across the tether over its part along it equals its lift-to-drag ratio
(the kinematic ratio of van der Vlugt, Bley, Noom & Schmehl 2019,
"Quasi-steady model of a pumping kite power system", Renewable Energy 131):
sin b_i / (cos b_i + f_i) = kappa, the depowered kite's L/D with its lines'
drag. So each reel-in factor has its elevation,
b_i = atan(kappa) + asin(kappa f_i / sqrt(1 + kappa^2)), and the force there
is q A C_R (1 + 2 f_i cos b_i + f_i^2), C_R its resultant coefficient.
Reeled in slower, the kite sits lower (and pulls harder); faster than
1 / kappa, it is over the zenith, upwind of the station. The reference keeps
the reel-in on the downwind side, f_i <= 1 / kappa (where the next traction
can start from; a massless kite could hang upwind at a lower force, and the
model's kite does: docs/power.md, "Depower"). Gravity, neglected here, lies
along the tether at the zenith and does not move that bound. Luchsinger's
model reels in a kite of no lift (kappa 0) at a fixed elevation.

Loyd's limit (Loyd 1980, "Crosswind kite power", J. Energy 4(3)): a kite
flying crosswind downwind of its anchor, tether at zero elevation, gravity
and inertia neglected, reeling out at a third of the wind:
    P = 4/27 * 1/2 rho A v^3 CL^3 / CD_eff^2,
at the angle of attack that maximises CL^3 / CD_eff^2.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from kite_mj.aero import AeroKernel


@dataclasses.dataclass(frozen=True)
class WholeKitePolar:
    """The whole kite's coefficients against the centre slice's angle of attack (rad)."""

    alpha: np.ndarray  # (n,) rad, the centre slice's angle of attack
    cl: np.ndarray  # (n,)
    cd: np.ndarray  # (n,)
    area: float  # m^2, the slices' total

    def with_tether_drag(self, n_lines: int, length: float, diameter: float, drag_coefficient: float
                         ) -> "WholeKitePolar":
        """The same kite with its lines' lumped drag in CD (module docstring)."""
        for name, value in (("n_lines", n_lines), ("length", length), ("diameter", diameter),
                            ("drag_coefficient", drag_coefficient)):
            if not value >= 0:
                raise ValueError(f"{name} must be >= 0; got {value}")
        extra = n_lines * drag_coefficient * diameter * length / (4.0 * self.area)
        return dataclasses.replace(self, cd=self.cd + extra)


def whole_kite_polar(kite, angles_deg=np.arange(-10.0, 45.01, 0.25)) -> WholeKitePolar:
    """The whole kite's CL and CD as the model flies it (module docstring), over wind angles
    `angles_deg` about the span (deg)."""
    theta = np.radians(np.asarray(angles_deg, float))
    n = len(theta)
    kernel = AeroKernel(kite, n)
    wind = np.stack([np.cos(theta), np.zeros(n), np.sin(theta)], axis=1)  # 1 m/s, from below at theta > 0
    zeros = np.zeros((n, kite.model.nv))
    kernel(zeros, zeros, wind)
    total = kernel.slice_force.sum(axis=1)  # (n, 3) N at 1 m/s
    lift_direction = np.stack([-np.sin(theta), np.zeros(n), np.cos(theta)], axis=1)
    area = float(kite.slice_areas.sum())
    q = 0.5 * float(kite.geometry.air_density)
    centre = kite.geometry.n_slices // 2  # the middle slice, or with an even count the two beside the centre
    alpha = 0.5 * (kernel.alpha[:, centre - 1] + kernel.alpha[:, centre]) if kite.geometry.n_slices % 2 == 0 \
        else kernel.alpha[:, centre]
    return WholeKitePolar(alpha=alpha.copy(), cl=np.sum(total * lift_direction, axis=1) / (q * area),
                          cd=np.sum(total * wind, axis=1) / (q * area), area=area)


def loyd_limit(polar: WholeKitePolar, wind_speed: float, air_density: float) -> dict:
    """Loyd's limit (module docstring) of a whole-kite polar at `wind_speed` m/s: power_W, the
    angle (deg, centre slice) and CL, CD there, L/D, and the traction force at f = 1/3, N."""
    merit = np.where(polar.cl > 0, polar.cl ** 3 / polar.cd ** 2, 0.0)
    i = int(np.argmax(merit))
    power = 4.0 / 27.0 * 0.5 * air_density * polar.area * wind_speed ** 3 * merit[i]
    return {"power_W": float(power), "alpha_deg": float(np.degrees(polar.alpha[i])), "CL": float(polar.cl[i]),
            "CD": float(polar.cd[i]), "lift_to_drag": float(polar.cl[i] / polar.cd[i]),
            "traction_force_N": float(power / (wind_speed / 3.0)), "wind_speed": float(wind_speed)}


def ideal_pumping_cycle(cl: float, cd_eff: float, cd_in: float, area: float, air_density: float, wind_speed: float,
                        elevation_out_deg: float = 30.0, elevation_in_deg: float = 80.0,
                        max_speed: float = math.inf, reel_in_glide_ratio: float = 0.0) -> dict:
    """The ideal pumping cycle (module docstring) at `wind_speed` m/s: cycle_power_W, the best
    reel-out and reel-in factors, the phase forces (N) and speeds (m/s), the reel-in elevation, the duty
    cycle (reel-out time over cycle time) and the cycle efficiency (cycle power over the ideal
    traction-only 4/27 cos^3 b_o of the same kite). Reel speeds up to `max_speed`. Defaults: elevations
    of 30 deg out and 80 deg in (LuchsingerPowerModel's V3 settings,
    data/simulation_settings_config.yml). `reel_in_glide_ratio` kappa > 0: the depowered kite's L/D;
    its reel-in elevation then follows from the reel-in factor, on the downwind side (module docstring),
    and elevation_in_deg is not used; 0: a kite of no lift at elevation_in_deg (Luchsinger's)."""
    for name, value in (("cl", cl), ("cd_eff", cd_eff), ("cd_in", cd_in), ("area", area),
                        ("air_density", air_density), ("wind_speed", wind_speed), ("max_speed", max_speed)):
        if not value > 0:
            raise ValueError(f"{name} must be > 0; got {value}")
    if not 0 <= elevation_out_deg < 90 or not 0 <= elevation_in_deg <= 90:
        raise ValueError(f"elevations must be in [0, 90) deg out and [0, 90] deg in; got {elevation_out_deg}, "
                         f"{elevation_in_deg}")
    if not reel_in_glide_ratio >= 0:
        raise ValueError(f"reel_in_glide_ratio must be >= 0 (0: a kite of no lift); got {reel_in_glide_ratio}")
    kappa = reel_in_glide_ratio
    cos_out = math.cos(math.radians(elevation_out_deg))
    fastest_in = min(10.0, max_speed / wind_speed) if kappa == 0 else min(1.0 / kappa, max_speed / wind_speed)

    def cos_in(f_in):  # the reel-in elevation's cosine at reel-in factor f_in
        if kappa == 0:
            return math.cos(math.radians(elevation_in_deg))
        return np.cos(math.atan(kappa) + np.arcsin(np.minimum(1.0, kappa * f_in / math.hypot(1.0, kappa))))

    k_out = cl ** 3 / cd_eff ** 2
    q = 0.5 * air_density * wind_speed ** 2

    def power_factor(f_out, f_in):  # cycle power / (q v_w A k_out)
        net = (cos_out - f_out) ** 2 - cd_in / k_out * (1 + 2 * f_in * cos_in(f_in) + f_in ** 2)
        return net * f_out * f_in / (f_out + f_in)

    low = min(1e-4, fastest_in / 2)
    out_range = (1e-4, min(cos_out, max_speed / wind_speed))
    in_range = (low, fastest_in)
    for _ in range(3):  # a grid, then two finer ones about its best point
        f_out = np.linspace(*out_range, 401)[:, None]
        f_in = np.linspace(*in_range, 401)[None, :]
        pf = power_factor(f_out, f_in)
        i, j = np.unravel_index(int(np.argmax(pf)), pf.shape)
        d_out, d_in = (out_range[1] - out_range[0]) / 40, (in_range[1] - in_range[0]) / 40
        best_out, best_in = float(f_out[i, 0]), float(f_in[0, j])
        out_range = (max(1e-4, best_out - d_out), min(out_range[1], best_out + d_out))
        in_range = (max(low, best_in - d_in), min(in_range[1], best_in + d_in))
    pf = float(pf[i, j])
    cos_best_in = float(cos_in(best_in))
    force_out = q * area * k_out * (cos_out - best_out) ** 2
    force_in = q * area * cd_in * (1 + 2 * best_in * cos_best_in + best_in ** 2)
    return {"cycle_power_W": q * wind_speed * area * k_out * pf, "reel_out_factor": best_out,
            "reel_in_factor": best_in, "force_out_N": float(force_out), "force_in_N": float(force_in),
            "speed_out": best_out * wind_speed, "speed_in": best_in * wind_speed,
            "duty_cycle": best_in / (best_out + best_in), "cycle_efficiency": pf / (4.0 / 27.0 * cos_out ** 3),
            "elevation_out_deg": elevation_out_deg, "elevation_in_deg": math.degrees(math.acos(cos_best_in)),
            "reel_in_glide_ratio": kappa, "wind_speed": float(wind_speed)}


# The whole kite's CL at the pumping task's full depower (0.3 m of rear line), measured for each pumping
# variant whose bridle is the wingtips' (its rear lines go slack there and the kite's own pitch sets the
# floor): the kite held at 25 m in constant 8 m/s wind, 15-30 s means, `python scripts/measure_pumping.py
# --depower-only [--kite pumping]`: its centre slices at 4.7 deg (all slices' mean 3.3), CL 0.26 there,
# 71 deg elevation, 58 N. Taken at every wind, though it falls as the wind rises (0.22 at 12 m/s).
# tests/test_references.py measures it again.
DEPOWERED_LIFT = {"pumping-implicit": 0.26, "pumping": 0.26}
FLOOR_THROW = 0.3  # m: the depower throw it was measured at; a station with less has a higher floor


def depowered_lift_of(kite) -> float | None:
    """DEPOWERED_LIFT of the variant `kite` was built from (its geometry at any line length), else None."""
    from kite_mj.geometry import kite_geometry

    for name, cl in DEPOWERED_LIFT.items():
        if dataclasses.replace(kite_geometry(name), line_length=kite.geometry.line_length) == kite.geometry:
            return cl
    return None


@dataclasses.dataclass(frozen=True)
class PowerReference:
    """A pumping kite's references: its whole-kite polar, its lines' drag and its ground station's
    stroke and reel speeds (kite_mj.tasks.pumping's PumpingConfig: four lines of line_diameter and
    line_drag_coefficient, none when tether_drag is off)."""

    polar: WholeKitePolar
    air_density: float  # kg/m^3
    n_lines: int
    line_diameter: float  # m
    line_drag_coefficient: float
    min_length: float  # m, the stroke
    max_length: float
    max_speed: float  # m/s, the slower of the reel-out and reel-in limits
    depowered_lift: float | None = None  # the kite's CL at full depower (DEPOWERED_LIFT), if measured

    @classmethod
    def of(cls, kite, config=None) -> "PowerReference":
        """The reference of `kite` (a kite_mj.kite.Kite) at the ground station `config` (default: the
        pumping task's), with its measured depower floor when it is a DEPOWERED_LIFT variant."""
        from kite_mj.tasks.pumping import PumpingConfig

        c = config or PumpingConfig()
        floor = depowered_lift_of(kite) if c.depower_max >= FLOOR_THROW else None
        return cls(whole_kite_polar(kite), float(kite.geometry.air_density), 4 if c.tether_drag else 0,
                   c.line_diameter, c.line_drag_coefficient, c.min_length, c.max_length,
                   min(c.max_reel_out_speed, c.max_reel_in_speed), floor)

    def loyd(self, wind_speed: float, line_length: float = 0.0) -> dict:
        """Loyd's limit (loyd_limit) at `wind_speed` m/s with `line_length` m of each line's drag."""
        return loyd_limit(self._with_lines(line_length), wind_speed, self.air_density)

    def depowered_drag(self) -> float:
        """The whole kite's drag coefficient where its lift is zero (the best a depower can reach)."""
        return self._drag_at_lift(0.0)

    def resultant_coefficient(self, cl: float, line_length: float = 0.0) -> float:
        """The whole kite's resultant coefficient, sqrt(CL^2 + CD^2), where its CL first rises through
        `cl` (the reel-in force of a kite whose depower stops at that lift), with `line_length` m of each
        line's drag."""
        return float(math.hypot(cl, self._drag_at_lift(cl, line_length)))

    def _drag_at_lift(self, cl: float, line_length: float = 0.0) -> float:
        """CD, interpolated, where the polar's CL first rises through `cl`, with the lines' drag."""
        p = self._with_lines(line_length)
        rising = np.flatnonzero((p.cl[:-1] <= cl) & (p.cl[1:] > cl))
        if not len(rising):
            raise ValueError(f"cl must lie within the polar's lift, {p.cl.min():.2f} to {p.cl.max():.2f}; got {cl}")
        k = int(rising[0])
        w = (cl - p.cl[k]) / (p.cl[k + 1] - p.cl[k])
        return float(p.cd[k] + w * (p.cd[k + 1] - p.cd[k]))

    def ideal_cycle(self, wind_speed: float, reel_in_lift: float | None = None, **options) -> dict:
        """ideal_pumping_cycle for this kite at `wind_speed` m/s: traction at its Loyd point with the
        lines' drag at the stroke's mid length (as LuchsingerPowerModel takes the mean length), reel
        speeds to max_speed. Reel-in: by default Luchsinger's, fully depowered to no lift
        (depowered_drag) at 80 deg; with `reel_in_lift` > 0 the kite's depower stops at that CL, and it
        reels in with its resultant coefficient and L/D there, the lines' drag at the same mid length
        included, at the elevation its speed sets (on the downwind side). Options go to
        ideal_pumping_cycle."""
        length = 0.5 * (self.min_length + self.max_length)
        loyd = self.loyd(wind_speed, length)
        options.setdefault("max_speed", self.max_speed)
        if "reel_in_glide_ratio" in options:
            raise ValueError("give reel_in_lift (the depowered kite's CL), not reel_in_glide_ratio: the ratio follows")
        if reel_in_lift is None or reel_in_lift == 0:
            cd_in = self.depowered_drag()
        elif not reel_in_lift > 0:
            raise ValueError(f"reel_in_lift must be >= 0 (the depowered kite's CL); got {reel_in_lift}")
        else:
            cd_in = self.resultant_coefficient(reel_in_lift, length)
            options["reel_in_glide_ratio"] = reel_in_lift / self._drag_at_lift(reel_in_lift, length)
        return ideal_pumping_cycle(loyd["CL"], loyd["CD"], cd_in, self.polar.area, self.air_density, wind_speed,
                                   **options)

    def own_depower_cycle(self, wind_speed: float) -> dict | None:
        """The ideal cycle with this kite's own depower floor (ideal_cycle with reel_in_lift =
        depowered_lift); None when its floor is not measured."""
        return None if self.depowered_lift is None else self.ideal_cycle(wind_speed, self.depowered_lift)

    def _with_lines(self, line_length: float) -> WholeKitePolar:
        return self.polar.with_tether_drag(self.n_lines, line_length, self.line_diameter, self.line_drag_coefficient)
