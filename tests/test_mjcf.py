import pathlib

import mujoco
import numpy as np

from kite_mj.geometry import KiteGeometry
from kite_mj.kite import Kite
from kite_mj.mjcf import KITE_XML, SCENE_XML, kite_xml


def test_checked_in_kite_xml_is_what_the_generator_writes():
    assert KITE_XML.read_text() == kite_xml(), "run: python -c 'from kite_mj.mjcf import write_models; write_models()'"


def test_scene_compiles_names_everything_and_steps_without_warnings():
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
                        (mujoco.mjtObj.mjOBJ_TENDON, model.ntendon), (mujoco.mjtObj.mjOBJ_EQUALITY, model.neq),
                        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor)):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count):  # body 0 is the world
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind} {i}"
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("zenith").id)
    mujoco.mj_step(model, data, 500)
    assert all(w.number == 0 for w in data.warning)


def test_model_matches_its_geometry(kite):
    g = kite.geometry
    m = kite.model
    assert m.opt.timestep == g.timestep
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    assert m.nq == m.nv == 3 * g.n_particles
    assert m.neq == len(g.links())
    np.testing.assert_allclose(kite.particle_masses, g.particle_masses())
    np.testing.assert_allclose(kite.reference_positions, g.zenith_positions().reshape(-1, 3))
    assert np.all(m.tendon_limited[kite.line_tendon_ids])
    np.testing.assert_allclose(m.tendon_range[kite.line_tendon_ids], [[0, 25]] * 4)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_lines_are_one_way(kite):
    """A slack line carries no tension; a stretched one pulls the kite back."""
    m = kite.model
    d = mujoco.MjData(m)
    d.qpos[2::3] = -0.5  # whole kite 0.5 m lower: every line slack
    mujoco.mj_forward(m, d)
    assert np.all(d.sensordata[kite.tension_sensor_adr] == 0)
    d.qpos[:] = 0
    d.qpos[2::3] = 0.01  # 1 cm too high: lines stretched
    mujoco.mj_forward(m, d)
    assert np.all(d.sensordata[kite.tension_sensor_adr] > 1.0)
    assert d.qacc[2::3].mean() < -9.81  # pulled down harder than gravity alone


def test_a_variant_geometry_builds_and_flies(kite):
    variant = Kite.build(KiteGeometry(n_rows=3, n_cols=6, row_masses=(1.0, 0.6, 0.4)))
    d = mujoco.MjData(variant.model)
    mujoco.mj_step(variant.model, d, 100)
    assert np.all(np.isfinite(d.qpos))
    assert variant.slice_members.shape == (5, 6)


def test_models_readme_is_filled_and_names_files_that_exist():
    import re

    models = pathlib.Path(__file__).resolve().parent.parent / "models"
    text = (models / "README.md").read_text()
    assert "MEASURED_MODEL" not in text
    measured = text.split("<!-- measured -->")[1].split("<!-- /measured -->")[0]
    assert "uncontrolled, constant 8 m/s" in measured and "rear_trim (m)" in measured
    names = set(re.findall(r"`?([\w/.-]+\.(?:json|csv|png|xml))", text))
    assert {"kite.xml", "scene.xml", "polar.csv"} <= names
    for name in names:  # a name is in models/ or, with its folder, from the repository's top
        assert (models / name).exists() or (models.parent / name).exists(), \
            f"models/README.md names {name}, which does not exist"
