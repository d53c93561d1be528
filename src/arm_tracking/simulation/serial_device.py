"""The thread shared by simulated serial IMUs: sample clock, output buffer, corruption, unplug.

A subclass says what one sample looks like on the wire (:meth:`encode_sample`) and may answer
bytes the host sends (:meth:`handle_input`). The base class emits samples at the device's own
clock (optionally drifting against the host clock), writes them to the pty without ever blocking
(a full pty buffer drops samples, like a device whose host stopped reading), optionally corrupts
bytes at random, and records every emitted sample for tests: sequence number, device time, host
emission time and whether its bytes left intact.
"""

from __future__ import annotations

import collections
import math
import os
import random
import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from arm_tracking.simulation.imu_reading import ImuReading, still_reading
from arm_tracking.simulation.pty_port import PtyPort

ImuSource = Callable[[float], ImuReading]
_MAX_PENDING_BYTES = 256 * 1024
_MAX_BURST_S = 0.25  # after a stall, catch up at most this much device time at once


@dataclass(frozen=True)
class EmittedSample:
    label: int  # what identifies the sample on the wire (packet counter, time field)
    device_time_s: float
    host_time_ns: int  # time.time_ns() when the sample's bytes were written
    intact: bool  # False when corruption touched one of its bytes


class SimulatedSerialDevice:
    """Base class; call :meth:`start`, then :meth:`stop`. ``port`` is the path to open."""

    def __init__(
        self,
        source: ImuSource | None,
        rate_hz: float,
        *,
        name: str,
        corruption_rate: float = 0.0,
        clock_drift_ppm: float = 0.0,
        seed: int = 0,
        record_limit: int = 200_000,
    ) -> None:
        if rate_hz <= 0:
            raise ValueError(f'rate_hz must be positive, got {rate_hz}')
        if not 0.0 <= corruption_rate < 1.0:
            raise ValueError(f'corruption_rate must be in [0, 1), got {corruption_rate}')
        self.source: ImuSource = source if source is not None else still_reading
        self.rate_hz = float(rate_hz)
        self.corruption_rate = corruption_rate
        self.clock_drift_ppm = clock_drift_ppm
        self._rng = random.Random(seed)
        self._pty = PtyPort(name)
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._out = bytearray()
        self.emitted: collections.deque[EmittedSample] = collections.deque(maxlen=record_limit)
        self.dropped_samples = 0
        self.streaming = True
        self._sequence = 0
        self._boot_host_s = 0.0
        self._next_due_s = 0.0

    # --- public control -------------------------------------------------------------------

    @property
    def port(self) -> str:
        return self._pty.path

    @property
    def plugged(self) -> bool:
        return self._pty.is_open

    def start(self) -> None:
        if self._thread is not None:
            return
        self._pty.open()
        self._power_up()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=type(self).__name__, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._halt()
        self._pty.remove()

    def unplug(self) -> None:
        """The device disappears: the port closes under the driver and the path vanishes."""
        self._halt()

    def replug(self) -> None:
        """The device comes back (powered up afresh, stored configuration kept)."""
        self.start()

    def __enter__(self) -> SimulatedSerialDevice:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    def emitted_samples(self) -> list[EmittedSample]:
        with self._lock:
            return list(self.emitted)

    # --- subclass hooks ---------------------------------------------------------------------

    def encode_sample(self, sequence: int, device_time_s: float) -> tuple[bytes, int] | None:
        """Bytes of grid sample ``sequence`` and the label it carries on the wire (packet
        counter, time field) for :attr:`emitted`; None = the device sends nothing for it."""
        raise NotImplementedError

    def handle_input(self, data: bytes) -> None:
        """Bytes the host wrote. Default: ignored (stream-only devices)."""
        del data

    def on_power_up(self) -> None:
        """Reset volatile state at power-up; stored settings stay."""

    def idle(self, host_now_s: float) -> None:
        """Called every loop turn (timers such as the wake-up window)."""
        del host_now_s

    # --- helpers for subclasses -------------------------------------------------------------

    def send(self, data: bytes) -> None:
        """Queue bytes for the host (answers to commands; never corrupted)."""
        with self._lock:
            self._out += data

    def restart_clock(self) -> None:
        """Device time and sample numbering restart at 0 from now (power-up, reset). A source
        with a ``reanchor(zero_monotonic_s, host_s_per_device_s)`` method is told where the new
        device time zero lies, so its samples show the motion at their own instants."""
        self._sequence = 0
        self._boot_host_s = time.monotonic()
        self._next_due_s = self._boot_host_s
        reanchor = getattr(self.source, 'reanchor', None)
        if callable(reanchor):
            reanchor(self._boot_host_s, 1.0 + self.clock_drift_ppm * 1e-6)

    def sample_instant_monotonic_s(self, device_time_s: float) -> float:
        """When (monotonic clock) the sample of ``device_time_s`` was measured, since the last
        power-up: the truth a driver's stamps are judged against."""
        return self._boot_host_s + device_time_s * (1.0 + self.clock_drift_ppm * 1e-6)

    @property
    def sample_period_host_s(self) -> float:
        return (1.0 + self.clock_drift_ppm * 1e-6) / self.rate_hz

    # --- internals --------------------------------------------------------------------------

    def _power_up(self) -> None:
        with self._lock:
            self._out.clear()
        self.restart_clock()
        self.on_power_up()

    def _halt(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._thread = None
        self._pty.close()

    def _corrupt(self, frame: bytes) -> tuple[bytes, bool]:
        p = self.corruption_rate
        if p <= 0.0:
            return frame, True
        rnd = self._rng.random
        out = bytearray(frame)
        intact = True
        for i in range(len(out)):
            if rnd() < p:
                out[i] ^= self._rng.randrange(1, 256)
                intact = False
        return bytes(out), intact

    def _emit_due(self) -> None:
        now = time.monotonic()
        period = self.sample_period_host_s
        if now - self._next_due_s > _MAX_BURST_S:  # starved thread: skip, like a lost stream
            skipped = int((now - self._next_due_s - _MAX_BURST_S) / period)
            self._sequence += skipped
            self._next_due_s += skipped * period
            self.dropped_samples += skipped
        drift = 1.0 + self.clock_drift_ppm * 1e-6
        while self._next_due_s <= now:
            seq = self._sequence
            device_time_s = (self._next_due_s - self._boot_host_s) / drift
            self._sequence += 1
            self._next_due_s += period
            encoded = self.encode_sample(seq, device_time_s)
            if encoded is None:
                continue
            frame, label = encoded
            frame, intact = self._corrupt(frame)
            with self._lock:
                if len(self._out) + len(frame) > _MAX_PENDING_BYTES:
                    self.dropped_samples += 1
                    continue
                self._out += frame
                self.emitted.append(EmittedSample(label, device_time_s, time.time_ns(), intact))

    def _run(self) -> None:
        fd = self._pty.master_fd
        assert fd is not None
        while not self._stop.is_set():
            timeout = max(0.0, min(0.01, self._next_due_s - time.monotonic()))
            with self._lock:
                want_write = bool(self._out)
            try:
                readable, _writable, _ = select.select(
                    [fd], [fd] if want_write else [], [], timeout
                )
                if readable:
                    data = os.read(fd, 4096)
                    if data:
                        self.handle_input(data)
                now = time.monotonic()
                self.idle(now)
                if self.streaming:
                    self._emit_due()
                else:  # stay on the device's sample grid while not streaming
                    period = self.sample_period_host_s
                    missed = math.ceil((now - self._next_due_s) / period)
                    if missed > 0:
                        self._next_due_s += missed * period
                        self._sequence += missed
                with self._lock:
                    if self._out:
                        written = os.write(fd, self._out)
                        del self._out[:written]
            except BlockingIOError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                time.sleep(0.01)  # EIO while the driver has the slave closed: keep the clock
