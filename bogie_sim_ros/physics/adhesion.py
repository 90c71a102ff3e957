"""Adhesion as the rail offers it: low-adhesion zones, sudden changes in time, rail cleaning.

Numba kernels over flat arrays, called inside the compiled step loop, and a small Python
object (:class:`RailAdhesion`) that builds their arrays from the parameters.

Track coordinate
----------------
x along the track, m: wheelset 0 starts at x = 0, the others at their own negative x (minus
their distance behind wheelset 0). A contact's track x is the x of its contact point.

Zones
-----
``adhesion_zones.start[k] <= x < adhesion_zones.end[k]`` on the rail(s) ``adhesion_zones.rail[k]``
(``both``, ``left`` or ``right``) offers the *contaminated* characteristic of zone k: friction
coefficient ``adhesion_zones.friction_coefficient[k]`` (the mu0 of the falling law) and,
optionally, its own falling-friction parameters ``adhesion_zones.fall_A[k]`` /
``adhesion_zones.fall_B[k]`` (default: the global ``adhesion.fall_A`` / ``adhesion.fall_B``).
Outside every zone the *clean* characteristic applies: ``friction_coefficient`` (per wheelset,
changeable at run time, and stepped in time by ``adhesion_schedule``) with the global falling
law. Zones may overlap: **the later zone in the list wins** where they do (a short patch of
extremely low adhesion inside a longer wet stretch is one zone after the other), on the rails
it names; on a rail it does not name the earlier zone still applies.

Sudden changes in time
----------------------
``adhesion_schedule.times[k]`` (s of the run, from the start or the last reset) sets the clean
friction coefficient of all wheelsets to ``adhesion_schedule.friction_coefficients[k]``; the
latest change wins: a run-time ``set_friction_coefficient`` overrides the steps before it, the
steps after it apply at their times. Zones keep their own (contaminated) values.

Rail cleaning
-------------
Each rail carries a memory, over its zones only, of the frictional energy dissipated on it per
metre, ``e(x)`` in J/m: every wheel that passes adds its creep power (creep force times slip
velocity, W) times the step, spread uniformly over the stretch of rail its contact point
covered during the step (so ``e = P / V``: the dissipated energy per metre of travel). The
energy moves the metre from its contaminated to its clean characteristic::

    c(x) = exp(-e(x) / E_c),                                    contamination left, 1 -> 0
    mu0(x) = mu_clean + (mu_zone - mu_clean) c(x),              likewise fall_A and fall_B

with ``E_c = adhesion.cleaning_energy`` (J/m of one rail that removes 63 % = 1 - 1/e of the
contamination; 0 = no cleaning, c = 1). Source: Voltr & Lata, *Transient wheel-rail adhesion
characteristics under the cleaning effect of sliding*, Vehicle System Dynamics 53 (2015)
605-618, describe measured adhesion characteristics as transitions between the steady
characteristics of the contaminated and of the cleaned surface, driven by the energy
dissipated in the contact, for use with any contact model that takes mu as input; Allotta,
Meli, Ridolfi & Rindi, *Development of an innovative wheel-rail contact model for the analysis
of degraded adhesion in railway systems*, Tribology International (2014; Elsevier PII
S0301679X13003101), model the cleaning of the surfaces by the energy dissipated in large
sliding and the resulting adhesion recovery (validated on Velim runs of a UIC-Z1 coach with
WSP). Both were read here in their
abstracts only: the exponential form in the energy per metre of rail, and the linear blend of
the two characteristics, are this module's choices in their spirit, not their published
equations; E_c has no published value behind it here and is a calibration parameter.

Cells
-----
A zone's memory is ``ceil((end - start) / adhesion.cell_length)`` cells per rail it names
(equal cells tiling the zone exactly), piecewise constant. The default cell of 50 mm is a few
contact-patch lengths (2a is 10-15 mm for the paper's 55 kN wheel load) and one to two steps of
travel at 25-40 m/s and 1 kHz; the energy profile it resolves varies over metres (WSP slip
cycles of 0.1-1 s at tens of m/s), so the cell is far below that scale, at 320 bytes per metre
of zone with both rails. A contact reads its cell's *successor* (the next cell ahead of it): a
wheel deposits only on rail it has already covered, so it never sees its own cleaning, and the
axles behind see all of it, read at most two cells (0.1 m) ahead of their contact. The last
cell of a zone is read as uncleaned (it has no successor inside the zone).
"""
import math

import numpy as np

from ._jit import JIT_ENABLED, njit
from .bundle import ArrayBundle, BundleType, define_bundle, namedtuple_bundle, uncounted
from .params import (
    MODEL_WHEELSETS,
    PARAMETERS,
    RAILS,
    check_adhesion_params,
    friction_per_wheelset,
    zone_cell_counts,
    zone_lists,
)

__all__ = [
    'N_ZONE_FIELDS',
    'RAILS',
    'RUNTIME_PARAMETERS',
    'ZF_CELL',
    'ZF_END',
    'ZF_FALLA',
    'ZF_FALLB',
    'ZF_MU',
    'ZF_NCELLS',
    'ZF_OFFSET',
    'ZF_RAIL',
    'ZF_START',
    'AdhesionData',
    'RailAdhesion',
    'adhesion_after_step',
    'adhesion_before_step',
    'available_friction',
    'check_adhesion_params',
    'deposit_friction_energy',
    'stored_energy',
    'zone_at',
]

# RAILS (params.py): the values of ``adhesion_zones.rail``; a zone's ZF_RAIL is the index.

# Zone array, one row per zone (floats): start, end (m), mu0 of the contaminated characteristic,
# rail code, fall_A, fall_B (s/m), first memory cell on the left rail and on the right rail
# (-1: the zone does not cover that rail), number of cells per rail, cell length (m).
ZF_START = 0
ZF_END = 1
ZF_MU = 2
ZF_RAIL = 3
ZF_FALLA = 4
ZF_FALLB = 5
ZF_OFFSET = 6        # 2 values: left, right
ZF_NCELLS = 8
ZF_CELL = 9
N_ZONE_FIELDS = 10

#: The adhesion parameters that may change while a simulation runs (the schema's ``runtime``
#: ones: all zone lists and the cleaning energy; the schedule and the cell length are fixed)
RUNTIME_PARAMETERS = tuple(name for name, spec in PARAMETERS.items()
                           if spec.runtime and name.startswith('adhesion'))


# ============================================================================ kernels
@njit
def zone_at(zones, x, side):
    """Index of the zone that applies at track x on rail ``side`` (0 left, 1 right), or -1.

    The later zone wins where zones overlap; a zone naming the other rail does not apply.
    """
    for k in range(zones.shape[0] - 1, -1, -1):
        if zones[k, ZF_OFFSET + side] >= 0.0 and zones[k, ZF_START] <= x < zones[k, ZF_END]:
            return k
    return -1


@njit
def _next_boundary(zones, x, side):
    """Smallest zone start or end on rail ``side`` strictly above x (inf if none)."""
    nxt = math.inf
    for k in range(zones.shape[0]):
        if zones[k, ZF_OFFSET + side] < 0.0:
            continue
        s = zones[k, ZF_START]
        e = zones[k, ZF_END]
        if x < s < nxt:
            nxt = s
        if x < e < nxt:
            nxt = e
    return nxt


@njit
def available_friction(track_x, time, base_mu, base_fall_A, base_fall_B, schedule_times,
                       schedule_mu, zones, energy, cleaning_energy, mu_out, fall_A_out,
                       fall_B_out):
    """Friction characteristic available at each contact now (see the module notes).

    Parameters
    ----------
    track_x : ndarray (n_wheelsets, 2)
        Track x of the contact points (left, right), m.
    time : float
        Time of the run, s (the schedule's clock).
    base_mu : ndarray (n_wheelsets,)
        Clean friction coefficient of each wheelset (``friction_coefficient``), used until the
        first schedule step that is due.
    base_fall_A, base_fall_B : float
        Falling-friction parameters of the clean characteristic (1, s/m).
    schedule_times, schedule_mu : ndarray (n_steps,)
        Sorted times (s) and clean friction coefficients of the steps still in force or ahead.
    zones : ndarray (n_zones, N_ZONE_FIELDS)
        Zone rows (``ZF_*`` columns).
    energy : ndarray (n_cells + 2,)
        Rail memory, J per cell (the last two slots hold energy dissipated outside the zones,
        left and right rail, for the bookkeeping).
    cleaning_energy : float
        E_c in J/m of one rail; <= 0 turns cleaning off.
    mu_out, fall_A_out, fall_B_out : ndarray (n_wheelsets, 2)
        Filled with mu0 (1), fall_A (1) and fall_B (s/m) per contact.
    """
    clean = -1.0
    for k in range(schedule_times.shape[0]):
        if schedule_times[k] <= time + 1e-12:
            clean = schedule_mu[k]
        else:
            break
    nw = track_x.shape[0]
    for i in range(nw):
        mu_clean = base_mu[i] if clean < 0.0 else clean
        for side in range(2):
            x = track_x[i, side]
            k = zone_at(zones, x, side)
            if k < 0:
                mu_out[i, side] = mu_clean
                fall_A_out[i, side] = base_fall_A
                fall_B_out[i, side] = base_fall_B
                continue
            c = 1.0                     # contamination left (1: as laid)
            if cleaning_energy > 0.0:
                h = zones[k, ZF_CELL]
                n = int(zones[k, ZF_NCELLS])
                # successor of the contact's cell: rail the contact has not covered yet
                j = math.floor((x - zones[k, ZF_START]) / h) + 1   # an int64 under numba too
                if j < n:
                    e_per_m = energy[int(zones[k, ZF_OFFSET + side]) + j] / h
                    c = math.exp(-e_per_m / cleaning_energy)
            # written from the zone's values so that c = 1 gives them exactly
            w = 1.0 - c
            mu_out[i, side] = zones[k, ZF_MU] + (mu_clean - zones[k, ZF_MU]) * w
            fall_A_out[i, side] = zones[k, ZF_FALLA] + (base_fall_A - zones[k, ZF_FALLA]) * w
            fall_B_out[i, side] = zones[k, ZF_FALLB] + (base_fall_B - zones[k, ZF_FALLB]) * w


@njit
def _deposit_in_zone(zones, k, side, lo, hi, amount, energy):
    """Spread ``amount`` J uniformly over [lo, hi] (inside zone k) on rail ``side``."""
    start = zones[k, ZF_START]
    h = zones[k, ZF_CELL]
    n = int(zones[k, ZF_NCELLS])
    base = int(zones[k, ZF_OFFSET + side])
    j0 = min(n - 1, max(0, math.floor((lo - start) / h)))   # an int64 under numba too
    length = hi - lo
    if not length > 0.0:
        energy[base + j0] += amount
        return
    j1 = min(n - 1, max(0, math.floor((hi - start) / h)))
    given = 0.0
    for j in range(j0, j1):
        overlap = min(hi, start + (j + 1) * h) - max(lo, start + j * h)
        if overlap > 0.0:
            share = amount * (overlap / length)
            energy[base + j] += share
            given += share
    energy[base + j1] += amount - given     # the remainder: exact bookkeeping


@njit
def deposit_friction_energy(x_from, x_to, power, dt, zones, energy):
    """Add each contact's dissipated energy ``power * dt`` to the rail memory.

    The energy is spread uniformly over the rail between ``x_from`` and ``x_to`` (the stretch
    the contact point covered during the step), split among the zones that win along it;
    what falls outside every zone is added to the outside slots (``energy[-2:]``: left,
    right), so ``energy.sum()`` is exactly the energy deposited.

    Parameters
    ----------
    x_from, x_to : ndarray (n_wheelsets, 2)
        Track x of each contact point at the start and at the end of the step, m.
    power : ndarray (n_wheelsets, 2)
        Frictional power of each contact, W (creep force times slip velocity, >= 0; negative
        values are ignored).
    dt : float
        Step, s.
    zones : ndarray (n_zones, N_ZONE_FIELDS)
    energy : ndarray (n_cells + 2,)
        Rail memory, J per cell, updated in place.
    """
    n_out = energy.shape[0] - 2
    for i in range(x_from.shape[0]):
        for side in range(2):
            amount = power[i, side] * dt
            if not amount > 0.0:
                continue
            a = x_from[i, side]
            b = x_to[i, side]
            lo = min(a, b)
            hi = max(a, b)
            length = hi - lo
            if not length > 0.0:
                k = zone_at(zones, lo, side)
                if k >= 0:
                    _deposit_in_zone(zones, k, side, lo, lo, amount, energy)
                else:
                    energy[n_out + side] += amount
                continue
            # walk [lo, hi] piece by piece between zone boundaries; each piece has one winner
            cur = lo
            left = amount
            while cur < hi:
                nxt = min(hi, _next_boundary(zones, cur, side))
                share = left if nxt >= hi else amount * ((nxt - cur) / length)
                left -= share
                k = zone_at(zones, cur, side)
                if k >= 0:
                    _deposit_in_zone(zones, k, side, cur, nxt, share, energy)
                else:
                    energy[n_out + side] += share
                cur = nxt


@njit
def stored_energy(energy):
    """Return the energy held by the zone cells (both rails), J.

    The dissipated energy minus what fell outside every zone.
    """
    total = 0.0
    for j in range(energy.shape[0] - 2):
        total += energy[j]
    return total


ADHESION_DATA_FIELDS = (
    'enabled',          # (1,) 1.0: zones and schedule; 0.0: the clean law, memory untouched
    'base_mu',          # (nw,) clean friction coefficient per wheelset (friction_coefficient)
    'clean_fall',       # (2,) fall_A, fall_B of the clean characteristic
    'schedule_times',   # (k,) s, sorted; steps not yet overridden
    'schedule_mu',      # (k,)
    'zones',            # (n_zones, N_ZONE_FIELDS), x in the model's coordinate
    'energy',           # (n_cells + 2,) rail memory, J per cell (+ outside left, right)
    'cleaning_energy',  # (1,) E_c, J/m (0 = off)
    'x_from',           # (nw, 2) scratch: contacts' x at the start of the step
)
_ADHESION_DATA_DOC = 'The arrays of the adhesion hooks of the step loop (RailAdhesion.data).'
if JIT_ENABLED:   # a bundle of arrays (bundle.py: one reference count per call, not 9)
    class AdhesionDataType(BundleType):
        """numba type of :class:`AdhesionData`."""

    class AdhesionData(ArrayBundle):
        """Arrays of the adhesion hooks of the step loop (ADHESION_DATA_FIELDS)."""

    @njit
    def _new_adhesion_data(*arrays):
        return AdhesionData(*uncounted(arrays))

    define_bundle(AdhesionData, AdhesionDataType, ADHESION_DATA_FIELDS, _new_adhesion_data)
else:
    AdhesionData = namedtuple_bundle('AdhesionData', ADHESION_DATA_FIELDS, _ADHESION_DATA_DOC)


@njit
def adhesion_before_step(adh, track_x, time, friction_coefficient, falling_friction):
    """Step-loop hook before a step: write each contact's friction law for this step.

    mu0 per contact at the contacts' x (m, model coordinate) and ``time`` (s of the run) into
    ``friction_coefficient`` (nw, 2), the falling law's A, B into ``falling_friction``
    (nw, 2, 2); remembers the x. When ``adh.enabled[0]`` is 0: the clean law of each
    wheelset (``base_mu``, ``clean_fall``) at both contacts, the memory left alone.
    """
    if not adh.enabled[0] > 0.0:
        for i in range(track_x.shape[0]):
            for side in range(2):
                friction_coefficient[i, side] = adh.base_mu[i]
                falling_friction[i, side, 0] = adh.clean_fall[0]
                falling_friction[i, side, 1] = adh.clean_fall[1]
        return
    available_friction(track_x, time, adh.base_mu, adh.clean_fall[0], adh.clean_fall[1],
                       adh.schedule_times, adh.schedule_mu, adh.zones, adh.energy,
                       adh.cleaning_energy[0], friction_coefficient, falling_friction[:, :, 0],
                       falling_friction[:, :, 1])
    for i in range(track_x.shape[0]):
        for side in range(2):
            adh.x_from[i, side] = track_x[i, side]


@njit
def adhesion_after_step(adh, track_x, power, h):
    """Step-loop hook after a step of h (s): deposit the frictional energy in the rail memory.

    The contacts' frictional power (W) times h, over the rail covered since
    :func:`adhesion_before_step`.
    """
    if not adh.enabled[0] > 0.0:
        return
    deposit_friction_energy(adh.x_from, track_x, power, h, adh.zones, adh.energy)


# ============================================================================ object
class RailAdhesion:
    """The adhesion the rails offer a run: zones, schedule and rail memory as kernel arrays.

    Parameters
    ----------
    params : dict
        Resolved parameters (``params.resolve_params``); checked with
        :func:`check_adhesion_params`.
    n_wheelsets : int, optional
        For :attr:`data` (the step loop's arrays); default: from ``params['model']``.
    origin : float
        Model x (m) of track x = 0, the start of wheelset 0: the kernels work in the model's
        x, the Python methods take and give track x.

    Attributes
    ----------
    zones : ndarray (n_zones, N_ZONE_FIELDS)
    energy : ndarray (n_cells + 2,)
        Rail memory, J per cell; the last two slots are the energy dissipated outside the
        zones (left, right rail).
    schedule_times, schedule_mu : ndarray
        Schedule steps not yet overridden (sorted by time).
    cleaning_energy : float
        E_c, J/m (0 = off).
    params : dict
        The parameters it was built from (with the run-time changes of :meth:`with_changes`).
    """

    def __init__(self, params, n_wheelsets=None, origin=0.0):
        check_adhesion_params(params)
        self.params = p = dict(params)
        self.origin = float(origin)
        start, end, mu, rail, fall_a, fall_b = zone_lists(p)
        self.cleaning_energy = float(p['adhesion.cleaning_energy'])
        self.fall_A = float(p['adhesion.fall_A'])
        self.fall_B = float(p['adhesion.fall_B'])
        cells = zone_cell_counts(start, end, rail, p['adhesion.cell_length'])
        zones = np.zeros((len(start), N_ZONE_FIELDS))
        offset = 0
        for k in range(len(start)):
            sides = {'both': (0, 1), 'left': (0,), 'right': (1,)}[rail[k]]
            n = cells[k] // len(sides)
            zones[k, ZF_START] = start[k] + self.origin
            zones[k, ZF_END] = end[k] + self.origin
            zones[k, ZF_MU] = mu[k]
            zones[k, ZF_RAIL] = RAILS.index(rail[k])
            zones[k, ZF_FALLA] = fall_a[k]
            zones[k, ZF_FALLB] = fall_b[k]
            zones[k, ZF_OFFSET:ZF_OFFSET + 2] = -1.0
            for side in sides:
                zones[k, ZF_OFFSET + side] = offset
                offset += n
            zones[k, ZF_NCELLS] = n
            zones[k, ZF_CELL] = (end[k] - start[k]) / n
        self.zones = zones
        self.energy = np.zeros(offset + 2)
        if n_wheelsets is None:
            n_wheelsets = MODEL_WHEELSETS[p['model']]
        nw = int(n_wheelsets)
        #: the clean friction coefficient of each wheelset: the one home of the run's mu
        self.base_mu = np.array(friction_per_wheelset(p['friction_coefficient'], nw))
        self._x_from = np.zeros((nw, 2))
        order = sorted(range(len(p['adhesion_schedule.times'])),
                       key=lambda k: p['adhesion_schedule.times'][k])
        self._schedule_all = (
            np.array([p['adhesion_schedule.times'][k] for k in order], dtype=float),
            np.array([p['adhesion_schedule.friction_coefficients'][k] for k in order],
                     dtype=float))
        self.reset()

    def with_changes(self, changes):
        """Return a new RailAdhesion with ``changes`` applied to the parameters it was built from.

        ``changes`` is a {name: value} of :data:`RUNTIME_PARAMETERS`, values already checked by
        the schema (``Simulation.set_runtime_parameters``); the rails start uncleaned, the
        schedule keeps its state and the clean mu (:attr:`base_mu`) is shared.

        Raises
        ------
        ConfigError
            A combination :func:`check_adhesion_params` refuses (one line); nothing changes.
        """
        new = RailAdhesion({**self.params, **changes}, self.base_mu.shape[0], self.origin)
        new.base_mu = self.base_mu
        new.schedule_times, new.schedule_mu = self.schedule_times, self.schedule_mu
        new._schedule_all = self._schedule_all
        new._data = None
        return new

    def set_friction(self, mu, time):
        """Set the clean friction coefficient of each wheelset (a value per wheelset, checked).

        A run-time change at ``time`` (s): the schedule steps before it are dropped.
        """
        self.base_mu[:] = mu
        self.override_schedule(time)

    def reset(self):
        """Back to the start of a run: rails uncleaned, the whole schedule ahead."""
        self.energy[:] = 0.0
        self.schedule_times = self._schedule_all[0].copy()
        self.schedule_mu = self._schedule_all[1].copy()
        self._data = None

    @property
    def data(self):
        """:class:`AdhesionData` for the step-loop hooks.

        Its ``base_mu`` is :attr:`base_mu` itself: writing it changes the clean friction
        coefficient of the next step.
        """
        if self._data is None:
            self._data = AdhesionData(
                np.array([1.0 if self.active else 0.0]), self.base_mu,
                np.array([self.fall_A, self.fall_B]), self.schedule_times, self.schedule_mu,
                self.zones, self.energy, np.array([self.cleaning_energy]), self._x_from)
        return self._data

    def override_schedule(self, time):
        """Drop the schedule steps before a run-time change of the clean mu at ``time`` (s).

        The latest change wins; a step at that very time still applies, so re-applying the
        parameters at a reset keeps a step at t = 0.
        """
        keep = self.schedule_times >= time - 1e-12
        self.schedule_times = self.schedule_times[keep].copy()
        self.schedule_mu = self.schedule_mu[keep].copy()
        self._data = None

    @property
    def active(self):
        """True when zones or schedule steps exist.

        Else mu is the per-wheelset base and the hooks are skipped.
        """
        return self.zones.shape[0] > 0 or self._schedule_all[0].shape[0] > 0

    @property
    def data_off(self):
        """:attr:`data` with the hooks switched off.

        For evaluations that are not steps of the run, e.g. settling the normal loads.
        """
        return self.data._replace(enabled=np.zeros(1))

    def friction(self, track_x, time, base_mu):
        """Return ``(mu0, fall_A, fall_B)`` per contact at track x (n_wheelsets, 2).

        Arrays of that shape, through the step's kernel :func:`available_friction`.
        """
        track_x = np.ascontiguousarray(track_x, dtype=float) + self.origin
        nw = track_x.shape[0]
        mu = np.empty((nw, 2))
        fa = np.empty((nw, 2))
        fb = np.empty((nw, 2))
        available_friction(track_x, float(time), np.asarray(base_mu, dtype=float), self.fall_A,
                           self.fall_B, self.schedule_times, self.schedule_mu, self.zones,
                           self.energy, self.cleaning_energy, mu, fa, fb)
        return mu, fa, fb

    def deposit(self, x_from, x_to, power, dt):
        """Through :func:`deposit_friction_energy` (track x, arrays (n_wheelsets, 2); W; s)."""
        deposit_friction_energy(np.ascontiguousarray(x_from, dtype=float) + self.origin,
                                np.ascontiguousarray(x_to, dtype=float) + self.origin,
                                np.ascontiguousarray(power, dtype=float), float(dt),
                                self.zones, self.energy)

    def dissipated_energy(self):
        """All the frictional energy deposited so far, J (zones and outside)."""
        return float(self.energy.sum())

    def stored_energy(self):
        """Return the energy held by the zones' memory, J (both rails)."""
        return float(stored_energy(self.energy))

    def energy_per_metre(self, x, rail):
        """Return the dissipated energy per metre of ``rail`` at track x, J/m.

        ``rail`` is 'left' or 'right'; the value is what the memory holds (the cell containing
        x; 0 outside the zones of that rail).
        """
        side = ('left', 'right').index(rail)
        x = float(x) + self.origin
        k = int(zone_at(self.zones, x, side))
        if k < 0:
            return 0.0
        z = self.zones[k]
        j = min(int(z[ZF_NCELLS]) - 1, math.floor((x - z[ZF_START]) / z[ZF_CELL]))
        return float(self.energy[int(z[ZF_OFFSET + side]) + j] / z[ZF_CELL])
