"""REP 145 covariances from standard deviations."""

from __future__ import annotations

import pytest

from arm_tracking.imu.covariance import NOT_PROVIDED, UNKNOWN, diagonal_covariance


def test_diagonal_from_one_or_three_stddevs():
    assert diagonal_covariance(0.1) == pytest.approx((0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01))
    assert diagonal_covariance((1.0, 2.0, 3.0)) == (1.0, 0, 0, 0, 4.0, 0, 0, 0, 9.0)


def test_not_provided_and_unknown_follow_rep_145():
    assert diagonal_covariance(None) == NOT_PROVIDED
    assert NOT_PROVIDED[0] == -1.0 and not any(NOT_PROVIDED[1:])
    assert diagonal_covariance(0.0) == UNKNOWN  # all zeros: covariance unknown


def test_bad_stddev_is_rejected():
    with pytest.raises(ValueError, match='non-negative'):
        diagonal_covariance(-0.1)
    with pytest.raises(ValueError, match='three'):
        diagonal_covariance((1.0, 2.0))
