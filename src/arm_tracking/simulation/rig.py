"""The simulated hardware of a demo: one Xsens MTi per segment on a pseudo-terminal and a Motive
NatNet server on loopback, all driven by one simulated session in real time.

Used by the ``simulated_devices`` node (``demo.launch.py``) and by ``arm-tracking demo``. With
``link_dir`` set, each IMU's port is also reachable at ``<link_dir>/<segment>`` (a stable path a
launch file can hand to the drivers before the ptys exist).
"""

from __future__ import annotations

import collections
import contextlib
from dataclasses import dataclass
from pathlib import Path

from arm_tracking.simulation.live_sources import LiveImuSource, LiveMotiveSource, SessionClock
from arm_tracking.simulation.motive_server import SimulatedMotive
from arm_tracking.simulation.session import Session, SessionConfig
from arm_tracking.simulation.xsens_device import SimulatedXsens

EMITTED_RECORD_LIMIT = 1000


@dataclass(frozen=True)
class NatNetServerConfig:
    multicast: bool = False  # unicast is reliable on any loopback; multicast needs a route
    server_address: str = '127.0.0.1'
    command_port: int = 0  # 0: a free port, see SimulatedRig.motive.command_port
    data_port: int = 0
    natnet_version: str = '3.0'


class SimulatedRig:
    """Builds and runs the devices; ``start()`` / ``stop()``; ports in ``imu_ports``."""

    def __init__(
        self,
        config: SessionConfig,
        natnet: NatNetServerConfig | None = None,
        link_dir: Path | None = None,
    ) -> None:
        self.session = Session(config)
        self.clock = SessionClock()
        self.natnet = natnet or NatNetServerConfig()
        self.imu_sources = {s: LiveImuSource(self.session, s, self.clock) for s in config.segments}
        self.imus = {
            s: SimulatedXsens(source, rate_hz=config.imu_rate_hz, seed=config.seed)
            for s, source in self.imu_sources.items()
        }
        for device in self.imus.values():
            # the per-sample record is for tests; a long demo needs bounded memory
            device.emitted = collections.deque(maxlen=EMITTED_RECORD_LIMIT)
        self.motive_source = LiveMotiveSource(self.session, self.clock)
        self.motive = SimulatedMotive(
            self.motive_source,
            rate_hz=self.session.optitrack.config.rate_hz,
            natnet_version=self.natnet.natnet_version,
            multicast=self.natnet.multicast,
            server_address=self.natnet.server_address,
            command_port=self.natnet.command_port,
            data_port=self.natnet.data_port,
        )
        self.link_dir = link_dir
        self._links: list[Path] = []

    @property
    def imu_ports(self) -> dict[str, str]:
        """segment -> path the driver opens (the stable link when ``link_dir`` is set)."""
        if self.link_dir is not None:
            return {s: str(self.link_dir / s) for s in self.imus}
        return {s: d.port for s, d in self.imus.items()}

    def start(self, motion_delay_s: float = 0.0) -> None:
        """Devices on; the arm holds the N-pose for ``motion_delay_s`` before the session's
        own timeline (which begins with its N-pose) starts."""
        self.clock.start()
        self.clock.start_monotonic_s += motion_delay_s
        for device in self.imus.values():
            device.start()
        self.motive.start()
        if self.link_dir is not None:
            self.link_dir.mkdir(parents=True, exist_ok=True)
            for segment, device in self.imus.items():
                link = self.link_dir / segment
                with contextlib.suppress(FileNotFoundError):
                    link.unlink()
                link.symlink_to(device.port)
                self._links.append(link)

    def stop(self) -> None:
        self.motive.stop()
        for device in self.imus.values():
            device.stop()
        for link in self._links:
            with contextlib.suppress(FileNotFoundError):
                link.unlink()
        self._links.clear()

    def dropped_samples(self) -> dict[str, int]:
        """Samples each IMU could not deliver (host not reading, starved thread)."""
        return {s: int(d.dropped_samples) for s, d in self.imus.items()}

    def emitted_samples(self) -> dict[str, int]:
        return {s: src.samples_served for s, src in self.imu_sources.items()}

    def frames_sent(self) -> int:
        return int(self.motive.stats.frames_sent)
