"""The ``arm-tracking`` command (docs/architecture.md §6); also ``ros2 run arm_tracking``."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

# Before numpy loads: the commands multiply (n, 3) by 3x3 matrices, where OpenBLAS's threads
# only contend (55 ms instead of 1 ms per product on a loaded 2-core machine, and that CPU
# time again in spinning); a user's own setting wins.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

# glibc's allocator tunables (mallopt(3)): the mmap threshold at its maximum and a trim
# threshold large enough that the many 1-30 MB arrays of a session are reused, not unmapped
# and faulted in again (100k page faults and 0.15 s of system time per 10-minute evaluation;
# the peak memory is the same). A user's MALLOC_* environment wins; elsewhere a no-op.
MALLOC_MMAP_THRESHOLD_BYTES = 32 << 20
MALLOC_TRIM_THRESHOLD_BYTES = 256 << 20


def tune_allocator() -> bool:
    """Sets the two tunables where the C library has glibc's mallopt; True when set."""
    if any(k in os.environ for k in ('MALLOC_MMAP_THRESHOLD_', 'MALLOC_TRIM_THRESHOLD_')):
        return False
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc (macOS has no mallopt)
        return False
    m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
    return bool(
        mallopt(m_mmap_threshold, MALLOC_MMAP_THRESHOLD_BYTES)
        and mallopt(m_trim_threshold, MALLOC_TRIM_THRESHOLD_BYTES)
    )


# name -> (module under arm_tracking.commands, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    'demo': ('demo', 'run the whole system on simulated hardware and print the evaluation'),
    'evaluate': ('evaluate', 'evaluate a rosbag2 session against OptiTrack'),
    'simulate': ('simulate', 'write a simulated session as a rosbag2 with its ground truth'),
    'natnet-decode': ('natnet_decode', 'decode raw NatNet packets or a pcap/pcapng capture'),
    'xbus-decode': ('xbus_decode', 'decode a raw Xsens Xbus byte stream'),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``only``, just that command's module is imported (the others would
    cost a second of start-up: the simulation pulls in scipy.spatial)."""
    parser = argparse.ArgumentParser(prog='arm-tracking', description=__doc__)
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name, (module_name, help_text) in COMMANDS.items():
        if only is not None and name != only:
            sub.add_parser(name, help=help_text)
            continue
        module = importlib.import_module(f'arm_tracking.commands.{module_name}')
        command_parser = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(command_parser)
        command_parser.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    tune_allocator()
    words = list(sys.argv[1:] if argv is None else argv)
    chosen = next((w for w in words if not w.startswith('-')), '')
    args = build_parser(only=chosen).parse_args(words)
    try:
        return int(args._run(args))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0


def run_program() -> NoReturn:
    """The program (console script, ``python -m``): ``main``, then the exit. When nothing that
    needs the interpreter's teardown is left (no rclpy, no other thread; every file of the
    command closed), the process ends at once: tearing down ~600 modules object by object
    costs ~0.05 s, 3 % of a 10-minute evaluation, for memory the system frees anyway."""
    import contextlib
    import threading

    code = main()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(BrokenPipeError, ValueError):  # a closed reader or stream
            stream.flush()
    if 'rclpy' in sys.modules or threading.active_count() > 1:
        sys.exit(code)
    os._exit(code)


if __name__ == '__main__':
    run_program()
