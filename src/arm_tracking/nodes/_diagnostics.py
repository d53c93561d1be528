"""A small ``/diagnostics`` publisher (diagnostic_updater has no wheels; this has no dependency).

Each registered task returns (level, message, values) once per period; levels are the
``diagnostic_msgs/DiagnosticStatus`` constants OK, WARN, ERROR, STALE.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

Task = Callable[[], tuple[int, str, Mapping[str, Any]]]


class Diagnostics:
    """Publishes one DiagnosticStatus per task on ``/diagnostics`` every ``period_s``."""

    def __init__(self, node: Any, hardware_id: str, period_s: float = 1.0) -> None:
        self._node = node
        self._hardware_id = hardware_id
        self._tasks: list[tuple[str, Task]] = []
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period_s, self.publish)

    def add(self, name: str, task: Task) -> None:
        self._tasks.append((name, task))

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        for name, task in self._tasks:
            try:
                level, message, values = task()
            except Exception as exc:  # a broken task must not stop the others
                level, message, values = ERROR, f'diagnostic task failed: {exc}', {}
            msg.status.append(
                DiagnosticStatus(
                    level=bytes([level]) if isinstance(level, int) else level,
                    name=f'{self._node.get_name()}: {name}',
                    message=message,
                    hardware_id=self._hardware_id,
                    values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
                )
            )
        self._pub.publish(msg)
