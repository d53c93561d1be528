"""Running nodes over real DDS in tests: an isolated context, a background executor, and
collectors that wait for N messages and fail with what was received."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile

from arm_tracking.nodes._runtime import make_executor


class Collector:
    """Stores every message received on one topic."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.messages: list[Any] = []
        self._cond = threading.Condition()

    def __call__(self, msg: Any) -> None:
        with self._cond:
            self.messages.append(msg)
            self._cond.notify_all()

    def wait_for(
        self,
        count: int = 1,
        timeout_s: float = 5.0,
        predicate: Callable[[Any], bool] | None = None,
    ) -> list[Any]:
        """Messages (matching ``predicate``) once at least ``count`` arrived; fails on timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                matching = [m for m in self.messages if predicate is None or predicate(m)]
                if len(matching) >= count:
                    return matching
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    shown = [repr(m)[:300] for m in self.messages[-3:]]
                    raise AssertionError(
                        f'{self.topic}: waited {timeout_s:.1f} s for {count} matching messages, '
                        f'got {len(matching)} matching of {len(self.messages)} received; '
                        f'last received: {shown}'
                    )
                self._cond.wait(min(remaining, 0.05))


class RosHarness:
    """One rclpy context per test; nodes added here spin on a background thread."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = make_executor(self.context)  # the node executables' executor
        self.nodes: list[Node] = []
        self._probe: Node | None = None
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # shutdown race: the context went away mid-spin
                if self.context.ok():
                    raise
                return

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str, **kwargs: Any) -> Node:
        """A plain helper node in this context (for publishing and subscribing in tests)."""
        return self.add(Node(name, context=self.context, **kwargs))

    @property
    def probe(self) -> Node:
        if self._probe is None:
            self._probe = self.node('test_probe')
        return self._probe

    def collect(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10) -> Collector:
        collector = Collector(topic)
        self.probe.create_subscription(msg_type, topic, collector, qos)
        return collector

    def publisher(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10) -> Any:
        return self.probe.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher: Any, count: int = 1, timeout_s: float = 5.0) -> None:
        deadline = time.monotonic() + timeout_s
        while publisher.get_subscription_count() < count:
            if time.monotonic() > deadline:
                raise AssertionError(
                    f'{publisher.topic_name}: no subscriber matched within {timeout_s} s'
                )
            time.sleep(0.01)

    def call(self, srv_type: Any, name: str, request: Any, timeout_s: float = 10.0) -> Any:
        client = self.probe.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise AssertionError(f'service {name} not available within {timeout_s} s')
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done():
            if time.monotonic() > deadline:
                raise AssertionError(f'service {name} did not answer within {timeout_s} s')
            time.sleep(0.01)
        return future.result()

    def close(self) -> None:
        for n in self.nodes:
            close = getattr(n, 'close', None)
            if callable(close):
                close()
        self.executor.shutdown(timeout_sec=2.0)
        for n in self.nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)
