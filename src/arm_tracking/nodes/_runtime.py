"""Start-up and spin for every node executable: one place for init, errors and shutdown."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.task import Future

from arm_tracking.nodes._params import ParameterError

T = TypeVar('T')


def make_executor(context: Any = None) -> SingleThreadedExecutor:
    """The executor every node runs in.

    Single-threaded on purpose: rclpy's MultiThreadedExecutor up to 9.x (Jazzy, Kilted)
    re-queues callbacks that wait in its thread pool and busy-loops on them while holding the
    GIL (ros2/rclpy#1452, fixed in rclpy 10.0.4). Measured here with six sensor-QoS topics at
    100/50 Hz it delivered 10-15 % of the messages; this executor delivered all of them. So
    nothing in a node may block a callback: serial and UDP input, refits and saving run on the
    nodes' own threads, and services that have to wait are coroutines.
    """
    return SingleThreadedExecutor(context=context)


def awaitable_result(node: Any) -> Future[T]:
    """A Future for a coroutine callback of ``node`` to await. Completing it (from any thread)
    wakes the executor, so the coroutine resumes at once rather than at the next message."""
    future: Future[T] = Future(executor=node.executor)
    future.add_done_callback(lambda _: None)  # a done callback is scheduled as a task: a wake-up
    return future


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
    executor = make_executor()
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
