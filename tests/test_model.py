"""Model tests (mujoco_menagerie test/model_test.py style) and the model card's numbers.

Expected values: total inertia = paper Table XVII (Ixx 3.78, Iyy 3.80, Izz 1.21 kg m^2),
total mass = the stated 70 kg assumption, wheel rotor spin inertia = Table X's 0.1 N m s
momentum capacity at the stated 6000 rpm maximum speed.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from bench.sim import names
from bench.sim.plant import Plant
from tests.conftest import TABLE_XVII_KGM2

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").rglob("*.xml"))
NAMED_TYPES = [
    (mujoco.mjtObj.mjOBJ_BODY, "nbody", 1),  # body 0 is the world
    (mujoco.mjtObj.mjOBJ_JOINT, "njnt", 0),
    (mujoco.mjtObj.mjOBJ_GEOM, "ngeom", 0),
    (mujoco.mjtObj.mjOBJ_SITE, "nsite", 0),
    (mujoco.mjtObj.mjOBJ_ACTUATOR, "nu", 0),
    (mujoco.mjtObj.mjOBJ_KEY, "nkey", 0),
    (mujoco.mjtObj.mjOBJ_LIGHT, "nlight", 0),
]


def test_models_found():
    assert {p.name for p in MODELS} >= {"prox1.xml", "scene.xml"}


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_model_compiles_steps_without_warning_and_names_everything(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_array_equal(model.opt.gravity, 0.0)
    for obj, count, first in NAMED_TYPES:
        for i in range(first, getattr(model, count)):
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {obj.name} #{i} in {path.name}"
    plant = Plant(model)
    plant.reset_keyframe()
    plant.set_wheel_torque([0.001, -0.002, 0.003])
    plant.step(600)
    assert all(w.number == 0 for w in plant.data.warning), [w.number for w in plant.data.warning]
    assert np.all(np.isfinite(plant.data.qpos))


def test_total_inertia_mass_and_centre_of_mass_match_the_model_card():
    model = mujoco.MjModel.from_xml_path(str(names.MODEL_XML))
    data = mujoco.MjData(model)  # default state: bus at the origin, axes = world axes
    mujoco.mj_forward(model, data)
    bus = model.body(names.BUS_BODY).id
    ids = [bus] + [model.body(n).id for n in names.WHEEL_BODIES]
    mass = sum(model.body_mass[i] for i in ids)
    assert mass == pytest.approx(70.0, abs=1e-12)
    com = sum(model.body_mass[i] * data.xipos[i] for i in ids) / mass
    np.testing.assert_allclose(com - data.xpos[bus], 0.0, atol=1e-12)
    total = np.zeros((3, 3))
    for i in ids:
        rot = data.ximat[i].reshape(3, 3)
        d = data.xipos[i] - com
        total += rot @ np.diag(model.body_inertia[i]) @ rot.T
        total += model.body_mass[i] * (d @ d * np.eye(3) - np.outer(d, d))
    np.testing.assert_allclose(total, TABLE_XVII_KGM2, rtol=0, atol=1e-9)


def test_wheels_spin_about_bus_axes_with_table_x_capacity():
    model = mujoco.MjModel.from_xml_path(str(names.MODEL_XML))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for k, joint in enumerate(names.WHEEL_JOINTS):
        jid = model.joint(joint).id
        np.testing.assert_allclose(data.xaxis[jid], np.eye(3)[k], atol=1e-12)
        body = model.body(names.WHEEL_BODIES[k]).id
        spin_inertia = model.body_inertia[body].max()
        w_max = 6000 * 2 * np.pi / 60  # stated maximum speed
        assert spin_inertia * w_max == pytest.approx(0.1, rel=1e-9)  # Table X: 0.1 N m s
        lo, hi = model.actuator_ctrlrange[model.actuator(names.WHEEL_MOTORS[k]).id]
        assert hi >= 2.96e-3 and lo <= -2.96e-3  # Table X slew torque


def test_named_sites_exist_and_imagers_look_along_plus_z():
    model = mujoco.MjModel.from_xml_path(str(names.MODEL_XML))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for site in (names.MAGNETOMETER_SITE, names.STAR_TRACKER_SITE, names.SUN_SENSOR_SITE,
                 *names.IMAGER_SITES, *names.ROD_SITES):
        assert model.site(site).id >= 0
    for site in (*names.IMAGER_SITES, names.SUN_SENSOR_SITE):
        boresight = data.site_xmat[model.site(site).id].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(boresight, [0, 0, 1], atol=1e-12)
