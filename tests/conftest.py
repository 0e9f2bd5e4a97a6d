"""Shared test fixtures: model variants built with MjSpec edits of models/prox1/prox1.xml."""

import mujoco
import numpy as np
import pytest
from hypothesis import settings

from bench.sim import names
from bench.sim.plant import load_spec, lock_wheels

# The first example of a property test may compile a numba kernel (about a second, once per
# machine: numba caches it on disk); hypothesis's per-example deadline would call that flaky.
settings.register_profile("bench", deadline=None)
settings.load_profile("bench")

# Paper Table XVII: R3/Prox-1 principal moments of inertia (kg m^2), total with wheels.
TABLE_XVII_KGM2 = np.diag([3.78, 3.80, 1.21])


def single_body_spec(com_offset_m=(0.0, 0.0, 0.0)) -> mujoco.MjSpec:
    """The bus alone (no rotors, no CubeSat), with its CoM moved to `com_offset_m`."""
    spec = lock_wheels(load_spec())
    for body in (*names.WHEEL_BODIES, names.CUBESAT_BODY):
        spec.delete(spec.body(body))
    for key in list(spec.keys):
        spec.delete(key)
    spec.body(names.BUS_BODY).ipos = list(com_offset_m)
    return spec


@pytest.fixture
def locked_model() -> mujoco.MjModel:
    """Bus with the wheel rotors welded to it: a rigid body with Table XVII inertia."""
    return lock_wheels(load_spec()).compile()
