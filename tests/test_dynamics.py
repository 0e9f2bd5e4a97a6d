"""Dynamics validation of the MuJoCo plant against references nobody here wrote.

References: Euler's rigid-body equations and the two-body + J2 equations integrated with
scipy's DOP853 at rtol 1e-12 (an independent high-accuracy integrator); conservation of
angular momentum and kinetic energy for torque-free motion (Wie, *Space Vehicle Dynamics and
Control*, 2nd ed., §6.3); mujoco.mj_applyFT for the generalised force of a force applied at a
point; the gravity-gradient torque 3 mu/r^3 r_hat x I r_hat (Wie §6.4, paper Eq. 5) and the
small-amplitude pitch libration frequency n sqrt(3 (Ix - Iz)/Iy) (Wie §6.4.3; Hughes,
*Spacecraft Attitude Dynamics*, §9.3).
"""

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from bench.astro.constants import J2_EARTH, MU_EARTH_M3PS2, R_EARTH_M
from bench.sim.plant import GravityConfig, Plant
from tests.conftest import TABLE_XVII_KGM2, single_body_spec

NO_GRAVITY = GravityConfig(central=False, j2=False, gravity_gradient=False)
HOURS = 3600.0


def _rot(q_wxyz):
    return Rotation.from_quat(np.roll(q_wxyz, -1))  # scipy is scalar-last


def _angle_deg(q1_wxyz, q2_wxyz):
    return float(np.degrees((_rot(q1_wxyz).inv() * _rot(q2_wxyz)).magnitude()))


def _euler_rhs(_t, y, inertia):
    """Euler's equations I w' = -w x I w and q' = q (x) [0, w] / 2 (q = q_eci_body)."""
    q, w = y[:4], y[4:]
    w_dot = np.linalg.solve(inertia, -np.cross(w, inertia @ w))
    qw, qx, qy, qz = q
    q_dot = 0.5 * np.array([
        -qx * w[0] - qy * w[1] - qz * w[2],
        qw * w[0] + qy * w[2] - qz * w[1],
        qw * w[1] - qx * w[2] + qz * w[0],
        qw * w[2] + qx * w[1] - qy * w[0],
    ])
    return np.concatenate([q_dot, w_dot])


def _kinetic_energy(plant):
    m, d = plant.model, plant.data
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    mujoco.mj_forward(m, d)
    return float(d.energy[1])


@pytest.mark.slow
def test_torque_free_tumble_matches_dop853_and_conserves(locked_model):
    """Wheels locked, no external torque, w0 = [5, 1, -2] deg/s, 3 h at the 0.1 s step."""
    plant = Plant(locked_model, gravity=NO_GRAVITY)
    w0 = np.radians([5.0, 1.0, -2.0])
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    plant.set_bus_state([7e6, 0, 0], [0, 0, 0], q0, w0)
    h0 = np.linalg.norm(plant.spacecraft_angular_momentum_eci_Nms())
    e0 = _kinetic_energy(plant)
    n_steps = int(3 * HOURS / plant.model.opt.timestep)
    plant.step(n_steps)
    ref = solve_ivp(_euler_rhs, (0.0, 3 * HOURS), np.concatenate([q0, w0]), method="DOP853",
                    rtol=1e-12, atol=1e-12, args=(TABLE_XVII_KGM2,))
    q_ref = ref.y[:4, -1] / np.linalg.norm(ref.y[:4, -1])
    assert _angle_deg(q_ref, plant.q_eci_body) <= 1e-3
    h1 = np.linalg.norm(plant.spacecraft_angular_momentum_eci_Nms())
    assert abs(h1 - h0) / h0 <= 1e-8
    assert abs(_kinetic_energy(plant) - e0) / e0 <= 1e-8


@pytest.mark.slow
def test_wheels_spun_up_while_tumbling_conserve_total_momentum():
    """Free wheels driven by their motors (internal torques) for 1 h: the total angular
    momentum of bus + rotors (MuJoCo subtree_angmom) stays constant."""
    plant = Plant(gravity=NO_GRAVITY)
    plant.set_bus_state([7e6, 0, 0], [0, 0, 0], [1, 0, 0, 0], np.radians([5.0, 1.0, -2.0]))
    plant.set_wheel_speed([10.0, -20.0, 30.0])
    h0 = plant.spacecraft_angular_momentum_eci_Nms()
    dt = plant.model.opt.timestep
    w_max = 0.0
    for k in range(int(1 * HOURS / 2.0)):  # a new motor torque every 2 s, 3 mN m amplitude
        t = k * 2.0
        plant.set_wheel_torque(0.003 * np.cos(2 * np.pi * t / np.array([120.0, 90.0, 150.0])))
        plant.step(int(2.0 / dt))
        w_max = max(w_max, float(np.max(np.abs(plant.wheel_speed_radps))))
    assert 300.0 < w_max < 700.0  # the wheels really spun up, within their 628 rad/s class
    h1 = plant.spacecraft_angular_momentum_eci_Nms()
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) <= 1e-6


def test_gravity_at_offset_centre_of_mass_induces_no_rotation():
    """Bus CoM 1 cm off its frame origin, central gravity only: no torque about the CoM, so
    the body rate stays below 1e-9 rad/s over one orbit (DESIGN §4)."""
    plant = Plant(single_body_spec([0.01, 0.0, 0.0]).compile(),
                  gravity=GravityConfig(j2=False, gravity_gradient=False))
    r = R_EARTH_M + 500e3
    v = np.sqrt(MU_EARTH_M3PS2 / r)
    q = Rotation.from_euler("xyz", [0.3, -0.2, 0.7]).as_quat(scalar_first=True)
    plant.set_bus_state([r, 0, 0], [0, v * np.cos(0.9), v * np.sin(0.9)], q, [0, 0, 0])
    period = 2 * np.pi * np.sqrt(r**3 / MU_EARTH_M3PS2)
    dt = plant.model.opt.timestep
    w_max = 0.0
    for _ in range(60):
        plant.step(int(period / 60 / dt))
        w_max = max(w_max, float(np.linalg.norm(plant.w_body_radps)))
    assert w_max < 1e-9


def test_callback_generalised_force_equals_mj_applyFT():
    """The kernel's J^T [F; tau] equals mujoco.mj_applyFT of the same per-body force and
    torque, for the full model (wheels off the bus origin, CubeSat) at a random state."""
    rng = np.random.default_rng(7)
    plant = Plant()
    plant.reset_keyframe()
    plant.set_bus_state([6.9e6, 1.2e6, -0.8e6], [0, 7.5e3, 0], rng.normal(size=4),
                        rng.normal(size=3) * 0.05)
    plant.set_wheel_speed([100.0, -50.0, 300.0])
    plant.forward()
    m, d = plant.model, plant.data
    expected = np.zeros(m.nv)
    u = np.array([0.0, 0.0, 1.0])
    for b in range(1, m.nbody):
        x = plant.to_eci_m(d.xipos[b])  # ECI position of the body's CoM
        r = np.linalg.norm(x)
        z = x @ u
        g = -MU_EARTH_M3PS2 * x / r**3 - 1.5 * J2_EARTH * MU_EARTH_M3PS2 * R_EARTH_M**2 / r**5 \
            * ((1 - 5 * z**2 / r**2) * x + 2 * z * u)
        rot = d.ximat[b].reshape(3, 3)
        inertia = rot @ np.diag(m.body_inertia[b]) @ rot.T
        tau = 3 * MU_EARTH_M3PS2 / r**3 * np.cross(x / r, inertia @ (x / r))
        mujoco.mj_applyFT(m, d, m.body_mass[b] * g, tau, d.xipos[b], b, expected)
    np.testing.assert_allclose(d.qfrc_passive, expected, rtol=1e-12, atol=1e-9)


def test_gravity_gradient_torque_equals_analytic_at_random_states():
    """Gravity gradient alone on one rigid body: the torque on the rotation dofs equals
    3 mu/r^3 r_hat x I r_hat (paper Eq. 5) to 1e-10 relative."""
    rng = np.random.default_rng(11)
    plant = Plant(single_body_spec([0.01, -0.02, 0.005]).compile(),
                  gravity=GravityConfig(central=False, gravity_gradient=True))
    for _ in range(20):
        r = rng.normal(size=3)
        r *= rng.uniform(6.6e6, 8e6) / np.linalg.norm(r)
        q = rng.normal(size=4)
        plant.set_bus_state(r, [0, 0, 0], q, [0, 0, 0])
        plant.forward()
        d, m = plant.data, plant.model
        c = plant.to_eci_m(d.xipos[plant.bus_id])
        rot_body = d.xmat[plant.bus_id].reshape(3, 3)
        rot_i = d.ximat[plant.bus_id].reshape(3, 3)
        inertia = rot_i @ np.diag(m.body_inertia[plant.bus_id]) @ rot_i.T
        rc = np.linalg.norm(c)
        tau_eci = 3 * MU_EARTH_M3PS2 / rc**3 * np.cross(c / rc, inertia @ (c / rc))
        expected_body = rot_body.T @ tau_eci
        got = plant.external_torque_body_Nm()
        assert np.linalg.norm(got - expected_body) <= 1e-10 * np.linalg.norm(expected_body)


def test_spacecraft_gravity_gradient_with_wheels_matches_composite_inertia():
    """Full model (rotor CoMs 0.1 m off the bus origin): per-body gravity at each CoM plus each
    body's own gravity-gradient torque sum to 3 mu/r^3 r_hat x I_total r_hat with the Table
    XVII total inertia, up to the O(d/r) ~ 1e-7 terms the linearised formula drops."""
    rng = np.random.default_rng(5)
    plant = Plant(gravity=GravityConfig(j2=False))
    plant.reset_keyframe()
    for _ in range(10):
        r = rng.normal(size=3)
        r *= (R_EARTH_M + 500e3) / np.linalg.norm(r)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        plant.set_bus_state(r, [0, 0, 0], q, [0, 0, 0])
        plant.set_cubesat_state(-r, [0, 0, 0], [1, 0, 0, 0], [0, 0, 0])
        plant.forward()
        rot = _rot(q).as_matrix()
        r_body = rot.T @ r / np.linalg.norm(r)
        expected = 3 * MU_EARTH_M3PS2 / np.linalg.norm(r) ** 3 * np.cross(
            r_body, TABLE_XVII_KGM2 @ r_body)
        got = plant.external_torque_body_Nm()
        assert np.linalg.norm(got - expected) <= 1e-6 * np.linalg.norm(expected)


def _two_body_j2_rhs(_t, y):
    r, v = y[:3], y[3:]
    rn = np.linalg.norm(r)
    a = -MU_EARTH_M3PS2 * r / rn**3
    z = r[2]
    k = -1.5 * J2_EARTH * MU_EARTH_M3PS2 * R_EARTH_M**2 / rn**5
    a = a + k * np.array([r[0] * (1 - 5 * z**2 / rn**2), r[1] * (1 - 5 * z**2 / rn**2),
                          r[2] * (3 - 5 * z**2 / rn**2)])
    return np.concatenate([v, a])


@pytest.mark.slow
def test_orbit_3h_matches_dop853_two_body_j2():
    """500 km, 51.6 deg inclined orbit for 3 h: spacecraft CoM within 1 m of DOP853 on the
    two-body + J2 equations (Vallado Eq. 8-30, pole along ECI z)."""
    plant = Plant(gravity=GravityConfig(gravity_gradient=False))
    plant.reset_keyframe()
    r0 = np.array([R_EARTH_M + 500e3, 0.0, 0.0])
    inc = np.radians(51.6)
    vc = np.sqrt(MU_EARTH_M3PS2 / r0[0])
    v0 = np.array([0.0, vc * np.cos(inc), vc * np.sin(inc)])
    plant.set_bus_state(r0, v0, [1, 0, 0, 0], np.radians([0.5, -0.3, 0.2]))
    plant.set_cubesat_state(r0 + [0, -100, 0], v0, [1, 0, 0, 0], [0, 0, 0])
    plant.step(int(3 * HOURS / plant.model.opt.timestep))
    ref = solve_ivp(_two_body_j2_rhs, (0.0, 3 * HOURS), np.concatenate([r0, v0]),
                    method="DOP853", rtol=1e-12, atol=1e-6)
    mujoco.mj_forward(plant.model, plant.data)
    com = plant.to_eci_m(plant.data.subtree_com[plant.bus_id])
    assert np.linalg.norm(com - ref.y[:3, -1]) <= 1.0


@pytest.mark.slow
def test_small_pitch_libration_period(locked_model):
    """Circular orbit, LVLH-aligned body with a 1 deg pitch offset, gravity gradient on: the
    pitch oscillation period is 2 pi / (n sqrt(3 (Ix - Iz)/Iy)) within 1 % (Wie §6.4.3)."""
    plant = Plant(locked_model, gravity=GravityConfig(j2=False))
    r = R_EARTH_M + 500e3
    n = np.sqrt(MU_EARTH_M3PS2 / r**3)
    r0, v0 = np.array([r, 0, 0]), np.array([0, n * r, 0])
    # LVLH: z = -r_hat, y = -(r x v)/|r x v|, x = y x z (DESIGN §4).
    z = -r0 / r
    y = -np.cross(r0, v0) / np.linalg.norm(np.cross(r0, v0))
    R_eci_lvlh = np.column_stack([np.cross(y, z), y, z])
    theta0 = np.radians(1.0)
    R_lvlh_body = Rotation.from_rotvec([0, theta0, 0]).as_matrix()
    q0 = Rotation.from_matrix(R_eci_lvlh @ R_lvlh_body).as_quat(scalar_first=True)
    w_lvlh_eci = np.cross(r0, v0) / r**2
    plant.set_bus_state(r0, v0, q0, (R_eci_lvlh @ R_lvlh_body).T @ w_lvlh_eci)
    ix, iy, iz = np.diag(TABLE_XVII_KGM2)
    expected = 2 * np.pi / (n * np.sqrt(3 * (ix - iz) / iy))
    dt = plant.model.opt.timestep
    t, pitch = [], []
    for k in range(int(3.2 * expected / 10.0)):
        plant.step(int(10.0 / dt))
        rr, vv = plant.r_eci_m, plant.v_eci_mps
        zz = -rr / np.linalg.norm(rr)
        yy = -np.cross(rr, vv) / np.linalg.norm(np.cross(rr, vv))
        lvlh = np.column_stack([np.cross(yy, zz), yy, zz])
        rel = lvlh.T @ _rot(plant.q_eci_body).as_matrix()
        t.append((k + 1) * 10.0)
        pitch.append(np.arctan2(rel[0, 2], rel[0, 0]))
    t, pitch = np.array(t), np.array(pitch)
    down = np.flatnonzero((pitch[:-1] > 0) & (pitch[1:] <= 0))
    crossings = t[down] - pitch[down] * (t[down + 1] - t[down]) / (pitch[down + 1] - pitch[down])
    assert len(crossings) >= 3
    measured = float(np.mean(np.diff(crossings)))
    assert abs(measured - expected) / expected <= 0.01


def test_two_plants_step_side_by_side():
    """The compiled callback dispatches on the MjData it is handed: a plant with gravity and
    one without, stepped alternately, each match the same plant stepped alone, bit for bit."""
    def make(gravity):
        p = Plant(gravity=gravity)
        p.reset_keyframe()
        p.set_bus_state([7e6, 0, 0], [0, 7.5e3, 0], [1, 0, 0, 0], [0.01, 0.02, -0.03])
        return p

    alone = make(GravityConfig())
    for _ in range(500):
        alone.step()
    a, b = make(GravityConfig()), make(NO_GRAVITY)
    for _ in range(500):
        a.step()
        b.step()
    np.testing.assert_array_equal(a.data.qpos, alone.data.qpos)
    # Without gravity the bus moves in a straight line at constant velocity.
    np.testing.assert_allclose(b.r_eci_m, [7e6, 7.5e3 * 50.0, 0], rtol=0, atol=1e-6)
    assert np.linalg.norm(a.r_eci_m - b.r_eci_m) > 1e3


def test_bus_state_is_the_properties_bit_for_bit():
    """`Plant.bus_state` (one compiled call) gives the properties' doubles, across
    re-centrings of the co-moving frame."""
    p = Plant()
    p.reset_keyframe()
    p.set_bus_state([7e6, 1e3, -2e3], [3.0, 7.5e3, 10.0], [0.5, 0.5, -0.5, 0.5],
                    [0.01, 0.02, -0.03])
    p.set_wheel_speed([10.0, -20.0, 30.0])
    for _ in range(25):
        p.step(17)
        for got, want in zip(p.bus_state(), (p.r_eci_m, p.v_eci_mps, p.q_eci_body,
                                             p.w_body_radps, p.wheel_speed_radps), strict=True):
            assert got.tobytes() == want.tobytes()


def test_released_plant_frees_its_slot():
    from bench.sim import gravity_kernel as gk

    before = int(np.count_nonzero(gk.REGISTRY[:, gk.KEY_D]))
    p = Plant()
    assert np.count_nonzero(gk.REGISTRY[:, gk.KEY_D]) == before + 1
    p.close()
    assert np.count_nonzero(gk.REGISTRY[:, gk.KEY_D]) == before
