"""The suite's markers (tests/conftest.py) name tests that exist."""

import glob
import os
import re

from conftest import NO_PROCESS_TESTS, ROOT, SLOW_TESTS


def test_every_slow_and_no_process_test_name_is_a_test_of_the_suite():
    defined = set()
    for path in glob.glob(os.path.join(ROOT, 'tests', 'test_*.py')):
        with open(path, encoding='utf-8') as f:
            defined |= set(re.findall(r'^def (test_\w+)', f.read(), flags=re.M))
    assert SLOW_TESTS <= defined, SLOW_TESTS - defined
    assert NO_PROCESS_TESTS <= defined, NO_PROCESS_TESTS - defined
