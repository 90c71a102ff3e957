"""The bundles of arrays the kernels take (bundle.py): one set of arrays seen from both sides.

A compiled bundle is a numba StructRef with a namedtuple view for Python; these tests pin what
the step relies on: the view and the compiled fields are the same arrays (an in-place change on
either side is seen on the other), construction by position or name as for a namedtuple,
``_replace``, and the lifetime of fields that compiled code does not count (``uncounted``):
the Python side holds them. Without numba the bundles are the namedtuples themselves
(test_jit_fallback runs whole simulations that way).
"""
import gc

import numpy as np
import pytest

from bogie_sim_ros.physics import Simulation
from bogie_sim_ros.physics import model as mdl
from bogie_sim_ros.physics._jit import JIT_ENABLED, njit
from bogie_sim_ros.physics.bundle import ArrayBundle, uncounted

pytestmark = pytest.mark.skipif(not JIT_ENABLED, reason='compiled bundles need numba')


@njit
def _bump_brake_torque(commands, value):
    """Add ``value`` to every brake torque, in compiled code; return the first one."""
    for i in range(commands.brake_torque.shape[0]):
        commands.brake_torque[i] += value
    return commands.brake_torque[0]


@njit
def _brake_torque_field(commands):
    """Return the bundle's brake_torque field as compiled code reads it."""
    return commands.brake_torque


@njit
def _write_through_uncounted(a, b):
    """Write through uncounted views of a nested tuple; return the scalar passed through."""
    views = uncounted((a, (b, 2.5)))
    views[0][0] = 1.0
    views[1][0][1] = 3.0
    return views[1][1]


def _commands(nw=2):
    return mdl.Commands(brake_torque=np.zeros(nw), traction_torque=np.zeros(nw),
                        lateral_force=np.zeros(nw), friction_coefficient=np.zeros((nw, 2)),
                        falling_friction=np.zeros((nw, 2, 2)))


def test_compiled_and_python_sides_share_the_arrays():
    commands = _commands()
    assert isinstance(commands, ArrayBundle)
    commands.brake_torque[1] = 3.0e3            # Python writes, compiled code reads
    assert _bump_brake_torque(commands, 1.0e3) == 1.0e3
    # compiled code wrote in place: the Python view sees it (exact: the same memory)
    np.testing.assert_array_equal(commands.brake_torque, [1.0e3, 4.0e3])


def test_positional_and_named_construction_agree():
    arrays = _commands().arrays
    by_position = mdl.Commands(*arrays)
    assert by_position.arrays._fields == mdl.COMMANDS_FIELDS
    for a, b in zip(by_position.arrays, arrays, strict=True):
        assert a is b
    with pytest.raises(TypeError):
        mdl.Commands(np.zeros(2))                # fields missing: as a namedtuple refuses


def test_a_field_cannot_be_rebound():
    commands = _commands()
    with pytest.raises(AttributeError):
        commands.brake_torque = np.ones(2)    # compiled code would go on with the old array


def test_replace_gives_a_new_bundle_sharing_the_other_arrays():
    commands = _commands()
    torque = np.full(2, 5.0)
    other = commands._replace(brake_torque=torque)
    assert other.brake_torque is torque and other.traction_torque is commands.traction_torque
    assert _bump_brake_torque(other, 1.0) == 6.0
    np.testing.assert_array_equal(commands.brake_torque, [0.0, 0.0])


def test_a_simulation_runs_on_bundles():
    sim = Simulation()
    for bundle in (sim.model.data, sim.commands, sim.plant.data):
        assert isinstance(bundle, ArrayBundle)
    x0 = float(sim.state.q[mdl.IX])
    sim.advance(0.01)
    # 10 ms at the default initial_speed 25 m/s: 0.25 m forward (the state is written in
    # place by the compiled loop; 1 mm allows for the speed change of 10 ms of free rolling)
    assert abs(sim.state.q[mdl.IX] - x0 - 0.25) < 1e-3


def test_a_field_returned_whole_is_the_python_array():
    commands = _commands()
    # an uncounted view keeps its parent: numba returns that numpy array, not a new one
    assert _brake_torque_field(commands) is commands.brake_torque


def test_the_bundle_keeps_its_arrays_alive():
    # the arrays referenced by the bundle only: its fields in compiled code are views that
    # do not count a reference, so the Python side must hold them
    commands = mdl.Commands(brake_torque=np.full(2, 7.0), traction_torque=np.zeros(2),
                            lateral_force=np.zeros(2), friction_coefficient=np.zeros((2, 2)),
                            falling_friction=np.zeros((2, 2, 2)))
    gc.collect()
    junk = [np.full(2, -1.0) for _ in range(1000)]   # would reuse freed memory
    assert _bump_brake_torque(commands, 1.0) == 8.0
    assert len(junk) == 1000


def test_uncounted_views_write_through_nested_tuples():
    a, b = np.zeros(2), np.zeros(2)
    assert _write_through_uncounted(a, b) == 2.5     # a scalar passes through unchanged
    np.testing.assert_array_equal(a, [1.0, 0.0])
    np.testing.assert_array_equal(b, [0.0, 3.0])
