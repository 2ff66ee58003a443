"""Build the kite's MJCF from a KiteGeometry with MuJoCo's model-editing API.

The model holds only what MuJoCo simulates: point-mass particles on three
slide joints each, canopy links as equality-held spatial tendons, and four
one-way lines as length-limited spatial tendons with tension sensors. The
aerodynamics are not in the model: kite_mj.aero applies them.

`models/kite.xml` is `build_spec(KiteGeometry()).to_xml()`; `models/scene.xml`
includes it and adds the ground, light and camera for viewing.
"""

from __future__ import annotations

import pathlib

import mujoco

from kite_mj.geometry import KiteGeometry

MODELS_DIR = pathlib.Path(__file__).resolve().parent.parent / "models"
KITE_XML = MODELS_DIR / "kite.xml"
SCENE_XML = MODELS_DIR / "scene.xml"

LINE_RGBA = (0.9, 0.9, 0.9, 1.0)
LINK_RGBA = (0.2, 0.4, 0.9, 1.0)
BRACE_RGBA = (0.6, 0.6, 0.6, 1.0)
PARTICLE_RGBA = (0.9, 0.3, 0.1, 1.0)


def link_name(a: tuple[int, int], b: tuple[int, int]) -> str:
    return f"link_r{a[0]}_c{a[1]}__r{b[0]}_c{b[1]}"


def build_spec(geometry: KiteGeometry = KiteGeometry()) -> mujoco.MjSpec:
    """The kite model as an MjSpec; compile() it or write it with to_xml()."""
    g = geometry
    spec = mujoco.MjSpec()
    spec.modelname = "kite"
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = g.timestep
    opt.gravity = [0.0, 0.0, -g.gravity]
    # Euler + Newton: stable with these stiff constraints (measured on this model while it was designed);
    # CG and implicitfast blew up, PGS drifted.
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    if g.elastic_lines and g.line_model == "implicit":
        # the lines' stiffness is integrated as tendon dampers (kite_mj.tether.implicit_line_terms).
        # 'implicit', not 'implicitfast': measured on this kite (mujoco 4.0.1), implicit's step
        # satisfies M (v1 - v0) / dt = f(q0) - B v1 to rounding (the ledger's identity), implicitfast's
        # missed it by 1.6 % of the force with the line dampers on (docs/energy.md).
        opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = 10
    opt.tolerance = 1e-8
    # The ground is a height test on the particles, not a collision; and a
    # diverged step must stay visible instead of being reset to qpos0.
    # Each particle is its own kinematic tree, all joined by constraints into one
    # island: island discovery is work without benefit here.
    opt.disableflags = (int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
                        | int(mujoco.mjtDisableBit.mjDSBL_ISLAND))
    spec.nuserdata = 3  # the wind vector (m/s, world frame) read by the aero callback

    world = spec.worldbody
    for name, pos in g.anchors().items():
        world.add_site(name=name, pos=pos.tolist(), size=[0.05, 0, 0], rgba=[0.1, 0.1, 0.1, 1])

    zenith = g.zenith_positions()
    masses = g.particle_masses().reshape(g.n_rows, g.n_cols)
    for r in range(g.n_rows):
        for c in range(g.n_cols):
            name = g.particle_name(r, c)
            body = world.add_body(name=name, pos=zenith[r, c].tolist())
            for axis, label in zip(([1, 0, 0], [0, 1, 0], [0, 0, 1]), "xyz"):
                body.add_joint(name=f"{name}_{label}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
            body.add_site(name=name, size=[0.02, 0, 0])
            # The particle's mass sits in a small sphere: slide joints never
            # rotate it, so its inertia only has to be valid.
            body.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[0.06, 0, 0],
                mass=float(masses[r, c]),
                contype=0,
                conaffinity=0,
                rgba=list(PARTICLE_RGBA),
            )

    for a, b in g.links():
        brace = a[0] == b[0] and abs(a[1] - b[1]) == 2
        tendon = spec.add_tendon(name=link_name(a, b), width=0.01, rgba=list(BRACE_RGBA if brace else LINK_RGBA))
        tendon.wrap_site(g.particle_name(*a))
        tendon.wrap_site(g.particle_name(*b))
        # No tendon2: the tendon is held at its length in qpos0 (the build pose).
        spec.add_equality(
            name=link_name(a, b),
            type=mujoco.mjtEq.mjEQ_TENDON,
            objtype=mujoco.mjtObj.mjOBJ_TENDON,
            name1=link_name(a, b),
            solref=list(g.solref),
            solimp=list(g.solimp),
        )

    for line, ((r, c), anchor) in g.lines().items():
        length = g.rear_line_length if line.startswith("rear") else g.line_length
        # An elastic line is a free tendon (kite_mj.tether pulls along it); its
        # range still holds the rest length, which the winch and steering set.
        tendon = spec.add_tendon(
            name=line,
            limited=mujoco.mjtLimited.mjLIMITED_FALSE if g.elastic_lines else mujoco.mjtLimited.mjLIMITED_TRUE,
            range=[0.0, length],
            solref_limit=list(g.solref),
            solimp_limit=list(g.solimp),
            width=0.008,
            rgba=list(LINE_RGBA),
        )
        tendon.wrap_site(anchor)
        tendon.wrap_site(g.particle_name(r, c))
        if g.elastic_lines:
            continue  # no limit force to sense: kite_mj.tether computes the tension
        spec.add_sensor(
            name=f"tension_{line}",
            type=mujoco.mjtSensor.mjSENS_TENDONLIMITFRC,
            objtype=mujoco.mjtObj.mjOBJ_TENDON,
            objname=line,
        )
    return spec


def build_model(geometry: KiteGeometry = KiteGeometry()) -> mujoco.MjModel:
    return build_spec(geometry).compile()


def kite_xml(geometry: KiteGeometry = KiteGeometry()) -> str:
    return build_spec(geometry).to_xml()


def write_models(directory: pathlib.Path = MODELS_DIR) -> pathlib.Path:
    """Write the default kite.xml (scene.xml is hand-written and includes it)."""
    path = pathlib.Path(directory) / "kite.xml"
    path.write_text(kite_xml())
    return path
