"""
``cocpg evaluate`` and ``cocpg fit``: the generator against a wearer's recorded gait.

evaluate: the reference (recorded on ``--reference``, or, if the bag has none, the COCPG
with the paper's output map fitted to the measured gait or loaded from ``--params-file``),
the COCPG with the harmonic output map (fitted per leg, or the params file's) and the
Rayleigh baseline (fitted by the same procedure as the COCPG) against the measured stream,
with the metrics of :mod:`cocpg_core.evaluate`.  fit: :func:`cocpg_core.fit.fit_cocpg` and a
ROS params file.
"""

import json
import math
import os
import sys
from typing import Dict, Optional

from cocpg_core import evaluate as ev
from cocpg_core.compare import JOINTS, stride_starts
from cocpg_core.cycle import locked_cycle
from cocpg_core.fit import (fit_cocpg, fit_harmonic, fit_rayleigh, FitResult, from_params,
                            harmonic_model)
from cocpg_core.locking import locking
from cocpg_core.params import CocpgParams
from cocpg_ros import gait_io
# Params files are written where they are read (cocpg_ros/params_file.py); kept here for
# code that imports them from this module.
from cocpg_ros.params_file import write_params_file, yaml_float, yaml_value  # noqa: F401
import numpy as np

REFERENCE_TOPIC = '/cocpg/reference'
MEASURED_TOPIC = gait_io.JOINT_TOPIC


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def read_measured(bag: str, topic: str):
    """Return the measured (t absolute s, angles deg) of ``bag``; GaitDataError if bad."""
    rec = gait_io.read_bag(bag, topic=topic, relative=False)
    return rec.t, rec.angles


def read_reference(bag: str, topic: str):
    """Return the reference stream of ``bag`` or None if the bag has no such topic."""
    if topic not in gait_io.bag_topics(bag):
        return None
    rec = gait_io.read_bag(bag, topic=topic, relative=False)
    return rec.t, rec.angles


def _model_stream(model: FitResult, t, meas):
    """Return the model's steady gait on the measured times, phase 0 at the first stride."""
    return model.stream(t, float(stride_starts(t, meas)[0]))


def run_evaluate(bag: str, reference_topic: str = REFERENCE_TOPIC,
                 measured_topic: str = MEASURED_TOPIC, params_file: Optional[str] = None,
                 baseline: bool = True, progress=_progress,
                 harmonic: bool = True, skip_s: float = 0.0) -> Dict[str, object]:
    """
    Evaluate the streams of ``bag``; return ``{'models': {name: result}, ...}``.

    Models: ``COCPG`` (the recorded reference, or the paper's map fitted or from the params
    file), ``harmonic`` (with ``harmonic``: the harmonic map fitted per leg, or the params
    file's) and ``ROCPG`` (with ``baseline``).

    Each model's result is :func:`cocpg_core.evaluate.evaluate` of it against the measured
    stream, plus ``source`` (how the stream was obtained) and its parameters.  ``skip_s``:
    the errors of a recorded reference leave out its first ``skip_s`` seconds (e.g. its
    blend-in from standing); its lock figures and plots keep them.
    """
    if isinstance(skip_s, bool) or not (isinstance(skip_s, (int, float))
                                        and math.isfinite(skip_s) and skip_s >= 0.0):
        raise ValueError(f'--skip must be a finite number of seconds >= 0, got {skip_s!r}')
    t, meas = read_measured(bag, measured_topic)
    out = {'bag': os.path.normpath(bag), 'measured_topic': measured_topic,
           'measured_samples': int(len(t)), 'measured_duration_s': float(t[-1] - t[0]),
           'models': {}}
    streams = {}
    ref = None if params_file else read_reference(bag, reference_topic)
    if ref is not None:
        streams['COCPG'] = (ref[0], ref[1], f'recorded on {reference_topic}', None)
    elif params_file:
        from cocpg_ros.params_file import load_map_config, load_model_parameters
        params = CocpgParams(**load_model_parameters(params_file))
        model = from_params(params)
        streams['COCPG'] = (t, _model_stream(model, t, meas),
                            f"params file {params_file}, the paper's map", params.as_dict())
        if harmonic:
            cfg = load_map_config(params_file)
            h = harmonic_model(cfg, params)
            streams['harmonic'] = (t, _model_stream(h, t, meas),
                                   f'params file {params_file}, its harmonic map',
                                   _harmonic_params(h))
    else:
        progress(f'{bag}: no {reference_topic}; fitting the COCPG to {measured_topic}')
        model = fit_cocpg(t, meas, progress=progress)
        streams['COCPG'] = (t, _model_stream(model, t, meas),
                            f"the paper's map fitted to {measured_topic} "
                            f'({model.seconds:.1f} s)', model.params.as_dict())
    if harmonic and 'harmonic' not in streams:
        # The left leg's lag on the locked cycle of the fitted shape (0.5 to 1e-4 for every
        # shape in the ranges, so 0.5 where the shape is the recorded node's).
        lag = 0.5 if ref is not None else locked_cycle(model.params).left_lag
        h = fit_harmonic(t, meas, left_lag=lag)
        streams['harmonic'] = (t, _model_stream(h, t, meas),
                               f'harmonic map fitted per leg to {measured_topic}',
                               _harmonic_params(h))
    if baseline:
        progress('fitting the Rayleigh baseline (ROCPG) by the same procedure')
        ray = fit_rayleigh(t, meas, progress=progress)
        params = dict(ray.shape, omega=ray.omega, d11=ray.map.d11, d22=ray.map.d22,
                      theta=ray.map.theta, gains=list(ray.map.gains),
                      offsets=list(ray.map.offsets))
        streams['ROCPG'] = (t, _model_stream(ray, t, meas),
                            f'Rayleigh oscillator fitted to {measured_topic}', params)
    for name, (tr, angles, source, params) in streams.items():
        keep = slice(None)
        if skip_s and source.startswith('recorded'):
            keep = np.asarray(tr) >= tr[0] + skip_s
            if keep.sum() < 2:
                raise ValueError(f'--skip {skip_s:g} s leaves nothing of {reference_topic} '
                                 f'({tr[-1] - tr[0]:.1f} s recorded)')
        res = ev.evaluate(np.asarray(tr)[keep], np.asarray(angles)[keep], t, meas)
        res['skip_s'] = float(skip_s) if source.startswith('recorded') else 0.0
        res['source'] = source
        res['parameters'] = params
        if source.startswith('recorded'):  # a live run: how it locked onto the wearer
            try:
                res['lock'] = locking(tr, angles, t, meas)
            except ValueError as e:
                progress(f'no lock figures: {e}')
        res['t_reference'], res['reference_angles'] = np.asarray(tr), np.asarray(angles)
        out['models'][name] = res
    out['measured'] = res['measured']  # the same for every model: computed by evaluate
    out['t_measured'], out['measured_angles'] = t, meas
    return out


def _harmonic_params(h) -> Dict[str, object]:
    return {'coefficients': [list(c) for c in h.coefficients], 'omega': h.omega,
            'left_lag': h.left_lag}


def format_table(result) -> str:
    """Return the people's table of :func:`run_evaluate`'s result."""
    lines = [f"{result['bag']}: measured {result['measured_topic']} "
             f"({result['measured_samples']} samples, {result['measured_duration_s']:.1f} s)"]
    for name, res in result['models'].items():
        skip = res.get('skip_s') or 0.0
        lines.append(f'  {name}: {res["source"]}' + (
            f' (errors from {skip:g} s after its start: the first {skip:g} s left out)'
            if skip else ''))
    sources = [res['source'] for res in result['models'].values()]
    if any(s.startswith('recorded') for s in sources) and any('fitted' in s for s in sources):
        lines.append('  (the recorded reference is what the node ran with its parameters; the '
                     'baseline is fitted to this recording: `cocpg fit` gives the COCPG the same)')
    lines.append('')
    head = f'{"error (deg)":28s}' + ''.join(f'{j:>12s}' for j in JOINTS)
    lines.append(head)
    for name, res in result['models'].items():
        for align, label in (('per_stride', 'per stride'), ('single_lag', 'single lag')):
            for stat in ('rms', 'max_abs'):
                vals = res[align][stat]
                tag = f'{name} {label} {"RMS" if stat == "rms" else "max"}'
                lines.append(f'{tag:28s}' + ''.join(f'{vals[j]:12.2f}' for j in JOINTS))
        sl, ps = res['single_lag'], res['per_stride']
        skipped = f', {ps["strides_skipped"]} skipped' if ps['strides_skipped'] else ''
        left = (f', {sl["samples_left_out"]} left out (reference gaps or ends)'
                if sl['samples_left_out'] else '')
        lines.append(f'{"":28s}({ps["strides"]} strides{skipped}, lag per stride median '
                     f'{1000 * ps["lag_median_s"]:+.1f} ms, 10-90 % spread '
                     f'{1000 * ps["lag_spread_s"]:.1f} ms; single lag '
                     f'{1000 * sl["lag_s"]:+.1f} ms over {sl["samples"]} samples{left})')
    lines.append('')
    lines.append(f'{"stream":10s}{"stride freq (Hz)":>18s}{"forward share R/L (%)":>24s}'
                 f'{"L/R phase":>11s}{"strides":>9s}{"left out":>10s}')
    rows = [('measured', result['measured'])] + [
        (name, res['reference']) for name, res in result['models'].items()]
    for name, s in rows:
        fs = s['forward_share']
        lines.append(f'{name:10s}{s["stride_frequency_hz"]:18.4f}'
                     f'{100 * fs["right_hip"]:13.1f} / {100 * fs["left_hip"]:4.1f}'
                     f'{s["phase_difference"]:15.3f}{s["strides"]:9d}'
                     f'{s["strides_left_out"]:10d}')
    for name, res in result['models'].items():
        lock = res.get('lock')
        if lock is None:
            continue
        n, pe = lock['strides_to_lock'], lock['phase_error_pct']
        when = (f'locked from stride {n} of {lock["events"]}' if n else
                f'not locked by the end ({lock["events"]} strides)')
        if lock['events_left_out']:
            when += f', {lock["events_left_out"]} over gaps of the reference left out'

        lines.append(f'{name} lock: {when} (|phase error| within '
                     f'{100 * lock["tolerance"]:.0f} % of a stride from there on); phase error '
                     f'from the lock on: RMS {pe["rms"]:.1f} %, mean {pe["mean"]:+.1f} %, max '
                     f'{pe["max"]:.1f} % of a stride (> 0: the reference leads)')
    lines.append('per stride: each measured stride against the reference at the lag that '
                 'fits that stride best; single lag: one lag for the run (docs/RESULTS.md)')
    lines.append('forward share: the hip extension share of the stride; phase: how far the '
                 'left hip follows the right (0.5 = anti-phase); stride freq: one over the '
                 'median stride; left out: pauses, gaps, outlier strides')
    return '\n'.join(lines)


def plot_evaluation(result, path: str) -> None:
    """
    Write the PNG of the paper's Figures 11-13 for this recording.

    Rows: right hip, right knee.  Columns: the mean-stride limit cycle in the phase plane
    (angle against angular velocity), the trajectories over the first strides (aligned by
    the single lag), and the difference from the measured stream over the same time.
    """
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5))
    t_m, meas = result['t_measured'], result['measured_angles']
    f = result['measured']['stride_frequency_hz']
    t0 = float(stride_starts(t_m, meas)[0])
    window = (t_m >= t0) & (t_m <= t0 + 4.0 / f)
    colors = {'measured': 'k', 'COCPG': 'tab:blue', 'ROCPG': 'tab:orange',
              'harmonic': 'tab:green'}
    for row, (j, joint) in enumerate(((0, 'right hip'), (2, 'right knee'))):
        ax = axes[row, 0]
        period = 1.0 / f
        curves = [('measured', next(iter(result['models'].values()))['mean_stride']
                   ['mean_measured'][:, j])]
        curves += [(n, r['mean_stride']['mean_reference'][:, j])
                   for n, r in result['models'].items()]
        for name, y in curves:
            vel = (np.roll(y, -1) - np.roll(y, 1)) / (2.0 * period / len(y))  # periodic
            ax.plot(np.append(y, y[0]), np.append(vel, vel[0]), color=colors.get(name),
                    label=name)
        ax.set_xlabel(f'{joint} angle (deg)')
        ax.set_ylabel(f'{joint} angular velocity (deg/s)')
        ax.set_title(f'{joint}: limit cycle (mean stride)')
        ax.legend()
        ax = axes[row, 1]
        ax.plot(t_m[window] - t0, meas[window, j], color='k', label='measured')
        for name, r in result['models'].items():
            lag = r['single_lag']['lag_s']
            y = np.interp(t_m[window] + lag, r['t_reference'], r['reference_angles'][:, j])
            ax.plot(t_m[window] - t0, y, color=colors.get(name), label=name)
        ax.set_xlabel('time (s)')
        ax.set_ylabel(f'{joint} angle (deg)')
        ax.set_title(f'{joint}: trajectories (first strides, single-lag aligned)')
        ax.legend()
        ax = axes[row, 2]
        for name, r in result['models'].items():
            lag = r['single_lag']['lag_s']
            y = np.interp(t_m[window] + lag, r['t_reference'], r['reference_angles'][:, j])
            ax.plot(t_m[window] - t0, y - meas[window, j], color=colors.get(name),
                    label=f'{name} - measured (single-lag max over the run '
                    f'{r["single_lag"]["max_abs"][JOINTS[j]]:.1f} deg)')
        ax.axhline(0.0, color='0.6', lw=0.8)
        ax.set_xlabel('time (s)')
        ax.set_ylabel(f'{joint} error (deg)')
        ax.set_title(f'{joint}: modelling error')
        ax.legend()
    names = ', '.join(result['models'])
    fig.suptitle(f"{result['bag']}: {names} against the measured gait (COCPG: the paper's "
                 'map; harmonic: the harmonic map)')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_lock(result, path: str, title: str = '') -> None:
    """
    Write the PNG of a live run: the reference locking onto the measured gait.

    Top: the right hip over the first strides (the reference blends in and locks) and the
    right hip and knee over the last seconds; bottom: the phase error per stride with the
    lock tolerance, and the mean strides of hip and knee.  Needs a recorded reference.
    """
    from cocpg_ros.plots import _pyplot
    res = result['models']['COCPG']
    lock = res['lock']
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(15, 9))
    t_m, meas = result['t_measured'], result['measured_angles']
    t_r, ref = res['t_reference'], res['reference_angles']
    t0 = float(t_r[0])
    first = (t_m >= t0) & (t_m <= t0 + 8.0)
    ax = axes[0, 0]
    ax.plot(t_m[first] - t0, meas[first, 0], 'k', label='measured (replay)')
    keep = t_r <= t0 + 8.0
    ax.plot(t_r[keep] - t0, ref[keep, 0], 'tab:blue', label='COCPG reference')
    n = lock['strides_to_lock']
    if n and lock['event_times'][n - 1] - t0 <= 8.0:
        t_lock = float(lock['event_times'][n - 1]) - t0
        ax.axvline(t_lock, color='tab:green', ls='--', label=f'locked (stride {n})')
    ax.set(xlabel='time from the start of the generator (s)', ylabel='right hip flexion (deg)',
           title='Right hip: the reference blends in and locks onto the wearer')
    ax.legend(loc='upper right', fontsize='small')
    ax = axes[0, 1]
    t_end = min(float(t_r[-1]), float(t_m[-1]))
    last_m = (t_m >= t_end - 4.0) & (t_m <= t_end)
    last_r = (t_r >= t_end - 4.0) & (t_r <= t_end)
    for j, joint, color in ((0, 'right hip', 'tab:blue'), (2, 'right knee', 'tab:orange')):
        ax.plot(t_m[last_m] - t0, meas[last_m, j], color='k', lw=1.0)
        ax.plot(t_r[last_r] - t0, ref[last_r, j], color=color, label=f'{joint}: reference')
    ax.plot([], [], 'k', lw=1.0, label='measured')
    ax.set(xlabel='time from the start of the generator (s)', ylabel='flexion (deg)',
           title='The last seconds: reference and measured gait in phase')
    ax.legend(loc='upper right', fontsize='small')
    ax = axes[1, 0]
    tol = 100 * lock['tolerance']
    ax.axhspan(-tol, tol, color='tab:green', alpha=0.15, label=f'lock tolerance +-{tol:.0f} %')
    ax.plot(np.arange(1, len(lock['phase_errors']) + 1), 100 * lock['phase_errors'], 'o-',
            label='phase error at each measured hip maximum')
    pe = lock['phase_error_pct']
    ax.set(xlabel='stride of the wearer', ylabel='phase error (% of a stride)',
           title=(f'Locked from stride {n}: RMS {pe["rms"]:.1f} %, max {pe["max"]:.1f} %'
                  if n else 'Not locked by the end of the run'))
    ax.axhline(0.0, color='0.5', lw=0.8)
    ax.legend(loc='upper right', fontsize='small')
    ax = axes[1, 1]
    ms = res['mean_stride']
    phase = 100.0 * np.arange(len(ms['mean_measured'])) / len(ms['mean_measured'])
    rms = res['per_stride']['rms']
    for j, joint, color in ((0, 'right_hip', 'tab:blue'), (2, 'right_knee', 'tab:orange')):
        ax.plot(phase, ms['mean_measured'][:, j], color='k', lw=1.0)
        ax.plot(phase, ms['mean_reference'][:, j], color=color,
                label=f'{joint}: reference (per-stride RMS {rms[joint]:.1f} deg)')
    ax.plot([], [], 'k', lw=1.0, label='measured')
    ax.set(xlabel='gait phase (% of stride, 0 = max hip flexion)', ylabel='flexion (deg)',
           title='Mean strides')
    ax.legend(loc='upper right', fontsize='small')
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.suptitle(title or f'{result["bag"]}: the generator locking onto the measured gait')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def write_json(result, path: str) -> None:
    """Write the result's numbers (no arrays) as JSON."""
    clean = dict(ev.summary(result))
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(clean, f, indent=2, sort_keys=True)
        f.write('\n')


def fit_quality(model: FitResult, t, meas) -> Dict[str, object]:
    """Return the evaluate metrics of a fitted model against the recording it came from."""
    return ev.evaluate(t, _model_stream(model, t, meas), t, meas)
