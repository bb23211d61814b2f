"""cocpg_ros.evaluation.run_evaluate refuses bad arguments before it reads anything."""

import math

from cocpg_ros.evaluation import run_evaluate
import pytest


@pytest.mark.parametrize('skip', [True, False, -1.0, math.nan, math.inf, '1.5', None])
def test_run_evaluate_refuses_a_skip_that_is_not_a_number_of_seconds(skip, tmp_path):
    # A bool is an int to Python: True would have been taken as 1 s.
    with pytest.raises(ValueError, match='--skip must be a finite number of seconds'):
        run_evaluate(str(tmp_path / 'no_bag'), skip_s=skip)
