"""The WSP control law (bogie_sim_ros/wsp/controller.py) on prescribed sensor readings.

The thresholds and timers it documents, one behaviour per test.
"""
import math

import numpy as np
import pytest

from bogie_sim_ros.wsp import SlipWsp, WspController
from bogie_sim_ros.wsp.controller import APPLY, DUMP, HOLD, REAPPLY

R0 = 0.46
T = 0.01


def _law(n=4, **settings):
    law = SlipWsp(**settings)
    law.reset(n, R0)
    return law


def _omega(speeds):
    return np.asarray(speeds, dtype=float) / R0


def test_the_interface():
    assert issubclass(SlipWsp, WspController)
    law = _law()
    assert law.period == 0.01
    out = law.step(0.0, _omega([20.0] * 4))
    assert out.shape == (4, 2) and out.dtype == bool
    with pytest.raises(NotImplementedError):
        WspController().step(0.0, np.zeros(1))


def test_rolling_axles_energise_nothing():
    law = _law()
    v = 25.0
    for k in range(300):       # 3 s of a 0.8 m/s^2 service stop: no WSP action
        out = law.step(k * T, _omega([v - 0.8 * k * T] * 4))
        assert not out.any()
    assert law.reference_speed == pytest.approx(25.0 - 0.8 * 299 * T, rel=1e-12)


def _ramp_to(law, t, v_ref, axle_speed, axle=1):
    speeds = [v_ref] * law.num_axles
    speeds[axle] = axle_speed
    return law.step(t, _omega(speeds))


def test_slip_above_the_hold_threshold_holds_and_above_the_dump_threshold_dumps():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3)  # speed criterion alone
    v = 20.0
    for k in range(50):
        law.step(k * T, _omega([v] * 4))
    # hold threshold: slip_hold v + dv_min = 0.04 * 20 + 0.2 = 1.0 m/s
    out = _ramp_to(law, 0.50, v, v - 0.9)
    assert not out[1].any()
    out = _ramp_to(law, 0.51, v, v - 1.1)
    assert list(out[1]) == [True, False] and law.states[1] == HOLD
    assert not out[[0, 2, 3]].any()
    # dump threshold: 0.08 * 20 + 0.2 = 1.8 m/s
    out = _ramp_to(law, 0.52, v, v - 1.9)
    assert list(out[1]) == [True, True] and law.states[1] == DUMP


def test_deceleration_criterion_catches_a_slide_before_the_slip_does():
    law = _law()
    v = 20.0
    for k in range(50):
        law.step(k * T, _omega([v] * 4))
    # axle 1 decelerates at 15 m/s^2: after 40 ms it is only 0.6 m/s slow (slip 3 %), but its
    # filtered deceleration exceeds deceleration_dump = 5 m/s^2
    w = v
    states = []
    for k in range(50, 54):
        w -= 15.0 * T
        _ramp_to(law, k * T, v, w)
        states.append(law.states[1])
    assert v - w < 0.05 * v
    assert DUMP in states


def test_recovery_then_pulsed_reapply_then_apply():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3)
    v = 20.0
    for k in range(10):
        law.step(k * T, _omega([v] * 4))
    _ramp_to(law, 0.10, v, 15.0)
    assert law.states[1] == DUMP
    # the wheel re-accelerates (50 m/s^2): dump -> hold once the filtered deceleration has
    # turned into an acceleration, while it is still well below the reference
    w, t = 15.0, 0.10
    while law.states[1] == DUMP and t < 0.2:
        w += 0.5
        t += T
        _ramp_to(law, t, v, w)
    assert law.states[1] == HOLD and v - w > 1.0
    # back to within the re-apply threshold (0.02 * 20 + 0.1 = 0.5 m/s): pulsed re-apply
    holds = []
    t += T
    for _ in range(round(law.reapply_time / T) + 5):
        out = _ramp_to(law, t, v, v - 0.2)
        holds.append((law.states[1], bool(out[1, 0]), bool(out[1, 1])))
        t += T
    assert holds[0][0] == REAPPLY
    pulses = [h for (s, h, _) in holds if s == REAPPLY]
    # apply reapply_pulse (5 samples), hold reapply_pause (10 samples), repeated
    assert pulses[:15] == [False] * 5 + [True] * 10
    assert not any(d for (_, _, d) in holds)
    assert holds[-1] == (APPLY, False, False)


def test_minimum_reapply_before_a_new_hold():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3, reapply_time=0.0)
    v = 20.0
    law.step(0.0, _omega([v] * 4))
    _ramp_to(law, 0.01, v, v - 1.5)     # hold
    _ramp_to(law, 0.02, v, v)           # reapply (ends at once: reapply_time 0) -> apply
    _ramp_to(law, 0.03, v, v)
    assert law.states[1] == APPLY
    # a new small slip within min_reapply_time (0.2 s) does not hold again...
    out = _ramp_to(law, 0.04, v, v - 1.5)
    assert not out[1].any()
    # ...but a deep one dumps at once
    out = _ramp_to(law, 0.05, v, v - 3.0)
    assert out[1, 1]


def test_reference_speed_falls_at_its_limit_when_all_axles_slide():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3)
    for k in range(10):
        law.step(k * T, _omega([20.0] * 4))
    # all four axles drop at once to 10 m/s (a synchronous slide): the reference does not
    # follow; it falls at reference_deceleration_max (1.8 m/s^2) while all axles are
    # applied, then at the learnt vehicle deceleration (0: constant speed so far) plus the
    # margin, at least reference_deceleration_min (0.3 m/s^2)
    law.step(0.10, _omega([10.0] * 4))
    assert law.reference_speed == pytest.approx(20.0 - 1.8 * T)
    assert all(s == DUMP for s in law.states)
    law.step(0.11, _omega([10.0] * 4))
    assert law.reference_speed == pytest.approx(20.0 - 1.8 * T - 0.3 * T)


def test_reference_learns_the_vehicle_deceleration_while_all_axles_are_applied():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3)
    v = 20.0
    for k in range(300):      # 3 s at 0.6 m/s^2, six learning time constants
        law.step(k * T, _omega([v - 0.6 * k * T] * 4))
    assert law.vehicle_deceleration == pytest.approx(0.6, rel=0.01)
    law.step(3.0, _omega([5.0] * 4))              # all slide: all axles dumped
    v_ref = law.reference_speed
    law.step(3.01, _omega([5.0] * 4))
    # learnt 0.6 + margin 0.2 m/s^2 while sliding; the step that detected the slide still
    # learnt from a 1.8 m/s^2 fall (+0.024 m/s^2, one filter step of 10 ms / 0.5 s)
    assert (v_ref - law.reference_speed) / T == pytest.approx(0.8, abs=0.03)


def test_safety_timer_ends_a_release_that_lasts_too_long():
    law = _law(deceleration_hold=1e3, deceleration_dump=1e3, max_release_time=0.5)
    v = 20.0
    law.step(0.0, _omega([v] * 4))
    released = 0.0
    t = T
    while t < 2.0:
        out = _ramp_to(law, t, v, 0.0)      # axle 1 locked for good
        if out[1, 0]:
            released += T
        else:
            break
        t += T
    assert released == pytest.approx(0.5, abs=1.5 * T)
    # re-applied for at least the minimum re-apply time even though it is still locked
    for _ in range(round(law.min_reapply_time / T) - 1):
        t += T
        assert not _ramp_to(law, t, v, 0.0)[1].any()


def test_inactive_near_standstill():
    law = _law()
    for k in range(20):
        out = law.step(k * T, _omega([0.8, 0.0, 0.4, 0.8]))
        assert not out.any()


@pytest.mark.parametrize('settings, reason', [
    ({'slip_hold': 0.2, 'slip_dump': 0.1}, 'slip_hold <= slip_dump'),
    ({'period': 0.0}, 'period must be > 0'),
    ({'slip_hold': math.nan}, 'finite'),
    ({'bogus': 1.0}, 'unknown setting'),
    ({'min_speed': 'fast'}, 'not a number'),
])
def test_bad_settings_are_refused_with_the_reason(settings, reason):
    with pytest.raises(ValueError, match=reason):
        SlipWsp(**settings)


def test_bad_inputs_are_refused():
    law = _law(n=2)
    with pytest.raises(ValueError, match='expected 2'):
        law.step(0.0, np.zeros(3))
    with pytest.raises(ValueError, match='non-finite'):
        law.step(0.0, np.array([20.0, math.nan]))
    with pytest.raises(ValueError, match='wheel_radius'):
        law.reset(2, -1.0)
