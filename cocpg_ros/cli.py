"""
The ``cocpg`` command line: simulate, bag-from-csv, record, evaluate, fit, reproduce.

Errors in the arguments print one line on stderr and exit with status 2.
"""

import argparse
import csv
import math
import os
import re
import sys
from typing import List, Optional, Sequence

from cocpg_core.errors import CocpgError
from cocpg_core.params import CocpgParams, PARAM_SPECS, SPECS
from cocpg_ros.params_file import load_map_config, load_model_parameters, ParamsFileError

JOINTS = ('right_hip', 'left_hip', 'right_knee', 'left_knee')
CSV_HEADER = ('time',) + JOINTS + ('x1', 'x2', 'x3', 'x4')
CSV_CHUNK = 10000  # rows of the simulate CSV formatted per write
# Options whose value may begin with '-' (a negative number): argparse would otherwise
# take "-14,152,10,90" for an option.  "--opt -14,..." is rewritten to "--opt=-14,...".
_VALUE_OPTIONS = ('--initial-state', '--perturb', '--set', '--duration', '--rate',
                  '--knee-weight')
_NUMBERISH = re.compile(r'^-[0-9.]')


class UsageError(CocpgError):
    """A bad command-line argument; reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f'{self.prog}: {message}')


def _join_negative_values(argv: Sequence[str]) -> List[str]:
    out, i = [], 0
    argv = list(argv)
    while i < len(argv):
        a = argv[i]
        if a in _VALUE_OPTIONS and i + 1 < len(argv) and _NUMBERISH.match(argv[i + 1]):
            out.append(f'{a}={argv[i + 1]}')
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def _split_ros_args(argv: Sequence[str]):
    """
    Return ``(argv without ROS arguments, the ROS arguments)``.

    ROS arguments run from ``--ros-args`` to a ``--`` or the end, as rcl reads them
    (launch_ros's Node appends them: node name, namespace, remappings, parameters).
    """
    out, ros, inside = [], [], False
    for a in argv:
        if a == '--ros-args':
            inside = True
            ros.append(a)
        elif inside and a == '--':
            inside = False
            ros.append(a)
        elif inside:
            ros.append(a)
        else:
            out.append(a)
    return out, ros


def _floats(text: str, n: int, what: str) -> List[float]:
    parts = text.split(',')
    if len(parts) != n:
        raise UsageError(f'{what} needs {n} comma-separated numbers, got {text!r}')
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise UsageError(f'{what} needs {n} comma-separated numbers, got {text!r}') from None


MAP_SETS = {'harmonic.cadence': 'cadence', 'harmonic.follow_cadence': 'follow_cadence'}


def _parse_set(items: Sequence[str]) -> dict:
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        if not sep:
            raise UsageError(f'--set takes NAME=VALUE, got {item!r}')
        if name in MAP_SETS:
            continue  # read by build_map
        if name not in SPECS:
            raise UsageError(f'--set: unknown parameter {name!r}; known: {", ".join(SPECS)}')
        try:
            out[name] = float(value)
        except ValueError:
            raise UsageError(f'--set {name}: {value!r} is not a number') from None
    return out


def build_params(params_file: Optional[str], sets: Sequence[str]) -> CocpgParams:
    """Return the parameters from defaults, then the params file, then ``--set`` items."""
    values = {}
    if params_file:
        try:
            values.update(load_model_parameters(params_file))
        except ParamsFileError as e:
            raise UsageError(str(e)) from None
    values.update(_parse_set(sets))
    try:
        return CocpgParams(**values)
    except ValueError as e:
        raise UsageError(str(e)) from None


def build_map(params_file: Optional[str], sets: Sequence[str], kind: Optional[str]):
    """
    Return the output map from defaults, the params file, ``--set`` and ``--output-map``.

    Its departure is the model parameters of the params file (else the defaults), as the
    node's at start: ``--set`` of d11, d22, p1, p3, a trim or b then acts on the harmonic
    map's curves as it would live.
    """
    from cocpg_core.map_params import MapConfig
    departure = build_params(params_file, [])
    try:
        cfg = load_map_config(params_file) if params_file else MapConfig()
    except ParamsFileError as e:
        raise UsageError(str(e)) from None
    changes = {}
    for item in sets:
        name, _, value = item.partition('=')
        if name in MAP_SETS:
            try:
                changes[MAP_SETS[name]] = float(value)
            except ValueError:
                raise UsageError(f'--set {name}: {value!r} is not a number') from None
    if kind is not None:
        changes['kind'] = kind
    try:
        return MapConfig(**{'kind': cfg.kind, 'coefficients': cfg.coefficients,
                            'cadence': cfg.cadence, 'follow_cadence': cfg.follow_cadence,
                            **changes}).with_departure(departure)
    except ValueError as e:
        raise UsageError(str(e)) from None


def _parser() -> argparse.ArgumentParser:
    ranges = '; '.join(f'{s.name} [{s.low:g}, {s.high:g}] {s.unit}' for s in PARAM_SPECS)
    top = _Parser(prog='cocpg', description='Cardioid-oscillator CPG gait references '
                  '(Fu et al. 2024).')
    sub = top.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    sim = sub.add_parser(
        'simulate', help='simulate the generator offline and write a CSV (and a plot)',
        description="Simulate the COCPG with the node's fixed-step RK4 and write the joint "
        'angles (deg) and model states to a CSV.', epilog=f'Parameters: {ranges}.')
    sim.add_argument('--duration', type=float, default=10.0, metavar='S',
                     help='seconds to simulate (default 10)')
    sim.add_argument('--rate', type=float, default=1000.0, metavar='HZ',
                     help='steps and samples per second (default 1000)')
    sim.add_argument('--params-file', metavar='FILE',
                     help='ROS params file of the node (cocpg: ros__parameters: ...)')
    sim.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                     help='set a parameter by its node name (a model parameter, '
                     'harmonic.cadence or harmonic.follow_cadence); repeatable; wins over '
                     'the file')
    sim.add_argument('--output-map', choices=('harmonic', 'paper'),
                     help="output map of the angles (default: the params file's, else "
                     'harmonic); paper: Eqs. 21-27 with d11, d22, p1, p3, theta')
    sim.add_argument('--initial-state', metavar='X1,X2,X3,X4',
                     help='initial state in model coordinates (docs/MODEL.md); default: on '
                     'the locked cycle at phase 0')
    sim.add_argument('--perturb', action='append', default=[], metavar='T:D1,D2,D3,D4',
                     help='add the pulse D (model coordinates) to the state at time T s; '
                     'repeatable')
    sim.add_argument('-o', '--output', required=True, metavar='OUT.csv', help='CSV to write')
    sim.add_argument('--plot', metavar='OUT.png', help='also write a plot of the gait')
    bag = sub.add_parser(
        'bag-from-csv', help='turn a gait recording (GaitPrint CSV, OpenSim .mot) into a '
        'rosbag2 MCAP bag', description='Convert a recording of hip and knee angles into a '
        'rosbag2 bag (version 9, MCAP): sensor_msgs/JointState on /daq/joint_states in rad, '
        'flexion positive, and heel contacts (std_msgs/UInt8MultiArray [right, left]) on '
        '/daq/heel_contact.')
    bag.add_argument('input', metavar='INPUT', help='GaitPrint-layout .csv or OpenSim .mot')
    bag.add_argument('-o', '--output', required=True, metavar='OUT',
                     help='bag folder to create (must not exist)')
    bag.add_argument('--format', choices=('gaitprint', 'opensim'),
                     help='input layout (default: from the extension)')
    bag.add_argument('--grf', metavar='GRF.mot', help='OpenSim ground reaction forces, for '
                     'heel contacts (vertical force > 20 N)')
    bag.add_argument('--joint-names', metavar='RH,LH,RK,LK',
                     help='joint names in the JointState (default: right_hip, left_hip, '
                     'right_knee, left_knee)')
    rec = sub.add_parser(
        'record', help='record topics into a rosbag2 MCAP bag until Ctrl-C or SIGTERM',
        description='Record topics into a rosbag2 bag (version 9, MCAP), with the receive '
        'time as log time and every message as it arrived (its own stamp kept). Ctrl-C or '
        'SIGTERM finishes the bag so that everything received is readable.')
    rec.add_argument('-o', '--output', required=True, metavar='OUT',
                     help='bag folder to create (an existing one is refused)')
    rec.add_argument('topics', nargs='*', metavar='TOPIC',
                     help='topics (default: /cocpg/reference /cocpg/phase /daq/joint_states)')
    rec.add_argument('--duration', type=float, default=0.0, metavar='S',
                     help='stop by itself after S seconds (default: run until stopped)')
    rec.add_argument('--flush-interval', type=float, default=1.0, metavar='S',
                     help='hand what was received to the OS at least every S seconds, '
                     '0.05 to 60 (default 1): a killed recorder loses at most the last S '
                     'seconds (see bag-recover)')
    rec.add_argument('--linger', type=float, default=0.0, metavar='S',
                     help='on Ctrl-C or SIGTERM, record on for up to S seconds while the '
                     'topics still have publishers, 0 to 60 (default 0: stop at once); the '
                     'launch files use it so that the bag ends with the last samples. '
                     'ROS arguments (--ros-args -r __ns:=/lab1 ...) may follow; relative '
                     'topic names are resolved in that namespace')
    rcv = sub.add_parser(
        'bag-recover', help='recover what an unfinished bag (a killed recorder) holds',
        description='Read the messages a killed `cocpg record` had flushed (its bag has no '
        'summary and no metadata.yaml) into a new, complete bag.')
    rcv.add_argument('input', metavar='BAG', help='the unfinished bag folder or .mcap file')
    rcv.add_argument('-o', '--output', required=True, metavar='OUT',
                     help='bag folder to create (an existing one is refused)')
    evl = sub.add_parser(
        'evaluate', help='compare the generator (and the Rayleigh baseline) with measured gait '
        'in a bag', description='Per joint: RMS and maximum error (deg) after alignment per '
        'stride and by one lag for the whole run, hip forward share, left/right phase '
        'difference, stride frequency and strides used, for the reference and the Rayleigh '
        'baseline (ROCPG) fitted to the measured gait by the same procedure as the COCPG. '
        'If the bag has no reference topic, the COCPG is fitted to the measured gait (or '
        'taken from --params-file).')
    evl.add_argument('bag', metavar='BAG', help='rosbag2 folder (e.g. made by cocpg record)')
    evl.add_argument('--reference', default='/cocpg/reference', metavar='TOPIC',
                     help='JointState topic of the reference (default /cocpg/reference)')
    evl.add_argument('--measured', default='/daq/joint_states', metavar='TOPIC',
                     help='JointState topic of the measured gait (default /daq/joint_states)')
    evl.add_argument('--params-file', metavar='FILE', help='evaluate the COCPG of this params '
                     'file instead of the recorded reference')
    evl.add_argument('--no-baseline', action='store_true', help='skip the Rayleigh baseline')
    evl.add_argument('--skip', type=float, default=0.0, metavar='S',
                     help="leave the recorded reference's first S seconds out of its errors "
                     '(e.g. its blend-in from standing, transition_time); the lock figures '
                     'keep them (default 0)')
    evl.add_argument('--json', metavar='OUT.json', help='also write the numbers as JSON')
    evl.add_argument('--plot', metavar='OUT.png', help='also write the figure (phase plane, '
                     "trajectories, error: the paper's Figures 11-13)")
    fit = sub.add_parser(
        'fit', help="fit the generator's parameters to a recording and write a params file",
        description='Identify omega, d11, d22, p1, p3, theta, the shape (a, b, c) and the '
        'coupling (sigma, k) and, where the data asks for them, per-leg gains and offsets '
        'from a recording of both hips and knees; write a ROS params file for cocpg_node '
        'and cocpg simulate, and print the fit quality.')
    fit.add_argument('bag', metavar='BAG', help='rosbag2 folder with JointState')
    fit.add_argument('-o', '--output', required=True, metavar='params.yaml',
                     help='params file to write (an existing one is refused without --force)')
    fit.add_argument('--measured', default='/daq/joint_states', metavar='TOPIC',
                     help='JointState topic to fit (default /daq/joint_states)')
    fit.add_argument('--knee-weight', type=float, default=0.0, metavar='W',
                     help='weight of the knees against the hips in choosing the shape '
                     '(default 0: the hips choose it, the knee map is fitted after)')
    fit.add_argument('--force', action='store_true', help='overwrite an existing output')
    rep = sub.add_parser(
        'reproduce', help="re-run the paper's experiments: figures and a markdown table",
        description='Sections 3.1 (time ratio against b, pulse of 45, initial conditions, '
        'convergence against gamma), 3.2 (omega, D, P sweeps) and 4 (COCPG against the '
        'Rayleigh CPG on the shipped recordings): PNG figures, results.md and results.json.')
    rep.add_argument('outdir', metavar='OUTDIR', help='folder to write (created if needed)')
    rep.add_argument('--bags', nargs='*', metavar='BAG', help='recordings for Section 4 '
                     '(default: the shipped bags)')
    rep.add_argument('--into', metavar='DOC.md', help='also write results.md into DOC.md '
                     'between its "<!-- reproduce:begin" and "<!-- reproduce:end -->" markers '
                     '(docs/RESULTS.md)')
    return top


def _evaluate(args) -> int:
    from cocpg_ros import evaluation
    from cocpg_ros.gait_io import GaitDataError
    from cocpg_ros.params_file import ParamsFileError
    for out in (args.json, args.plot):
        if out and not os.path.isdir(os.path.dirname(os.path.abspath(out))):
            raise UsageError(f'{out}: its folder does not exist')
    try:
        result = evaluation.run_evaluate(args.bag, args.reference, args.measured,
                                         args.params_file, not args.no_baseline,
                                         skip_s=args.skip)
    except (GaitDataError, ParamsFileError, ValueError) as e:
        raise UsageError(str(e)) from None
    print(evaluation.format_table(result))
    if args.json:
        evaluation.write_json(result, args.json)
        print(f'wrote {args.json}')
    if args.plot:
        evaluation.plot_evaluation(result, args.plot)
        print(f'wrote {args.plot}')
    return 0


def _fit(args) -> int:
    from cocpg_core.cycle import locked_cycle
    from cocpg_core.fit import fit_cocpg, fit_harmonic
    from cocpg_core.limits import DEFAULT_LIMITS
    from cocpg_core.map_params import COEFFICIENT_NAMES, largest_follow
    from cocpg_ros import evaluation
    from cocpg_ros.gait_io import GaitDataError
    if os.path.exists(args.output) and not args.force:
        raise UsageError(f'{args.output} exists already; choose another name or add --force')
    if not os.path.isdir(os.path.dirname(os.path.abspath(args.output))):
        raise UsageError(f'{args.output}: its folder does not exist')
    if not (args.knee_weight >= 0.0 and args.knee_weight < float('inf')):
        raise UsageError(f'--knee-weight must be a finite number >= 0, got {args.knee_weight}')
    try:
        t, meas = evaluation.read_measured(args.bag, args.measured)
        model = fit_cocpg(t, meas, knee_weight=args.knee_weight,
                          progress=lambda m: print(m, file=sys.stderr, flush=True))
        quality = evaluation.fit_quality(model, t, meas)
        harmonic = fit_harmonic(t, meas, left_lag=locked_cycle(model.params).left_lag)
        h_quality = evaluation.fit_quality(harmonic, t, meas)
    except (GaitDataError, ValueError) as e:
        raise UsageError(str(e)) from None
    legs = {(False, False): 'legs share the map',
            (True, False): 'per-leg hip gain and offset', (False, True): 'per-leg knee gain '
            'and offset', (True, True): 'per-leg hip and knee gains and offsets'}
    comment = (f'from {os.path.normpath(args.bag)} {args.measured}: {len(t)} samples, '
               f'{model.strides} strides; paper map: {legs[model.map.asymmetric]}\n'
               'paper map per-stride RMS (deg) ' + ', '.join(
                   f'{j} {v:.2f}' for j, v in quality['per_stride']['rms'].items()) + '\n'
               f'harmonic map ({harmonic.harmonics} harmonics per joint, per leg) per-stride '
               'RMS (deg) ' + ', '.join(
                   f'{j} {v:.2f}' for j, v in h_quality['per_stride']['rms'].items()))
    # The phase the fitted gait has at the wearer's hip maximum, for the sync with the wearer:
    # 0 for the harmonic map (its right hip maximum is phase 0 by construction); the paper's
    # map puts its own maximum -phase_shift away.
    paper_offset = min(max(-model.phase_shift, -0.5), 0.5)
    extra = {'output_map': ('harmonic', 'the fitted harmonic map (paper: Eqs. 21-27 above)')}
    for name, coef in zip(COEFFICIENT_NAMES, harmonic.coefficients):
        extra[name] = (list(coef), "deg: [c0, a1, b1, ...] over its own leg's phase")
    extra['harmonic.cadence'] = (harmonic.omega, 'Hz: the stride frequency of the fit')
    # The node refuses a curve that leaves its position limits at any omega: with the
    # default limits, follow cadence only as far as the curves stay inside them.
    lo = [math.degrees(v) for v in DEFAULT_LIMITS.lower]
    hi = [math.degrees(v) for v in DEFAULT_LIMITS.upper]
    follow = largest_follow(harmonic.map_config(), lo, hi)
    map_notes = []
    if follow is None:
        follow = 0.0
        map_notes.append('the fitted curves leave the default position_limits (they go beyond '
                         "the wearer's recorded range there?): the node refuses them unless "
                         'position_limits are widened')
    elif follow < 1.0:
        map_notes.append(f'harmonic.follow_cadence set to {follow:g}: with 1 the curves would '
                         'leave the default position_limits at some cadence')
    extra['harmonic.follow_cadence'] = (follow, "share of the population's change with speed")
    extra['sync.phase_offset'] = (0.0, "strides: the fit's phase at the wearer's hip maximum "
                                  f'(with output_map: paper use {paper_offset:.4f})')
    evaluation.write_params_file(model.params, args.output, comment, extra=extra)
    p = model.params
    print(f'fitted in {model.seconds:.1f} s ({model.evaluations} candidate shapes): omega '
          f'{p.omega:.4f} Hz, a {p.a:.3f}, b {p.b:.3f}, c {p.c:.3f}, sigma {p.sigma:.3f}, '
          f'k {p.k:.3f}, d11 {p.d11:.4f}, d22 {p.d22:.4f}, p1 {p.p1:.2f} deg, p3 {p.p3:.2f} '
          f'deg, theta {p.theta:.3f}; {legs[model.map.asymmetric]}')
    adj = model.adjustments
    for note in adj.clipped:
        print(f"warning: kept inside the node's ranges: {note}", file=sys.stderr)
    if adj.at_bounds:
        print('note: at the edge of their search range (the data may want more): '
              + '; '.join(adj.at_bounds))
    print(f'{"fit quality (deg)":22s}' + ''.join(f'{j:>12s}' for j in JOINTS))
    for align in ('per_stride', 'single_lag'):
        for stat in ('rms', 'max_abs'):
            vals = quality[align][stat]
            tag = f'{align.replace("_", " ")} {"RMS" if stat == "rms" else "max"}'
            print(f'{tag:22s}' + ''.join(f'{vals[j]:12.2f}' for j in JOINTS))
    print(f'harmonic map: {harmonic.harmonics} harmonics per joint, fitted per leg on '
          f'{harmonic.strides} strides; per-stride error (deg, median over strides)')
    print(f'{"":22s}' + ''.join(f'{j:>12s}' for j in JOINTS))
    for tag, errs in (('in-sample RMS', harmonic.in_sample),
                      ('held-out RMS', harmonic.held_out),
                      ('held-out max', harmonic.held_out),
                      ('2nd half RMS', harmonic.held_out_halves)):
        stat = 'max_abs' if 'max' in tag else 'rms'
        print(f'{tag:22s}' + ''.join(f'{errs[j][stat]:12.2f}' for j in JOINTS))
    print('(in-sample: fitted on the even strides, checked on them; held-out: checked on the '
          'odd strides; 2nd half: fitted on the first half, checked on the second)')
    for w in harmonic.warnings + map_notes:
        print(f'warning: {w}', file=sys.stderr)
    fs_m, fs_r = quality['measured']['forward_share'], quality['reference']['forward_share']
    print(f'forward share (right hip): measured {100 * fs_m["right_hip"]:.1f} %, fitted '
          f'{100 * fs_r["right_hip"]:.1f} %; stride frequency measured '
          f'{quality["measured"]["stride_frequency_hz"]:.4f} Hz, fitted '
          f'{quality["reference"]["stride_frequency_hz"]:.4f} Hz')
    print(f'wrote {args.output}')
    return 0


def _reproduce(args) -> int:
    from cocpg_ros.reproduce import reproduce
    if args.into and not os.path.isfile(args.into):
        raise UsageError(f'--into {args.into}: no such file')
    try:
        return reproduce(args.outdir, args.bags, args.into)
    except OSError as e:
        raise UsageError(f'{args.outdir}: {e.strerror}') from None
    except ValueError as e:
        raise UsageError(str(e)) from None


def _simulate(args) -> int:
    import numpy as np
    from cocpg_core.generator import check_state
    from cocpg_core.simulate import simulate
    if args.params_file:
        # The file as the node would take it: the same checks, the same messages.
        from cocpg_core.cycle import locked_cycle
        from cocpg_ros.node_config import ConfigError, validate_params_file
        try:
            validate_params_file(args.params_file, calibrate=locked_cycle)
        except (ConfigError, ParamsFileError) as e:
            raise UsageError(str(e)) from None
    params = build_params(args.params_file, args.set)
    out_map = build_map(args.params_file, args.set, args.output_map)
    state = None
    if args.initial_state is not None:
        try:
            state = check_state(_floats(args.initial_state, 4, '--initial-state'),
                                '--initial-state')
        except ValueError as e:
            raise UsageError(str(e)) from None
    pulses = []
    for item in args.perturb:
        when, sep, rest = item.partition(':')
        if not sep:
            raise UsageError(f'--perturb takes T:D1,D2,D3,D4, got {item!r}')
        try:
            tp = float(when)
        except ValueError:
            raise UsageError(f'--perturb: time {when!r} is not a number') from None
        if not (0.0 <= tp <= args.duration):
            raise UsageError(f'--perturb: time {tp:g} s is outside the run [0, '
                             f'{args.duration:g}] s')
        try:
            pulses.append((tp, check_state(_floats(rest, 4, '--perturb'), '--perturb')))
        except ValueError as e:
            raise UsageError(str(e)) from None
    if not (1.0 <= args.rate <= 100000.0):
        raise UsageError(f'--rate must be in [1, 100000] Hz, got {args.rate:g}')
    if not (0.0 < args.duration <= 86400.0):
        raise UsageError(f'--duration must be in (0, 86400] s, got {args.duration:g}')
    sim = simulate(params, args.duration, args.rate, initial_state=state,
                   perturbations=pulses, progress=True, output_map=out_map)
    try:
        with open(args.output, 'w', newline='', encoding='utf-8') as f:
            csv.writer(f).writerow(CSV_HEADER)
            # The rows as csv.writer wrote them (comma, CRLF, numbers never quoted), formatted
            # in one operation per row from Python floats: a third of csv.writer's cost.
            fmt = ','.join(['%.6f'] * 5 + ['%.9g'] * 4) + '\r\n'
            rows = np.column_stack([sim.t, sim.angles, sim.states]).tolist()
            for start in range(0, len(rows), CSV_CHUNK):
                f.write(''.join([fmt % tuple(r) for r in rows[start:start + CSV_CHUNK]]))
    except OSError as e:
        raise UsageError(f'cannot write {args.output}: {e.strerror}') from None
    print(summary(sim))
    if args.plot:
        from cocpg_ros.plots import plot_simulation
        plot_simulation(sim, args.plot)
        print(f'wrote {args.output} and {args.plot}')
    else:
        print(f'wrote {args.output}')
    return 0


def _bag_from_csv(args) -> int:
    from cocpg_ros import gait_io
    names = gait_io.JOINTS
    if args.joint_names:
        names = tuple(args.joint_names.split(','))
    try:
        rec = gait_io.read_recording(args.input, args.format, args.grf)
        gait_io.write_bag(rec, args.output, names,
                          progress=lambda m: print(m, file=sys.stderr, flush=True))
    except gait_io.GaitDataError as e:
        raise UsageError(str(e)) from None
    rate = (len(rec.t) - 1) / rec.t[-1]
    contacts = 'with heel contacts' if rec.contacts is not None else 'no heel contacts'
    print(f'wrote {args.output}: {len(rec.t)} samples over {rec.t[-1]:.3f} s ({rate:.1f} Hz), '
          f'{contacts}, from {rec.source}')
    return 0


def _record(args) -> int:
    from cocpg_ros.recorder import FLUSH_RANGE_S, record
    if os.path.exists(args.output):
        raise UsageError(f'{args.output} exists already; choose a new output folder')
    if args.duration < 0.0:
        raise UsageError(f'--duration must be >= 0 s, got {args.duration:g}')
    lo, hi = FLUSH_RANGE_S
    if not lo <= args.flush_interval <= hi:
        raise UsageError(f'--flush-interval must be {lo:g} to {hi:g} s, got '
                         f'{args.flush_interval:g}')
    from cocpg_ros.recorder import LINGER_MAX_S
    if not 0.0 <= args.linger <= LINGER_MAX_S:
        raise UsageError(f'--linger must be 0 to {LINGER_MAX_S:g} s, got {args.linger:g}')
    return record(args.output, args.topics, args.duration, args.flush_interval, args.linger,
                  args.ros_args)


def _bag_recover(args) -> int:
    from cocpg_ros.recorder import recover, RecoverError
    try:
        r = recover(args.input, args.output)
    except RecoverError as e:
        raise UsageError(str(e)) from None
    counts = ', '.join(f'{t}: {n}' for t, n in r['messages'].items())
    print(f'wrote {args.output}: {sum(r["messages"].values())} messages ({counts}); read '
          f'{r["bytes_read"]} of {r["bytes_total"]} bytes, stopped at: {r["stopped"]}')
    return 0


def summary(sim) -> str:
    """Return a few lines describing a simulation: ranges, frequency, time ratio, lag."""
    from cocpg_core import analysis
    out_map = getattr(sim, 'output_map', None)
    kind = out_map.kind if out_map is not None else 'paper'
    lines = [f'{len(sim.t)} samples over {sim.t[-1]:g} s; guard events {sim.guard_events}, '
             f'faults {sim.faults}; output map {kind}']
    for j, name in enumerate(JOINTS):
        lines.append(f'  {name:10s} {sim.angles[:, j].min():7.2f} .. '
                     f'{sim.angles[:, j].max():7.2f} deg')
    # Skip the first two strides so that a start off the cycle does not count.
    skip = sim.t >= min(2.0 / sim.params.omega, 0.5 * sim.t[-1])
    try:
        t, hr, hl = sim.t[skip], sim.angles[skip, 0], sim.angles[skip, 1]
        tr = analysis.time_ratio(t, hr)
        lines.append(f'  stride frequency {analysis.stride_frequency(t, hr):.4f} Hz '
                     f'(omega {sim.params.omega:g}); hip extension share '
                     f'{100 * tr.extension:.1f} %; left/right phase difference '
                     f'{analysis.phase_difference(t, hr, hl):.3f}')
    except ValueError as e:
        lines.append(f'  (too few strides for gait figures: {e})')
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the ``cocpg`` command line; return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    argv, ros_args = _split_ros_args(argv)
    parser = _parser()
    try:
        args = parser.parse_args(_join_negative_values(argv))
        args.ros_args = ros_args
        if ros_args and args.command != 'record':
            raise UsageError(f'cocpg {args.command}: takes no ROS arguments (--ros-args); '
                             'only cocpg record runs a node')
        if args.command is None:
            parser.print_help()
            return 2
        commands = {'simulate': _simulate, 'bag-from-csv': _bag_from_csv, 'record': _record,
                    'evaluate': _evaluate, 'fit': _fit, 'reproduce': _reproduce,
                    'bag-recover': _bag_recover}
        return commands[args.command](args)
    except UsageError as e:
        print(f'error: {e}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
