"""Wheel-slide-protection control laws: the interface and the example law.

The :class:`WspController` interface and the example law :class:`SlipWsp` (ROS-free, numpy
only).

The plant a WSP unit sees: per axle a tooth-wheel speed sensor (angular velocity as
measured, rad/s) and two valves on the brake cylinder, **hold** (inlet closed: the pressure
stays) and **dump** (cylinder vented). A law is stepped at its own period ``period`` with the
sensor readings and returns the valve commands; it never sees the true vehicle speed, the true
wheel speed or the brake pressure. The offline runner (``bogie_sim wsp-test``) and the ROS
example controller (``bogie_wsp_controller``) both drive these classes, so what is tested
offline is what runs on the topics.

:class:`SlipWsp` follows the principles of EN 15595:2018 (*Railway applications - Braking - Wheel
slide protection*): control of the brake force through the pneumatic actuation (its §5.1.3.1),
a WSP watchdog or safety timer (§5.1.4), bounded air use (§5.1.5); and the architecture of the
WSP units tested on HIL rigs (Pugi et al., *HIL testing of wheel slide protection systems*,
Railway Engineering Science 31 (2023): an ECU estimates the sliding of each axle from the
tachometers and drives refill and dump valves, EVR / EVS). The standard's numeric limits are
not reproduced here (its text could not be read from here); the defaults below are this
project's choices, documented per parameter:

1. **Reference speed from the axles only**: the fastest axle's peripheral speed, limited in how
   fast it may fall and (while an axle is under WSP action) rise. The fall limit is
   ``reference_deceleration_max`` (above what the brake can do on dry rail) while no axle is
   under WSP action; while one is, it is the vehicle's own deceleration learnt while all axles
   were applied (the reference's deceleration, filtered over ``reference_learning_time``) plus
   ``reference_deceleration_margin``, at least ``reference_deceleration_min``. When all axles
   slide together the reference thus goes on at the vehicle's last plausible deceleration
   instead of following them down (the classic failure of a fastest-axle reference).
2. **Slide detection by two criteria**, each axle separately: the speed difference to the
   reference (``slip * v_ref + speed_difference_min``), and the axle's own deceleration (a
   wheel that decelerates faster than the vehicle can has started to slide), the latter once
   the axle is at least ``speed_difference_min`` behind the reference (the derivative of a
   tooth-wheel signal is noisy: a rolling axle must not be released by its noise).
3. **Hold / dump / re-apply**: a beginning slide holds the pressure, a deep slide or a steep
   deceleration dumps it; the dump ends when the wheel re-accelerates (recovery), the hold when
   the speed difference has fallen below the re-apply threshold; the brake is then re-applied
   in pulses (apply ``reapply_pulse``, hold ``reapply_pause``) for ``reapply_time``, and each
   re-application lasts at least ``min_reapply_time`` before a new hold (a dump may still
   interrupt it): the cylinder is actually refilled between two releases.
4. **Safety timer**: no axle is kept released (hold or dump) longer than ``max_release_time``
   without a re-application: afterwards the valves are de-energised and the brake follows the
   demand for at least ``min_reapply_time`` (the watchdog of EN 15595 §5.1.4).
5. **Inactive near standstill** (``v_ref < min_speed``): valves de-energised.
"""
import math

import numpy as np

__all__ = ['APPLY', 'DUMP', 'HOLD', 'REAPPLY', 'SlipWsp', 'WspController']

APPLY, HOLD, DUMP, REAPPLY = 'apply', 'hold', 'dump', 'reapply'


class WspController:
    """Base class of a wheel-slide-protection control law, stepped at its own period.

    A subclass sets ``period`` (s) and implements :meth:`reset` and :meth:`step`. The runner
    calls ``reset(num_axles, wheel_radius)`` once before a run, then ``step(t, omega)`` every
    ``period`` seconds of simulated time with the sensors' last samples, and energises the
    valves as returned until the next call.
    """

    period: float = 0.01          # s, sampling period of the control law

    def reset(self, num_axles: int, wheel_radius: float) -> None:
        """Prepare for a run of ``num_axles`` axles with wheels of ``wheel_radius`` (m)."""
        raise NotImplementedError

    def step(self, time: float, sensor_angular_velocity: np.ndarray) -> np.ndarray:
        """Return the valve commands for the sensor readings at ``time`` (s).

        sensor_angular_velocity: (num_axles,) rad/s as the tooth-wheel sensors measure it.
        Returns (num_axles, 2) bool: column 0 = hold valve energised, column 1 = dump valve
        energised.
        """
        raise NotImplementedError


_DEFAULTS = {
    # s: 100 Hz, a usual WSP electronics cycle and the default sensor sample rate
    'period': 0.01,
    # relative slip (v_ref - v) / v_ref thresholds; the adhesion peak of a contaminated rail
    # lies at a few percent slip
    'slip_hold': 0.04,
    'slip_dump': 0.08,
    'slip_reapply': 0.02,
    # m/s added to every speed-difference threshold: keeps sensor quantisation and noise from
    # triggering at low speed
    'speed_difference_min': 0.2,
    # m/s^2 wheel (peripheral) deceleration: above the vehicle's own on dry rail (an
    # emergency brake's 1.2-1.5 m/s^2), so only a wheel that has started to slide reaches it
    'deceleration_hold': 2.5,
    'deceleration_dump': 5.0,
    # m/s^2 wheel acceleration that shows a dumped wheel is recovering
    'acceleration_recover': 1.0,
    # m/s^2: how fast the reference speed may fall with no axle under WSP action (above an
    # emergency brake's 1.2-1.5 m/s^2 on dry rail), and rise
    'reference_deceleration_max': 1.8,
    'reference_acceleration_max': 2.0,
    # while an axle is under WSP action: learnt deceleration + margin, at least the minimum
    # (m/s^2); learning filter time constant (s)
    'reference_deceleration_margin': 0.2,
    'reference_deceleration_min': 0.3,
    'reference_learning_time': 0.5,
    # s: time constant of the deceleration filter (one tooth-wheel sample is too noisy)
    'deceleration_filter': 0.03,
    # s: re-application timing
    'reapply_pulse': 0.05,
    'reapply_pause': 0.10,
    'reapply_time': 1.0,
    'min_reapply_time': 0.2,
    # s: safety timer of a continuous release
    'max_release_time': 3.0,
    # m/s: below this reference speed the WSP is inactive
    'min_speed': 1.0,
}


class SlipWsp(WspController):
    """The example WSP (see the module docstring).

    Reference speed from the axles, slip and deceleration criteria, hold / dump / pulsed
    re-apply, safety timer.

    Every keyword of ``_DEFAULTS`` may be given (same name, SI units); unknown names or values
    out of range raise ValueError with the reason.

    After :meth:`step`, ``reference_speed`` (m/s), ``wheel_speed`` (m/s, per axle),
    ``deceleration`` (m/s^2, per axle, filtered) and ``states`` (per axle, one of
    ``apply``/``hold``/``dump``/``reapply``) show what the law decided on.
    """

    def __init__(self, **settings):
        unknown = sorted(set(settings) - set(_DEFAULTS))
        if unknown:
            raise ValueError(f'SlipWsp: unknown setting(s) {", ".join(unknown)}; valid: '
                             f'{", ".join(sorted(_DEFAULTS))}')
        values = dict(_DEFAULTS)
        for name, value in settings.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'SlipWsp: {name} = {value!r} is not a number')
            value = float(value)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'SlipWsp: {name} = {value!r} must be a finite number >= 0')
            values[name] = value
        for name in ('period', 'deceleration_filter', 'reference_deceleration_max',
                     'reference_deceleration_min', 'reference_learning_time', 'reapply_pulse'):
            if values[name] <= 0.0:
                raise ValueError(f'SlipWsp: {name} must be > 0')
        if not values['slip_reapply'] < values['slip_hold'] <= values['slip_dump'] < 1.0:
            raise ValueError('SlipWsp: need slip_reapply < slip_hold <= slip_dump < 1')
        if values['deceleration_hold'] > values['deceleration_dump']:
            raise ValueError('SlipWsp: need deceleration_hold <= deceleration_dump')
        self.settings = values
        for name, value in values.items():
            setattr(self, name, value)
        self.num_axles = 0
        self.wheel_radius = 0.0

    def reset(self, num_axles: int, wheel_radius: float) -> None:
        """Prepare for a run of ``num_axles`` axles with wheels of ``wheel_radius`` (m)."""
        if not (isinstance(num_axles, (int, np.integer)) and num_axles >= 1):
            raise ValueError(f'SlipWsp.reset: num_axles = {num_axles!r} is not a positive '
                             'integer')
        if not (math.isfinite(wheel_radius) and wheel_radius > 0.0):
            raise ValueError(f'SlipWsp.reset: wheel_radius = {wheel_radius!r} m is not > 0')
        n = self.num_axles = int(num_axles)
        self.wheel_radius = float(wheel_radius)
        self.reference_speed = math.nan
        self.vehicle_deceleration = 0.0    # learnt while all axles are applied, m/s^2
        self.states = [APPLY] * n
        # per axle, as Python floats (the law runs every 10 ms of a stop: element access to
        # numpy arrays would cost more than the law's arithmetic)
        self._wheel_speed = [0.0] * n
        self._deceleration = [0.0] * n
        self._since = [0.0] * n            # time in the current state, s
        self._released = [0.0] * n         # time continuously released (hold or dump), s
        self._reapply_clock = [0.0] * n    # time within the pulsed re-application, s
        self._applied = [math.inf] * n     # time the brake has been (re)applied, s
        self._forced = [False] * n         # re-applied by the safety timer
        self._last_time = math.nan
        self._valves = np.zeros((n, 2), dtype=bool)

    @property
    def wheel_speed(self) -> np.ndarray:
        """Per axle, the sensed peripheral speed of the last step, m/s."""
        return np.array(self._wheel_speed)

    @property
    def deceleration(self) -> np.ndarray:
        """Per axle, the filtered wheel deceleration of the last step, m/s^2."""
        return np.array(self._deceleration)

    # ------------------------------------------------------------------ the law
    def _update_reference(self, v, dt):
        fastest = max(v)
        if not math.isfinite(self.reference_speed):
            self.reference_speed = fastest
            return
        applied = all(s == APPLY for s in self.states)
        if applied:
            fall = self.reference_deceleration_max
        else:
            fall = min(self.reference_deceleration_max,
                       max(self.reference_deceleration_min,
                           self.vehicle_deceleration + self.reference_deceleration_margin))
        lo = self.reference_speed - fall * dt
        # while all axles are applied (none released) the fastest is rolling: follow it up
        # (start-up, a sensor back from a dropout); a released axle recovering is not the
        # vehicle, its rise is limited
        hi = math.inf if applied else self.reference_speed + self.reference_acceleration_max * dt
        new = min(max(fastest, lo), hi)
        if applied:
            k = 1.0 - math.exp(-dt / self.reference_learning_time)
            decel = min(max((self.reference_speed - new) / dt, 0.0),
                        self.reference_deceleration_max)
            self.vehicle_deceleration += k * (decel - self.vehicle_deceleration)
        self.reference_speed = new

    def step(self, time: float, sensor_angular_velocity: np.ndarray) -> np.ndarray:
        """Return the (num_axles, 2) hold/dump commands for the readings (rad/s) at ``time``."""
        omega = np.asarray(sensor_angular_velocity, dtype=float)
        if omega.shape != (self.num_axles,):
            raise ValueError(f'SlipWsp.step: expected {self.num_axles} angular velocities, got '
                             f'shape {omega.shape}')
        w = omega.tolist()
        if not (all(map(math.isfinite, w)) and math.isfinite(time)):
            raise ValueError(f'SlipWsp.step: non-finite input (time {time!r}, angular '
                             f'velocities {w})')
        dt = self.period if not math.isfinite(self._last_time) else time - self._last_time
        if dt <= 0.0:
            return self._valves.copy()
        first = not math.isfinite(self._last_time)
        self._last_time = time
        r = self.wheel_radius
        v = [abs(x) * r for x in w]
        if first:
            accel = [0.0] * self.num_axles
        else:
            accel = [-(a - b) / dt for a, b in zip(v, self._wheel_speed, strict=True)]
        # first-order filter of the wheel deceleration (exact for a constant input over dt)
        k = 1.0 - math.exp(-dt / self.deceleration_filter)
        decel = self._deceleration = [d + k * (a - d) for d, a in
                                      zip(self._deceleration, accel, strict=True)]
        self._wheel_speed = v
        self._update_reference(v, dt)
        v_ref = self.reference_speed
        valves = []
        for i in range(self.num_axles):
            state = self._next_state(i, v_ref, v[i], decel[i], dt)
            if state != self.states[i]:
                self.states[i] = state
                self._since[i] = 0.0
                if state == REAPPLY:
                    self._reapply_clock[i] = 0.0
                if state in (APPLY, REAPPLY):
                    self._applied[i] = 0.0
            hold = state in (HOLD, DUMP)
            if state == REAPPLY:
                # pulsed re-application: apply for reapply_pulse, hold for reapply_pause
                cycle = self.reapply_pulse + self.reapply_pause
                hold = (self._reapply_clock[i] % cycle) >= self.reapply_pulse
                self._reapply_clock[i] += dt
            valves.append((hold, state == DUMP))
            self._released[i] = self._released[i] + dt if state in (HOLD, DUMP) else 0.0
            self._since[i] += dt
            self._applied[i] += dt
        self._valves = np.array(valves, dtype=bool)
        return self._valves.copy()

    def _next_state(self, i, v_ref, v, decel, dt):
        state = self.states[i]
        if not v_ref >= self.min_speed:
            return APPLY
        if state in (HOLD, DUMP) and self._released[i] + dt > self.max_release_time:
            self._forced[i] = True
            return APPLY            # safety timer: re-apply whatever the slip
        if self._forced[i]:
            if self._applied[i] < self.min_reapply_time:
                return APPLY        # after the safety timer: a full minimum re-application
            self._forced[i] = False
        dv = v_ref - v
        dv_hold = self.slip_hold * v_ref + self.speed_difference_min
        dv_dump = self.slip_dump * v_ref + self.speed_difference_min
        dv_reapply = self.slip_reapply * v_ref + 0.5 * self.speed_difference_min
        # the deceleration criterion counts once the axle has fallen behind by more than
        # speed_difference_min: a noisy derivative of a rolling axle must not release it
        behind = dv > self.speed_difference_min
        dump = dv > dv_dump or (behind and decel > self.deceleration_dump)
        hold = dv > dv_hold or (behind and decel > self.deceleration_hold)
        if state in (APPLY, REAPPLY):
            if dump:
                return DUMP
            if hold and self._applied[i] >= self.min_reapply_time:
                return HOLD
            if state == REAPPLY and self._since[i] + dt >= self.reapply_time:
                return APPLY
            return state
        if state == HOLD:
            if dump:
                return DUMP
            if dv < dv_reapply and decel < self.deceleration_hold:
                return REAPPLY
            return HOLD
        # DUMP: until the wheel re-accelerates or the difference has come down
        if -decel > self.acceleration_recover or dv < dv_hold:
            return HOLD
        return DUMP
