"""ament_pep257 over the package, as `colcon test` runs it on a ROS 2 machine (skipped here)."""

import pytest

ament_pep257_main = pytest.importorskip('ament_pep257.main', reason='ament_pep257 only on ROS 2')


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257() -> None:
    rc = ament_pep257_main.main(argv=['.', 'test'])
    assert rc == 0, 'Found code style errors / warnings'
