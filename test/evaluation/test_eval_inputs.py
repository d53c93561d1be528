"""Reading a bag's inputs in two processes gives exactly what one process reads."""

from __future__ import annotations

import numpy as np

from arm_tracking.bagio import write_bag
from arm_tracking.evaluation.config import EvaluationConfig
from arm_tracking.evaluation.inputs import _split_by_cost, load_inputs


def test_two_process_read_equals_one_process_read(tmp_path):
    from arm_tracking.simulation.session import SessionConfig, simulate_session

    sim = simulate_session(SessionConfig(duration_s=8.0, seed=5))
    bag = tmp_path / 'raw'
    series = sim.to_series()
    write_bag(bag, series)
    config = EvaluationConfig()

    own, other = _split_by_cost(bag, list(series))
    assert own and other and not set(own) & set(other)
    # IMU topics (three covariances per message) are spread over both processes
    assert any('/imu/' in t for t in own) and any('/imu/' in t for t in other)

    single = load_inputs(bag, config, parallel=False)
    double = load_inputs(bag, config, parallel=True)
    for side in ('estimate', 'reference'):
        a, b = getattr(single, side), getattr(double, side)
        assert a.keys() == b.keys()
        for joint in a:
            np.testing.assert_array_equal(a[joint].t_s, b[joint].t_s)
            np.testing.assert_array_equal(a[joint].position_m, b[joint].position_m)
    assert single.notes == double.notes
