"""Draw docs/img/architecture.png: the data flow from a bag to the published reference."""

import argparse

import matplotlib
matplotlib.use('Agg')
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

# (label, module, x, y): the boxes of the data flow, left to right, top row then bottom row.
BOXES = [
    ('bag (MCAP)', 'bags/, gait_io.py', 0.0, 0.72),
    ('daq_node', 'daq_node.py: pot + ADC model', 0.25, 0.72),
    ('sync', 'sync/ (PhaseSync)\nsync_wiring.py', 0.5, 0.72),
    ('generator', 'generator.py, model.py\nintegrate.py, cycle.py', 0.75, 0.72),
    ('reference pipeline', 'reference.py: sources,\nramps, cross-fades', 0.75, 0.30),
    ('output map', 'output_map.py', 0.5, 0.30),
    ('limiter', 'limits.py (Limiter)', 0.25, 0.30),
    ('topic', '/cocpg/reference\n(JointState, 1 kHz)', 0.0, 0.30),
]
ARROWS = [(0, 1, '/daq/joint_states'), (1, 2, 'hip angles'), (2, 3, 'omega steer'),
          (3, 4, 'state'), (4, 5, 'states'), (5, 6, 'blended angles'),
          (6, 7, 'bounded sample')]


def main(argv=None):
    """Write the figure to the path given (default docs/img/architecture.png)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('-o', '--output', default='docs/img/architecture.png')
    args = ap.parse_args(argv)
    fig, ax = plt.subplots(figsize=(11, 4.2))
    ax.set_axis_off()
    w, h = 0.17, 0.26
    for label, module, x, y in BOXES:
        ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h,
                                    boxstyle='round,pad=0.01', fc='#eef3fb', ec='#2b5797'))
        ax.text(x, y + 0.06, label, ha='center', va='center', fontsize=11, weight='bold')
        ax.text(x, y - 0.05, module, ha='center', va='center', fontsize=8)
    for i, j, text in ARROWS:
        (_, _, x0, y0), (_, _, x1, y1) = BOXES[i], BOXES[j]
        if y0 == y1:
            start = (x0 + w / 2 * (1 if x1 > x0 else -1), y0)
            end = (x1 - w / 2 * (1 if x1 > x0 else -1), y1)
            tx, ty = (start[0] + end[0]) / 2, y0 + 0.03
        else:
            start, end = (x0, y0 - h / 2), (x1, y1 + h / 2)
            tx, ty = x0 + 0.01, (y0 + y1) / 2
        ax.add_patch(FancyArrowPatch(start, end, arrowstyle='-|>', mutation_scale=14,
                                     color='#333333'))
        ax.text(tx, ty, text, ha='center' if y0 == y1 else 'left', va='bottom', fontsize=8,
                style='italic')
    ax.text(0.375, 0.05, 'cocpg_node (cocpg_ros/cocpg_node.py): parameters from '
            'node_params.py, services, diagnostics; the sample thread in fixed_rate.py',
            ha='center', fontsize=9)
    ax.set_xlim(-0.11, 0.86)
    ax.set_ylim(0.0, 0.9)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
