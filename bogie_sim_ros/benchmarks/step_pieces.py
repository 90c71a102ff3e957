"""Cost of each piece of the offline step, in compiled loops.

Run as ``python -m bogie_sim_ros.benchmarks.step_pieces [--quick] [--case NAME]``.

Every piece is the kernel the step calls (model.py, integrator.py, contact_geometry.py,
plant.py, adhesion.py), called ``n`` times from a compiled loop at the state of a running case,
so no Python dispatch is counted except in the last rows (``Simulation.step`` and the compiled
loop called for one step from Python). Pieces that change the state restore it before each call;
the restore alone is timed (``restore``) and subtracted. Each figure is the minimum over
repeats of CPU time per call (``time.thread_time``): on a shared machine the minimum is what the
code costs, the rest is other processes. A measurement, not a test.
"""
import argparse
import sys
import time

import numpy as np

from ..physics import Simulation
from ..physics import adhesion as adh
from ..physics import integrator as itg
from ..physics import model as mdl
from ..physics import plant as plt
from ..physics._jit import njit
from .common import config_path

__all__ = ['CASES', 'main', 'measure_case']


@njit
def _restore(state, q0, u0, loads0, out0):
    for j in range(q0.shape[0]):
        state.q[j] = q0[j]
        state.u[j] = u0[j]
    for i in range(loads0.shape[0]):
        for k in range(loads0.shape[1]):
            state.tread_normal_loads[i, k] = loads0[i, k]
        for k in range(out0.shape[1]):
            state.out[i, k] = out0[i, k]


@njit
def _loop_restore(n, state, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)


@njit
def _loop_lookup(n, model, q, vals, dz, dphi):
    """Look up the contact table of every wheelset at its position (as the step does)."""
    nw = model.wheelset_parent.shape[0]
    acc = 0.0
    for _ in range(n):
        for i in range(nw):
            b = mdl.NQB * i
            mdl.table_interp(model.table_meta, model.table_data, q[b + mdl.IY], q[b + mdl.IYAW],
                             vals, dz, dphi)
            acc += vals[0]
    return acc


@njit
def _loop_zero(n, work):
    for _ in range(n):
        mdl.zero_work(work)


@njit
def _loop_kinematics(n, model, state, work):
    for _ in range(n):
        mdl.body_kinematics(model, state.q, state.u, work)


@njit
def _loop_inertia(n, model, state, work):
    for _ in range(n):
        mdl.body_inertia(model, state.q, state.u, work)


@njit
def _loop_constraints(n, model, state, work):
    nw = model.wheelset_parent.shape[0]
    for _ in range(n):
        for i in range(nw):
            mdl.wheelset_constraints(i, model, state.q, state.u, work, 2 * i)


@njit
def _loop_contacts(n, model, commands, state, work):
    nw = model.wheelset_parent.shape[0]
    for _ in range(n):
        for i in range(nw):
            mdl.brake_generalised_force(i, model, work)
        mdl.wheelset_contacts(model, state.q, state.u, state.tread_normal_loads,
                              commands.friction_coefficient, commands.falling_friction, work,
                              state.out)


@njit
def _loop_springs(n, model, state, work):
    for _ in range(n):
        mdl.spring_forces(model, state.q, state.u, work)


@njit
def _loop_assemble(n, model, commands, state, work):
    for _ in range(n):
        mdl.assemble(model, commands, state, work)


@njit
def _loop_velocity_update(n, h, model, commands, state, work, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)
        itg._velocity_update(h, model, commands, state, work, work.D, work.Q, True)


@njit
def _loop_creep_limited(n, h, model, commands, state, work, scratch, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)
        itg._creep_limited_update(h, model, commands, state, work, scratch, True)


@njit
def _loop_project(n, model, state, work, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)
        mdl.project_dependent(state.q, state.u, model, work)


@njit
def _loop_copy_state(n, state):
    acc = 0.0
    for _ in range(n):
        s = mdl.copy_state(state)
        acc += s.q[0]
    return acc


@njit
def _loop_semi_implicit(n, h, model, commands, state, work, scratch, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)
        itg.semi_implicit_step(h, model, commands, state, work, scratch)


@njit
def _loop_extrapolated(n, h, model, commands, state, work, scratch, q0, u0, loads0, out0):
    for _ in range(n):
        _restore(state, q0, u0, loads0, out0)
        itg.extrapolated_step(h, model, commands, state, work, scratch)


@njit
def _loop_hooks(n, h, plant, adhesion, commands, state):
    """Call the four add-on hooks of the step loop run_steps (no step between them)."""
    for k in range(n):
        plt.plant_before_step(h, plant, state.u, state.q, commands.brake_torque)
        adh.adhesion_before_step(adhesion, state.out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2],
                                 k * h, commands.friction_coefficient,
                                 commands.falling_friction)
        adh.adhesion_after_step(adhesion, state.out[:, mdl.O_TRACK_X:mdl.O_TRACK_X + 2],
                                state.out[:, mdl.O_POWER:mdl.O_POWER + 2], h)
        plt.plant_after_step(h, plant, state.q)


def _best(fn, n, repeats):
    """Minimum CPU time per call (us) of ``fn(n)`` over ``repeats``."""
    fn(2)       # compile (or load from the numba cache) and warm the caches
    best = np.inf
    for _ in range(repeats):
        c0 = time.thread_time()
        fn(n)
        best = min(best, time.thread_time() - c0)
    return best / n * 1e6


#: (name, config, setup): setup(sim) brings the simulation to the state that is measured.
def _fig09_skid(sim):
    sim.advance(3.5)      # 25 kN m from 2.5 s: the wheelset slides, the secant iteration runs


def _four_axle_braking(sim):
    for i in range(sim.num_wheelsets):
        sim.set_brake_torque(i, 5000.0)
    sim.advance(1.0)


CASES = {
    'single': ('paper_fig07.yaml', lambda sim: sim.advance(1.0)),
    'braking_skid': ('paper_fig09.yaml', _fig09_skid),
    'two': ('paper_fig14.yaml', lambda sim: sim.advance(1.0)),
    'four_axle': ('four_axle_vehicle.yaml', _four_axle_braking),
}


def measure_case(name, n=20000, repeats=5):
    """Per-piece CPU us of one case of :data:`CASES` (dict name -> us)."""
    config, setup = CASES[name]
    sim = Simulation.from_params_file(config_path(config))
    setup(sim)
    integ = sim._integrator
    md, cmd, st, work, scratch = (sim.model.data, sim.commands, sim.state, integ.work,
                                  integ.scratch)
    h = sim.dt
    integ.run(st, cmd, 1, sim._local_time, sim.adhesion.data)
    mdl.assemble(md, cmd, st, work)
    snap = (st.q.copy(), st.u.copy(), st.tread_normal_loads.copy(), st.out.copy())
    vals = np.empty(work.vals.shape[1])
    dz, dphi = np.empty(5), np.empty(5)
    res = {}
    res['restore'] = _best(lambda k: _loop_restore(k, st, *snap), n, repeats)
    res['table_lookup (all wheelsets)'] = _best(
        lambda k: _loop_lookup(k, md, st.q, vals, dz, dphi), n, repeats)
    res['zero_work'] = _best(lambda k: _loop_zero(k, work), n, repeats)
    res['body_kinematics'] = _best(lambda k: _loop_kinematics(k, md, st, work), n, repeats)
    res['body_inertia'] = _best(lambda k: _loop_inertia(k, md, st, work), n, repeats)
    res['wheelset_constraints (incl. look-up)'] = _best(
        lambda k: _loop_constraints(k, md, st, work), n, repeats)
    res['wheelset_contacts + brake Bq'] = _best(
        lambda k: _loop_contacts(k, md, cmd, st, work), n, repeats)
    res['spring_dampers'] = _best(lambda k: _loop_springs(k, md, st, work), n, repeats)
    res['assemble'] = _best(lambda k: _loop_assemble(k, md, cmd, st, work), n, repeats)
    _restore(st, *snap)
    mdl.assemble(md, cmd, st, work)
    sub = res['restore']
    res['velocity_update (solve + project)'] = _best(
        lambda k: _loop_velocity_update(k, h, md, cmd, st, work, *snap), n, repeats) - sub
    res['project_dependent'] = _best(
        lambda k: _loop_project(k, md, st, work, *snap), n, repeats) - sub
    res['copy_state'] = _best(lambda k: _loop_copy_state(k, st), n, repeats)
    res['creep_limited_update'] = _best(
        lambda k: _loop_creep_limited(k, h, md, cmd, st, work, scratch, *snap), n, repeats) - sub
    res['semi_implicit_step'] = _best(
        lambda k: _loop_semi_implicit(k, h, md, cmd, st, work, scratch, *snap), n, repeats) - sub
    res['extrapolated_step'] = _best(
        lambda k: _loop_extrapolated(k, h, md, cmd, st, work, scratch, *snap), n, repeats) - sub
    _restore(st, *snap)
    res['hooks (4 add-on calls)'] = _best(
        lambda k: _loop_hooks(k, h, integ.plant, sim.adhesion.data, cmd, st), n, repeats)
    _restore(st, *snap)
    sim2 = Simulation.from_params_file(config_path(config))
    setup(sim2)
    m = max(200, n // 10)
    res['run_steps(1) from Python'] = _best(
        lambda k: [sim2._integrator.run(sim2.state, sim2.commands, 1, sim2._local_time,
                                        sim2.adhesion.data) for _ in range(k)], m, repeats)
    res['Simulation.step()'] = _best(lambda k: [sim2.step() for _ in range(k)], m, repeats)
    res['Simulation.advance (per step)'] = _best(lambda k: sim2.advance(k * sim2.dt), n,
                                                 repeats)
    return res


def main(argv=None):
    """Print the per-piece figures of every case (or those named); returns the exit status."""
    ap = argparse.ArgumentParser(prog='python -m bogie_sim_ros.benchmarks.step_pieces',
                                 description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='fewer calls per piece')
    ap.add_argument('--case', action='append', choices=sorted(CASES),
                    help='case(s) to measure (default: all)')
    args = ap.parse_args(argv)
    n = 3000 if args.quick else 20000
    with open('/proc/loadavg') as f:
        print(f'load_average_1min: {f.read().split()[0]}')
    for name in args.case or list(CASES):
        res = measure_case(name, n=n)
        print(f'[{name}]')
        for piece, us in res.items():
            print(f'  {piece:40s} {us:8.2f} us')
        sys.stdout.flush()
    return 0


if __name__ == '__main__':
    sys.exit(main())
