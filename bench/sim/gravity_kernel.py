"""Compiled passive-force callback: central gravity, J2 and gravity gradient (DESIGN §4).

MuJoCo calls the passive callback at every integrator stage, so these state-dependent forces
are evaluated four times per RK4 step. The callback is a numba ``cfunc`` (C ABI, no Python in
the integrator stages). MuJoCo's callback is process-global, so the kernel dispatches on the
``mjData*`` it is handed: each `Plant` registers its MjData buffers in a slot of a registry
table, and the kernel finds the slot whose key equals that pointer. Several plants can
therefore step side by side in one process.

For every body b (mass m, centre of mass p = ``xipos``, central inertia I_b rotated by
``ximat``) the kernel applies, at p:

* the force m g(p), with point-mass gravity g = -mu p/|p|^3 (paper Eq. 40, corrected) plus
  the J2 term about the Earth's pole u (Vallado Eq. 8-30 written for any pole direction):
  g_J2 = -(3/2) J2 mu R^2 / r^5 [(1 - 5 (p.u)^2/r^2) p + 2 (p.u) u];
* the gravity-gradient torque tau = 3 mu / r^5 (p x I_b p), the full nonlinear form of paper
  Eq. 5 (= 3 mu/r^3 r_hat x I r_hat).

MuJoCo's world frame is a co-moving inertial frame (plant.py): its origin moves at constant
velocity during a step, so the ECI position of a body is origin_r + origin_v (t - origin_t) +
xipos, with t the integrator-stage time MuJoCo writes into ``mjData.time``.

Forces at each body's own centre of mass make the tidal torque of the bodies' offsets appear
by itself; summed, the torques equal 3 mu/r^3 r_hat x I_total r_hat to O(|d|/r) ~ 1e-7. The
generalised force is J^T [F; tau] with MuJoCo's ``cdof`` (com-based motion axes): for each dof
j in the body's kinematic chain, qfrc[j] += cdof_rot . (tau + (p - c_root) x F) + cdof_lin . F
(the same Jacobian as ``mj_jac``/``mj_applyFT``; tests compare against ``mj_applyFT``).
"""

import numpy as np
from numba import carray, cfunc, types
from numba.core import cgutils
from numba.extending import intrinsic

from bench.jit import njit

MAX_PLANTS = 64

# Registry slot layout (int64 words).
KEY_D, NBODY, XIPOS, XIMAT, SUBTREE_COM, CDOF, QFRC, MASS, INERTIA, ROOTID, CHAIN, MAXCHAIN, \
    PARAMS, TIME = range(14)
SLOT_WORDS = 16

# Parameter vector layout (float64).
P_MU, P_J2, P_RE, P_POLE_X, P_POLE_Y, P_POLE_Z, P_GRAVITY_ON, P_J2_ON, P_GG_ON = range(9)
# The co-moving frame (see plant.py): origin position, velocity (ECI) and the time they hold at.
P_ORIGIN_R, P_ORIGIN_V, P_ORIGIN_T = 9, 12, 15
N_PARAMS = 16

# The registry table lives for the whole process; its address is baked into the callback
# compiled below (compiled once per process, hence no numba on-disk cache for the cfunc).
REGISTRY = np.zeros((MAX_PLANTS, SLOT_WORDS), dtype=np.int64)


@intrinsic
def _int_to_voidptr(typingctx, src):
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return types.voidptr(src), codegen


@intrinsic
def _voidptr_to_int(typingctx, src):
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)

    return types.intp(src), codegen


def _f64(addr, shape):
    return carray(_int_to_voidptr(addr), shape, dtype=np.float64)


@njit(cache=True, nogil=True, error_model="numpy")
def apply_gravity(slot):
    """Add gravity, J2 and gravity-gradient generalised forces for one registered plant."""
    nbody = slot[NBODY]
    maxchain = slot[MAXCHAIN]
    xipos = carray(_int_to_voidptr(slot[XIPOS]), (nbody, 3), dtype=np.float64)
    ximat = carray(_int_to_voidptr(slot[XIMAT]), (nbody, 9), dtype=np.float64)
    com = carray(_int_to_voidptr(slot[SUBTREE_COM]), (nbody, 3), dtype=np.float64)
    mass = carray(_int_to_voidptr(slot[MASS]), (nbody,), dtype=np.float64)
    inertia = carray(_int_to_voidptr(slot[INERTIA]), (nbody, 3), dtype=np.float64)
    rootid = carray(_int_to_voidptr(slot[ROOTID]), (nbody,), dtype=np.int32)
    chain = carray(_int_to_voidptr(slot[CHAIN]), (nbody, maxchain), dtype=np.int64)
    prm = carray(_int_to_voidptr(slot[PARAMS]), (N_PARAMS,), dtype=np.float64)
    nv = 0
    for b in range(nbody):
        for k in range(maxchain):
            if chain[b, k] + 1 > nv:
                nv = chain[b, k] + 1
    cdof = carray(_int_to_voidptr(slot[CDOF]), (max(nv, 1), 6), dtype=np.float64)
    qfrc = carray(_int_to_voidptr(slot[QFRC]), (max(nv, 1),), dtype=np.float64)

    mu = prm[P_MU]
    k_j2 = -1.5 * prm[P_J2] * mu * prm[P_RE] * prm[P_RE] * prm[P_J2_ON]
    ux = prm[P_POLE_X]
    uy = prm[P_POLE_Y]
    uz = prm[P_POLE_Z]
    grav_on = prm[P_GRAVITY_ON]
    gg_on = prm[P_GG_ON]
    dt_origin = carray(_int_to_voidptr(slot[TIME]), (1,), dtype=np.float64)[0] - prm[P_ORIGIN_T]
    o0 = prm[P_ORIGIN_R] + prm[P_ORIGIN_V] * dt_origin
    o1 = prm[P_ORIGIN_R + 1] + prm[P_ORIGIN_V + 1] * dt_origin
    o2 = prm[P_ORIGIN_R + 2] + prm[P_ORIGIN_V + 2] * dt_origin

    for b in range(1, nbody):
        m = mass[b]
        if m <= 0.0:
            continue
        px = o0 + xipos[b, 0]
        py = o1 + xipos[b, 1]
        pz = o2 + xipos[b, 2]
        r2 = px * px + py * py + pz * pz
        if r2 < 1.0:
            continue  # a body parked at the Earth's centre (e.g. an unused CubeSat)
        r = np.sqrt(r2)
        r3 = r2 * r
        r5 = r3 * r2
        # Central gravity and J2, as a force at the centre of mass.
        s = -mu / r3
        ax = s * px
        ay = s * py
        az = s * pz
        z = px * ux + py * uy + pz * uz
        c1 = k_j2 / r5 * (1.0 - 5.0 * z * z / r2)
        c2 = k_j2 / r5 * 2.0 * z
        ax += c1 * px + c2 * ux
        ay += c1 * py + c2 * uy
        az += c1 * pz + c2 * uz
        fx = m * ax * grav_on
        fy = m * ay * grav_on
        fz = m * az * grav_on
        # Gravity gradient: tau = 3 mu / r^5 p x (R diag(I) R^T p).
        R = ximat[b]
        v0 = R[0] * px + R[3] * py + R[6] * pz
        v1 = R[1] * px + R[4] * py + R[7] * pz
        v2 = R[2] * px + R[5] * py + R[8] * pz
        w0 = inertia[b, 0] * v0
        w1 = inertia[b, 1] * v1
        w2 = inertia[b, 2] * v2
        ipx = R[0] * w0 + R[1] * w1 + R[2] * w2
        ipy = R[3] * w0 + R[4] * w1 + R[5] * w2
        ipz = R[6] * w0 + R[7] * w1 + R[8] * w2
        g = 3.0 * mu / r5 * gg_on
        tx = g * (py * ipz - pz * ipy)
        ty = g * (pz * ipx - px * ipz)
        tz = g * (px * ipy - py * ipx)
        # Moment about the root's subtree CoM (cdof's reference point).
        root = rootid[b]
        ox = xipos[b, 0] - com[root, 0]
        oy = xipos[b, 1] - com[root, 1]
        oz = xipos[b, 2] - com[root, 2]
        mx = tx + (oy * fz - oz * fy)
        my = ty + (oz * fx - ox * fz)
        mz = tz + (ox * fy - oy * fx)
        for k in range(maxchain):
            j = chain[b, k]
            if j < 0:
                break
            c = cdof[j]
            qfrc[j] += c[0] * mx + c[1] * my + c[2] * mz + c[3] * fx + c[4] * fy + c[5] * fz


def _make_callback(registry_addr):
    @cfunc(types.void(types.voidptr, types.voidptr), nopython=True, error_model="numpy")
    def passive(m_ptr, d_ptr):
        table = carray(_int_to_voidptr(registry_addr), (MAX_PLANTS, SLOT_WORDS), dtype=np.int64)
        key = _voidptr_to_int(d_ptr)
        for i in range(MAX_PLANTS):
            if table[i, KEY_D] == key:
                apply_gravity(table[i])
                return

    return passive


CALLBACK = _make_callback(REGISTRY.ctypes.data)
