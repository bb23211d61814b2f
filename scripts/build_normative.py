"""
Write cocpg_core/normative_table.py: the harmonic map's population default, from the data.

Schwartz et al. 2008's five speed groups (../shared/gait-data/schwartz2008; see
cocpg_core/normative.py for the method).  Run from the repository root::

    PYTHONPATH=. .venv/bin/python scripts/build_normative.py [GAIT_DATA_DIR]

tests/test_harmonic.py checks that the written table equals what this builds.
"""

import os
import sys

from cocpg_core.normative import build_groups, read_schwartz

DATA = os.environ.get('COCPG_GAIT_DATA', os.path.join('..', '..', 'shared', 'gait-data'))
OUT = os.path.join('cocpg_core', 'normative_table.py')


def schwartz_paths(root):
    """Return the two Schwartz CSV paths under the gait-data folder ``root``."""
    d = os.path.join(root, 'schwartz2008')
    return (os.path.join(d, 'schwartz2008_sagittal_angles_by_speed.csv'),
            os.path.join(d, 'schwartz2008_cycle_events_and_speed_groups.csv'))


def render(groups) -> str:
    """Return the module text for ``groups``."""
    lines = [
        '"""',
        'The population default of the harmonic map (generated: scripts/build_normative.py).',
        '',
        'Schwartz MH, Rozumalski A, Trost JP (2008), J Biomech 41(8):1639-1650: mean hip and',
        'knee flexion (deg) of typically developing children at five walking speeds, each fitted',
        'by harmonics with phase 0 at the hip maximum; stride frequency from the non-dimensional',
        'cadence with a 0.9 m leg (cocpg_core/normative.py).  Rows: name, stride frequency (Hz),',
        'hip coefficients, knee coefficients; plain data, so that this module imports nothing.',
        'Do not edit by hand.',
        '"""',
        '',
        'GROUPS = (',
    ]
    for g in groups:
        lines.append(f'    ({g.name!r}, {g.frequency!r},')
        for what, c in (('hip', g.hip), ('knee', g.knee)):
            lines.append('     (')
            vals = [repr(round(v, 6)) for v in c]
            row = '         '
            for v in vals:
                if len(row) + len(v) + 2 > 96:
                    lines.append(row.rstrip())
                    row = '         '
                row += v + ', '
            lines.append(row.rstrip())
            lines.append('     ),' if what == 'hip' else '     )),')
    lines.append(')')
    return '\n'.join(lines) + '\n'


def main(argv):
    root = argv[1] if len(argv) > 1 else DATA
    groups = build_groups(read_schwartz(*schwartz_paths(root)))
    with open(OUT, 'w', encoding='utf-8') as f:
        f.write(render(groups))
    print(f'wrote {OUT}: {", ".join(f"{g.name} {g.frequency:.3f} Hz" for g in groups)}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
