"""
``cocpg reproduce OUTDIR``: the paper's experiments re-run, as PNG figures and a markdown table.

Section 3.1 (the single cardioid oscillator, a = 5, b = 200, c = -4, and the time ratio of the
coupled generator against b), Section 3.2 (omega, D and P sweeps with the paper's values) and
Section 4 (COCPG against the Rayleigh CPG, both fitted by the same procedure to the
recordings shipped in bags/).  Writes ``results.md``, ``results.json`` and the figures; each
number comes with the paper's, where it gives one.  docs/RESULTS.md holds the output.
"""

import json
import os
import sys
import time
from typing import Dict, List, Optional, Sequence

from cocpg_core import analysis
from cocpg_core.cycle import locked_cycle, point_on_cycle
from cocpg_core.integrate import make_rk4_step
from cocpg_core.model import cardioid, joint_angles, oscillator_field
from cocpg_core.params import CocpgParams
from cocpg_core.reference import Reference
from cocpg_core.simulate import simulate
from cocpg_ros.gait_io import GaitDataError
import numpy as np
from scipy.integrate import solve_ivp

DEFAULT = CocpgParams()
PAPER_SHAPE = (5.0, 200.0, -4.0)  # a, b, c of Figure 2 and Section 3.1
PAPER_ICS = ((-14.0, 152.0), (10.0, 90.0), (19.0, -120.0), (30.0, 0.0))
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED_BAGS = ('bags/gaitprint_healthy_young', 'bags/opensim_subject01')


def _progress(msg: str) -> None:
    print(f'[reproduce] {msg}', file=sys.stderr, flush=True)


def _cycle_angles(params: CocpgParams, points: int = 1000) -> np.ndarray:
    """Return the joint angles (points, 4) deg over one locked stride."""
    lc = locked_cycle(params)
    states = np.array([lc.state_at(i / points) for i in range(points)])
    return joint_angles(states.T, params).T


def _tiled(params: CocpgParams, strides: int = 4, points: int = 1000):
    """Return times (s) and angles of ``strides`` steady strides at omega."""
    a = np.tile(_cycle_angles(params, points), (strides, 1))
    t = np.arange(len(a)) / (points * params.omega)
    return t, a


def _distance(x1, x2, shape=PAPER_SHAPE):
    f, fx1, fx2 = cardioid(x1, x2, *shape)
    return np.abs(f) / np.hypot(fx1, fx2)


# --- Section 3.1 --------------------------------------------------------------------------

def time_ratio_against_b(plt, out: str) -> Dict[str, object]:
    """Measure the hip extension share of the coupled generator against b."""
    bs = [-200, -100, -50, -35, -25, -15, -5, 0, 5, 15, 25, 35, 50, 100, 200]
    rows = []
    for b in bs:
        p = DEFAULT.replace(b=float(b))
        t, a = _tiled(p)
        tr = analysis.time_ratio(t, a[:, 0])
        rows.append({'b': b, 'extension_share': tr.extension, 'flexion_share': tr.flexion})
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot([r['b'] for r in rows], [100 * r['extension_share'] for r in rows], 'o-',
            label='this generator (hip extension share)')
    ax.axhspan(38, 62, color='0.9', label='paper: 38-62 % achievable')
    ax.axhline(60, color='tab:red', ls='--', label='paper: 60 % at its Fig. 11 values')
    ax.set_xscale('symlog', linthresh=40)
    ax.set_xlabel('b (cardioid shape, 1)')
    ax.set_ylabel('hip extension share of the stride (%)')
    ax.set_title('Section 3.1.1: time ratio against b')
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, 'time_ratio_b.png'), dpi=100)
    plt.close(fig)
    return {'rows': rows}


def single_oscillator(plt, out: str) -> Dict[str, object]:
    """Run Section 3.1: initial conditions, the pulse of 45, convergence against gamma."""
    a, b, c = PAPER_SHAPE
    res = {}
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8))
    # Initial conditions: trajectories in the phase plane, DOP853 and the guarded RK4.
    ax = axes[0]
    cyc = solve_ivp(lambda t, y: oscillator_field(y[0], y[1], a, b, c, 0.02), (0.0, 0.02),
                    point_on_cycle(a, b, c), method='DOP853', rtol=1e-10, atol=1e-10,
                    max_step=1e-5)
    ax.plot(cyc.y[0], cyc.y[1], 'k', lw=2, label='limit cycle F = 0')
    ics = []
    for ic in PAPER_ICS:
        sol = solve_ivp(lambda t, y: oscillator_field(y[0], y[1], a, b, c, 0.02), (0.0, 0.03),
                        ic, method='DOP853', rtol=1e-10, atol=1e-10, max_step=1e-5)
        ax.plot(sol.y[0], sol.y[1], lw=1, label=f'from {ic}')
        step = make_rk4_step((a, b, c, 0.02, 0.0, 1.0))
        st, guard = (ic[0], ic[1], ic[0], ic[1]), 0
        for _ in range(3000):
            *st, taken = step(*st, 1e-5)
            guard += taken != 1e-5
        ics.append({'initial': list(ic), 'final_distance': float(_distance(st[0], st[1])),
                    'finite': bool(np.all(np.isfinite(st))), 'guard_events': guard})
    res['initial_conditions'] = ics
    ax.set_xlabel('x1 (model units)')
    ax.set_ylabel('x2 (model units)')
    ax.set_title("Fig. 3: the paper's initial conditions")
    ax.legend(fontsize=8)
    # Convergence against gamma: time from (30, 0) until within 1 % of the cycle width.
    ax = axes[1]
    width = float(np.ptp(cyc.y[0]))
    conv = []
    for gamma, paper in ((0.005, 15.0), (0.02, 5.0), (0.05, 2.0)):
        sol = solve_ivp(lambda t, y: oscillator_field(y[0], y[1], a, b, c, gamma),  # noqa: B023
                        (0.0, 0.05), (30.0, 0.0), method='DOP853', rtol=1e-10, atol=1e-10,
                        dense_output=True)
        tt = np.linspace(0.0, 0.05, 50001)
        d = _distance(*sol.sol(tt)) / width
        back = float(tt[np.nonzero(d > 0.01)[0][-1] + 1])
        conv.append({'gamma': gamma, 'return_ms': 1e3 * back, 'paper_ms': paper})
        ax.semilogy(1e3 * tt, np.maximum(d, 1e-8), label=f'gamma {gamma}: {1e3 * back:.2f} ms '
                    f'(paper {paper:g} ms)')
    ax.axhline(0.01, color='0.5', ls=':')
    ax.set_xlim(0, 20)
    ax.set_xlabel('model time (ms)')
    ax.set_ylabel('distance to the cycle / cycle width (1)')
    ax.set_title('Section 3.1: convergence from (30, 0) against gamma')
    ax.legend(fontsize=8)
    res['convergence'] = conv
    # The pulse of 45, on the generator at its defaults (real time, 1 kHz).
    ax = axes[2]
    sim = simulate(DEFAULT, 8.0, 1000.0, perturbations=[(3.0, (45.0, 0.0, 0.0, 0.0))])
    lc = locked_cycle(DEFAULT)
    dist = np.array([lc.phase_and_distance(x1, x2)[1] for x1, x2 in sim.states[:, :2]])
    after = sim.t >= 3.0
    back = sim.t[after][np.nonzero(dist[after] > 0.01)[0][-1] + 1] - 3.0
    res['pulse'] = {'amplitude': 45.0, 'return_s': float(back),
                    'return_strides': float(back * DEFAULT.omega),
                    'max_hip_deg': float(sim.angles[:, 0].max()),
                    'finite': bool(np.all(np.isfinite(sim.angles))),
                    'guard_events': int(sim.guard_events)}
    # What the node publishes for the same pulse (~/perturb: cross-fade and output limits).
    ref = Reference(DEFAULT, 1000.0)
    pub = []
    for i in range(len(sim.t)):
        if i == 3000:
            ref.perturb((45.0, 0.0, 0.0, 0.0))
        pub.append(ref.tick()[0][0])
    pub = np.degrees(pub)
    res['pulse']['published_max_hip_deg'] = float(pub.max())
    res['pulse']['published_max_speed_deg_s'] = float(np.abs(np.diff(pub)).max() * 1000.0)
    ax.plot(sim.t, sim.angles[:, 0], label='right hip (model)')
    ax.plot(sim.t, sim.angles[:, 1], label='left hip (model)')
    ax.plot(sim.t, pub, 'k', lw=1, label='right hip published by the node (~/perturb)')
    ax.set_ylim(-30, 120)
    ax.axvline(3.0, color='0.5', ls=':', label='pulse of 45 on x1')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('hip angle (deg)')
    ax.set_title(f'Fig. 4: pulse of 45, back within 1 % after {1e3 * back:.0f} ms')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, 'section3_1.png'), dpi=100)
    plt.close(fig)
    return res


# --- Section 3.2 --------------------------------------------------------------------------

def sweeps(plt, out: str) -> Dict[str, object]:
    """Run the omega, D and P sweeps of Section 3.2 (paper's values, others default)."""
    res = {'omega': [], 'D': [], 'P': []}
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    for omega in (1.0, 2.0, 3.0):
        p = DEFAULT.replace(omega=omega)
        sim = simulate(p, 6.0, 1000.0)
        f = analysis.stride_frequency(sim.t, sim.angles[:, 0])
        res['omega'].append({'omega': omega, 'stride_frequency_hz': f})
        axes[0].plot(sim.t[sim.t <= 3], sim.angles[sim.t <= 3, 0], label=f'omega {omega:g} Hz: '
                     f'{f:.4f} strides/s')
    for d11, d22 in ((0.2267, 0.028), (0.17, 0.021), (0.136, 0.0168)):
        p = DEFAULT.replace(d11=d11, d22=d22)
        a = _cycle_angles(p)
        res['D'].append({'d11': d11, 'd22': d22, 'hip_range_deg': float(np.ptp(a[:, 0])),
                         'knee_range_deg': float(np.ptp(a[:, 2]))})
        ph = np.arange(len(a)) / len(a)
        axes[1].plot(ph, a[:, 0], label=f'hip, D11 {d11:g} ({np.ptp(a[:, 0]):.1f} deg)')
        axes[1].plot(ph, a[:, 2], '--', label=f'knee, D22 {d22:g} ({np.ptp(a[:, 2]):.1f} deg)')
    for p1, p3 in ((1.0, -10.0), (2.0, 0.0), (3.0, 10.0)):
        p = DEFAULT.replace(p1=p1, p3=p3)
        a = _cycle_angles(p)
        res['P'].append({'p1': p1, 'p3': p3, 'hip_mean_deg': float(a[:, 0].mean()),
                         'knee_min_deg': float(a[:, 2].min())})
        ph = np.arange(len(a)) / len(a)
        axes[2].plot(ph, a[:, 0], label=f'hip, P1 {p1:g} (mean {a[:, 0].mean():.1f} deg)')
        axes[2].plot(ph, a[:, 2], '--', label=f'knee, P3 {p3:g} (min {a[:, 2].min():.1f} deg)')
    axes[0].set_xlabel('time (s)')
    axes[0].set_ylabel('right hip (deg)')
    axes[0].set_title('Section 3.2.1: frequency omega')
    titles = ('Section 3.2.2: amplitude D', 'Section 3.2.3: offset P')
    for ax, title in zip(axes[1:], titles):
        ax.set_xlabel('gait phase (1)')
        ax.set_ylabel('joint angle (deg)')
        ax.set_title(title)
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, 'section3_2.png'), dpi=100)
    plt.close(fig)
    return res


# --- Section 4 ----------------------------------------------------------------------------

def section4(out: str, bags: Sequence[str]) -> List[Dict[str, object]]:
    """Fit COCPG and ROCPG to each recording; return evaluate's metrics, write the figure."""
    from cocpg_core import evaluate as ev
    from cocpg_ros import evaluation
    rows = []
    for bag in bags:
        name = os.path.basename(os.path.normpath(bag))
        _progress(f'Section 4 on {bag} ...')
        try:
            # The paper's Section 4: the paper's output map against the Rayleigh CPG.
            result = evaluation.run_evaluate(bag, progress=lambda m: None, harmonic=False)
        except (GaitDataError, ValueError) as e:
            rows.append({'bag': bag, 'error': str(e)})
            continue
        evaluation.plot_evaluation(result, os.path.join(out, f'section4_{name}.png'))
        rows.append(ev.summary({k: v for k, v in result.items()
                                if k not in ('t_measured', 'measured_angles')}))
    return rows


# --- the report ---------------------------------------------------------------------------

def _md(res) -> str:
    L = ["# Results: the paper's experiments re-run", '',
         'Made by `cocpg reproduce OUTDIR` (this file, results.json and the PNGs).', '']
    L += ['## Section 3.1: time ratio against b (figure time_ratio_b.png)', '',
          '| b | hip extension share | flexion share |', '| --- | --- | --- |']
    L += [f'| {r["b"]} | {100 * r["extension_share"]:.1f} % | {100 * r["flexion_share"]:.1f} % |'
          for r in res['time_ratio']['rows']]
    s = res['single']
    share = {r['b']: r['extension_share'] for r in res['time_ratio']['rows']}
    L += ['', f'From b = -50 to b = 50 the extension share rises by '
          f'{100 * (share[50] - share[-50]):.1f} points (paper, Figure 3, with a = 5 and '
          'c = -4: "increases by 24 %"). Paper: time ratios of 38-62 % achievable; 60 % at '
          'its Figure 11 values.', '',
          '## Section 3.1: initial conditions, pulse, convergence (figure section3_1.png)', '',
          '| initial (x1, x2) | distance to the cycle after 30 ms (model units) | finite | '
          'guard events |', '| --- | --- | --- | --- |']
    L += [f'| {tuple(r["initial"])} | {r["final_distance"]:.2e} | {r["finite"]} | '
          f'{r["guard_events"]} |' for r in s['initial_conditions']]
    p = s['pulse']
    L += ['', f'Pulse of 45 on x1 of the generator at its defaults (1 kHz): back within 1 % of '
          f'the cycle width after {1e3 * p["return_s"]:.0f} ms ({p["return_strides"]:.2f} '
          f'strides); largest right hip of the model {p["max_hip_deg"]:.1f} deg; finite '
          f'{p["finite"]}.  The node (~/perturb, which cross-fades to the perturbed gait, and '
          f'its output limits) publishes at most {p["published_max_hip_deg"]:.1f} deg and '
          f'{p["published_max_speed_deg_s"]:.0f} deg/s for the same pulse.  '
          'Paper: returns "in a short time".', '',
          '| gamma | return from (30, 0) (ms, model time) | paper (ms) |', '| --- | --- | --- |']
    L += [f'| {r["gamma"]} | {r["return_ms"]:.2f} | {r["paper_ms"]:g} |'
          for r in s['convergence']]
    w = res['sweeps']
    L += ['', '## Section 3.2: omega, D and P (figure section3_2.png)', '',
          '| omega (Hz) | measured stride frequency (Hz) |', '| --- | --- |']
    L += [f'| {r["omega"]:g} | {r["stride_frequency_hz"]:.4f} |' for r in w['omega']]
    L += ['', '| D11 | D22 | hip range (deg) | knee range (deg) |', '| --- | --- | --- | --- |']
    L += [f'| {r["d11"]:g} | {r["d22"]:g} | {r["hip_range_deg"]:.1f} | '
          f'{r["knee_range_deg"]:.1f} |' for r in w['D']]
    L += ['', '| P1 (deg) | P3 (deg) | hip mean (deg) | knee minimum (deg) |',
          '| --- | --- | --- | --- |']
    L += [f'| {r["p1"]:g} | {r["p3"]:g} | {r["hip_mean_deg"]:.2f} | {r["knee_min_deg"]:.2f} |'
          for r in w['P']]
    L += ['', '## Section 4: COCPG against the Rayleigh CPG on the shipped recordings', '',
          'Both fitted to the recording by the same procedure (cocpg_core/fit.py); errors in '
          'deg per stride (each measured stride against the model at the lag that fits that '
          'stride best) and, last two columns, after one lag for the whole run; forward '
          'share = hip extension share.', '',
          '| recording | model | hip RMS R/L | hip max R/L | knee RMS R/L | knee max R/L | '
          'forward share R/L | stride freq (Hz) | strides | hip RMS R/L, single lag | '
          'hip max R/L, single lag |',
          '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for row in res['section4']:
        name = os.path.basename(os.path.normpath(row['bag']))
        if 'error' in row:
            L.append(f'| {name} | - | {row["error"]} | | | | | | | | |')
            continue
        m = row['measured']
        L.append(f'| {name} | measured | | | | | {100 * m["forward_share"]["right_hip"]:.1f} '
                 f'/ {100 * m["forward_share"]["left_hip"]:.1f} % | '
                 f'{m["stride_frequency_hz"]:.4f} | {m["strides"]} | | |')
        for model, r in row['models'].items():
            ps, sl, st = r['per_stride'], r['single_lag'], r['reference']
            L.append(
                f'| {name} | {model} | {ps["rms"]["right_hip"]:.2f} / {ps["rms"]["left_hip"]:.2f}'
                f' | {ps["max_abs"]["right_hip"]:.2f} / {ps["max_abs"]["left_hip"]:.2f} | '
                f'{ps["rms"]["right_knee"]:.2f} / {ps["rms"]["left_knee"]:.2f} | '
                f'{ps["max_abs"]["right_knee"]:.2f} / {ps["max_abs"]["left_knee"]:.2f} | '
                f'{100 * st["forward_share"]["right_hip"]:.1f} / '
                f'{100 * st["forward_share"]["left_hip"]:.1f} % | '
                f'{st["stride_frequency_hz"]:.4f} | {ps["strides"]} | '
                f'{sl["rms"]["right_hip"]:.2f} / {sl["rms"]["left_hip"]:.2f} | '
                f'{sl["max_abs"]["right_hip"]:.2f} / {sl["max_abs"]["left_hip"]:.2f} |')
    L += ['', 'Paper (Section 4): hip max error about 5 deg (COCPG) and 15 deg (ROCPG); forward '
          'share 60 % (COCPG) and 50 % (ROCPG); knee max error about 15 deg.', '']
    return '\n'.join(L)


BEGIN = '<!-- reproduce:begin'
END = '<!-- reproduce:end -->'


def update_document(path: str, generated: str) -> None:
    """Replace the block between the reproduce markers of ``path`` with ``generated``."""
    with open(path, encoding='utf-8') as f:
        text = f.read()
    if BEGIN not in text or END not in text:
        raise ValueError(f'{path}: no "{BEGIN} ... -->" and "{END}" markers to write between')
    head, rest = text.split(BEGIN, 1)
    marker, _ = rest.split('-->', 1)
    tail = rest.split(END, 1)[1]
    body = generated.split('\n', 1)[1].lstrip('\n')  # without its title
    with open(path, 'w', encoding='utf-8') as f:
        f.write(f'{head}{BEGIN}{marker}-->\n{body}{END}{tail}')


def reproduce(outdir: str, bags: Optional[Sequence[str]] = None,
              into: Optional[str] = None) -> int:
    """
    Run every experiment; write OUTDIR/results.md, results.json and the PNGs.

    ``into``: also put results.md into that document, between its reproduce markers.
    """
    from cocpg_ros.plots import _pyplot
    plt = _pyplot()
    os.makedirs(outdir, exist_ok=True)
    if bags is None:
        bags = [os.path.relpath(os.path.join(ROOT, b)) for b in SHIPPED_BAGS]
    start = time.perf_counter()
    res = {}
    _progress('Section 3.1: time ratio against b ...')
    res['time_ratio'] = time_ratio_against_b(plt, outdir)
    _progress('Section 3.1: initial conditions, convergence against gamma, pulse of 45 ...')
    res['single'] = single_oscillator(plt, outdir)
    _progress('Section 3.2: omega, D and P sweeps ...')
    res['sweeps'] = sweeps(plt, outdir)
    res['section4'] = section4(outdir, bags)
    with open(os.path.join(outdir, 'results.json'), 'w', encoding='utf-8') as f:
        json.dump(res, f, indent=2, sort_keys=True)
        f.write('\n')
    md = _md(res)
    with open(os.path.join(outdir, 'results.md'), 'w', encoding='utf-8') as f:
        f.write(md)
    if into:
        update_document(into, md)
        _progress(f'updated {into}')
    _progress(f'done in {time.perf_counter() - start:.0f} s: {outdir}/results.md, results.json '
              'and the figures')
    print(os.path.join(outdir, 'results.md'))
    return 0
