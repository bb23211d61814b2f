"""Plots people look at: matplotlib with the file-only Agg backend (no display needed)."""

import numpy as np


def _pyplot():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_simulation(sim, path: str) -> None:
    """Write a PNG of a simulation: joint angles over time and the hip limit cycle."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), gridspec_kw={'width_ratios': [2, 2, 1.3]})
    t = sim.t
    show = t >= max(t[-1] - 5.0 / sim.params.omega, 0.0)  # the last five strides
    ax = axes[0]
    ax.plot(t[show], sim.angles[show, 0], label='right hip')
    ax.plot(t[show], sim.angles[show, 1], label='left hip', linestyle='--')
    ax.set(xlabel='time (s)', ylabel='hip flexion (deg)', title='Hips')
    ax.legend(loc='upper right')
    ax = axes[1]
    ax.plot(t[show], sim.angles[show, 2], label='right knee')
    ax.plot(t[show], sim.angles[show, 3], label='left knee', linestyle='--')
    ax.set(xlabel='time (s)', ylabel='knee flexion (deg)', title='Knees')
    ax.legend(loc='upper right')
    ax = axes[2]
    vel = np.gradient(sim.angles[:, 0], t)
    ax.plot(sim.angles[:, 0], vel, linewidth=0.6, color='0.6', label='whole run')
    ax.plot(sim.angles[show, 0], vel[show], color='C0', label='last strides')
    ax.set(xlabel='right hip (deg)', ylabel='right hip velocity (deg/s)',
           title='Right hip limit cycle')
    ax.legend(loc='lower left', fontsize='small')
    p = sim.params
    out_map = getattr(sim, 'output_map', None)
    if out_map is not None and out_map.harmonic:
        fig.suptitle(f'COCPG (Fu et al. 2024), harmonic output map: omega {p.omega:g} Hz, '
                     f'b {p.b:g}, coefficients at {out_map.cadence:g} Hz, follow_cadence '
                     f'{out_map.follow_cadence:g}')
    else:
        fig.suptitle(f"COCPG (Fu et al. 2024), the paper's output map: omega {p.omega:g} Hz, "
                     f'd11 {p.d11:g}, d22 {p.d22:g}, p1 {p.p1:g} deg, p3 {p.p3:g} deg, '
                     f'b {p.b:g}')
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
