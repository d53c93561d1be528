"""NatNet clock synchronisation: server high-resolution clock ticks -> host time.

Motive stamps every frame (NatNet 3.0+) with three ticks of its high-resolution clock (frequency
from the server info): camera mid-exposure, camera data received, and transmit. The echo
request/response exchange reads the same clock: the response carries the server's tick count
when the request arrived. Two estimates of ``offset = host_ns - server_ns`` follow:

- echo (Cristian's algorithm): ``offset ≈ (t_sent + t_received) / 2 - server_ns``, uncertain by
  half the round trip; over a sliding window the sample with the smallest round trip wins;
- transmit stamps (a minimum filter): ``t_received - server_ns(transmit) = offset + transit``
  with transit >= 0, so the minimum over a window approaches ``offset`` from above (by the
  smallest one-way delay).

The echo estimate is used when one exists in the window, else the minimum filter. Both share
the server clock, so a Motive restart (new clock epoch) shows as a transmit stamp implying a
negative transit beyond ``jump_tolerance_s`` (or one above ``max_transit_s``); then the
estimator resets itself.

Latencies reported per frame (seconds), as NatNet SDK names them:
- system latency: mid-exposure -> transmit (cameras and Motive's processing);
- software latency: camera data received -> transmit (Motive's processing only);
- transit latency: transmit -> this host received the packet (mapped through the offset);
- client latency: mid-exposure -> received (system + transit).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class FrameLatency:
    system_s: float
    software_s: float
    transit_s: float | None
    client_s: float | None


class ClockSync:
    """Maps server ticks to host nanoseconds (whatever clock the caller stamps with)."""

    def __init__(
        self,
        clock_frequency_hz: int,
        window_s: float = 30.0,
        jump_tolerance_s: float = 0.05,
        max_transit_s: float = 1.0,
    ) -> None:
        if clock_frequency_hz <= 0:
            raise ValueError(f'clock frequency must be positive, got {clock_frequency_hz}')
        self.clock_frequency_hz = int(clock_frequency_hz)
        self.window_ns = int(window_s * 1e9)
        self.jump_tolerance_ns = int(jump_tolerance_s * 1e9)
        self.max_transit_ns = int(max_transit_s * 1e9)
        # Sliding-window minima as monotonic deques (O(1) per sample at 360 Hz): each deque is
        # ordered by arrival and its key (rtt, resp. bound) increases front to back, so the front
        # is the window's minimum.
        self._echo: deque[tuple[int, int, int]] = deque()  # (host received ns, rtt ns, offset)
        self._transmit: deque[tuple[int, int]] = deque()  # (host received ns, offset + transit)
        self.resets = 0

    def ticks_to_ns(self, ticks: int) -> int:
        return ticks * 1_000_000_000 // self.clock_frequency_hz

    def reset(self) -> None:
        self._echo.clear()
        self._transmit.clear()
        self.resets += 1

    def add_echo(self, sent_host_ns: int, server_ticks: int, received_host_ns: int) -> None:
        """One echo round trip: request sent at ``sent_host_ns``, the server read its clock
        (``server_ticks``) on arrival, the response arrived at ``received_host_ns``."""
        rtt = received_host_ns - sent_host_ns
        if rtt < 0:
            return
        offset = sent_host_ns + rtt // 2 - self.ticks_to_ns(server_ticks)
        echo = self._echo
        while echo and echo[-1][1] >= rtt:
            echo.pop()
        echo.append((received_host_ns, rtt, offset))
        self._expire(received_host_ns)

    def add_transmit(self, transmit_ticks: int, received_host_ns: int) -> None:
        """A frame's transmit stamp and the host time it arrived (the minimum filter's input)."""
        bound = received_host_ns - self.ticks_to_ns(transmit_ticks)
        current = self.offset_ns()
        if current is not None and not (
            current - self.jump_tolerance_ns <= bound <= current + self.max_transit_ns
        ):
            self.reset()  # negative or absurd transit: the server clock jumped (restart)
        transmit = self._transmit
        while transmit and transmit[-1][1] >= bound:
            transmit.pop()
        transmit.append((received_host_ns, bound))
        self._expire(received_host_ns)

    def _expire(self, now_ns: int) -> None:
        oldest = now_ns - self.window_ns
        while self._echo and self._echo[0][0] < oldest:
            self._echo.popleft()
        while self._transmit and self._transmit[0][0] < oldest:
            self._transmit.popleft()

    def offset_ns(self) -> int | None:
        """host_ns - server_ns, or None before any sample."""
        if self._echo:
            return self._echo[0][2]
        if self._transmit:
            return self._transmit[0][1]
        return None

    @property
    def source(self) -> str:
        return 'echo' if self._echo else ('transmit-min' if self._transmit else 'none')

    @property
    def echo_rtt_ns(self) -> int | None:
        return self._echo[0][1] if self._echo else None

    def to_host_ns(self, ticks: int) -> int | None:
        offset = self.offset_ns()
        return None if offset is None else self.ticks_to_ns(ticks) + offset

    def latency(
        self, mid_exposure: int, data_received: int, transmit: int, received_host_ns: int
    ) -> FrameLatency:
        f = float(self.clock_frequency_hz)
        transmit_host = self.to_host_ns(transmit)
        mid_host = self.to_host_ns(mid_exposure)
        return FrameLatency(
            system_s=(transmit - mid_exposure) / f,
            software_s=(transmit - data_received) / f,
            transit_s=None if transmit_host is None else (received_host_ns - transmit_host) / 1e9,
            client_s=None if mid_host is None else (received_host_ns - mid_host) / 1e9,
        )
