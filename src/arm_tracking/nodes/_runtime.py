"""Start-up and spin for every node executable: one place for init, errors and shutdown."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

from arm_tracking.nodes._params import ParameterError


def run_node(factory: Callable[[], Any], args: Sequence[str] | None = None) -> int:
    """Create the node, spin it until Ctrl-C or shutdown, then clean up. Returns the exit code.

    An invalid parameter stops the node before it does anything, with exit code 2.
    """
    rclpy.init(args=list(args) if args is not None else None)
    try:
        node = factory()
    except ParameterError as exc:
        print(f'[ERROR] invalid parameter: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        close = getattr(node, 'close', None)
        if callable(close):
            close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
