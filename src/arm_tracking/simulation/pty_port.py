"""A pseudo-terminal pair that looks like a serial device node which can be unplugged.

The device side keeps the master end; the driver opens the slave through a stable symlink (as
udev's /dev/serial/by-id links do), so unplugging (closing the pair, removing the link) and
replugging (a new pair behind the same link) look to the driver exactly like a USB device that
disappears and comes back.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import tty
from pathlib import Path


class PtyPort:
    """Owns one pty pair at a time and the symlink ``path`` pointing at its slave."""

    def __init__(self, name: str = 'ttySIM') -> None:
        self._dir = Path(tempfile.mkdtemp(prefix='arm_tracking_pty_'))
        self.path = str(self._dir / name)
        self.master_fd: int | None = None
        self._slave_fd: int | None = None

    @property
    def is_open(self) -> bool:
        return self.master_fd is not None

    def open(self) -> int:
        """Plug in: a fresh pair in raw mode, linked at ``path``. Returns the master fd."""
        self.close()
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line editing, no CR/LF mapping: binary clean
        tty.setraw(master)
        os.set_blocking(master, False)
        link = Path(self.path)
        tmp = link.with_suffix('.new')
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(os.ttyname(slave))
        tmp.replace(link)
        # Holding the slave open keeps the master usable while no driver has it open.
        self.master_fd, self._slave_fd = master, slave
        return master

    def close(self) -> None:
        """Unplug: remove the link and close both ends (the driver's reads then fail)."""
        with contextlib.suppress(FileNotFoundError):
            Path(self.path).unlink()
        for fd in (self.master_fd, self._slave_fd):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master_fd = self._slave_fd = None

    def remove(self) -> None:
        self.close()
        shutil.rmtree(self._dir, ignore_errors=True)
