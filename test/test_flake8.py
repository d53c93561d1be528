"""ament_flake8 over the package, as `colcon test` runs it on a ROS 2 machine.

ament_flake8 is not installable here (no wheels); this machine runs ruff with the same line
length instead (`make lint`), so the test is skipped rather than faked.
"""

import pytest

ament_flake8_main = pytest.importorskip('ament_flake8.main', reason='ament_flake8 only on ROS 2')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8() -> None:
    rc, errors = ament_flake8_main.main_with_errors(argv=[])
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
