"""Xbus benchmarks (issue 4), each printed beside a baseline measured in the same run.

1. Decode throughput of a recorded 400 Hz MTi stream (the driver's output configuration:
   packet counter, sample time fine, quaternion, acceleration, rate of turn, status word,
   magnetic field every 4th packet), fed in 4 KiB chunks to ``XbusReader`` (framing, checksum,
   full MTData2 decode) — goal >= 100,000 frames per CPU-second (process time, so other
   processes on a shared machine do not count; best of ``--repeats``). Baseline: a plain
   byte scan for frame boundaries over the same bytes (find ``FA FF``, read the length, jump;
   no checksum, no decode). Also shown: the full path to ``ImuSample`` (``XbusImu``).
2. CPU share of one ``imu_driver`` node (rclpy, real DDS) reading a simulated MTi at 400 Hz
   over a pty and publishing imu/data to one subscriber (as in the live system; imu/data_raw
   and imu/mag have none, so the driver skips them). Simulator and subscriber run in a child
   process so their CPU is not counted; over ``--seconds`` (default 60; goal <= 5 % of one
   core).
   Baseline: a bare pyserial read loop on the same stream for the same time.

    .venv/bin/python bench/xbus.py [--seconds 60] [--skip-cpu]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from _cpu import cpu_over  # bench/ is sys.path[0] when run as a script
from arm_tracking.imu.xbus_imu import XbusImu
from arm_tracking.imu.xbus_reader import XbusReader

GOAL_FRAMES_S = 100_000
GOAL_CPU = 0.05
CHUNK = 4096


def recorded_stream(seconds: float) -> bytes:
    import numpy as np

    from arm_tracking.simulation.imu_reading import ImuReading
    from arm_tracking.simulation.xsens_device import SimulatedXsens

    def source(t_s: float) -> ImuReading:
        return ImuReading(
            np.array([0.0, 0.0, np.sin(0.1 * t_s), np.cos(0.1 * t_s)]),
            np.array([0.1 * np.sin(t_s), 0.0, 9.81]),
            np.array([0.0, 0.0, 0.2]),
            np.array([0.0, 2e-5, -4e-5]),
        )

    return SimulatedXsens(source, rate_hz=400.0).record(seconds)


def byte_scan(data: bytes) -> int:
    """Frame boundaries only: the floor for any reader that looks at every frame."""
    n = 0
    pos = 0
    find = data.find
    while True:
        start = find(b'\xfa\xff', pos)
        if start < 0 or start + 4 > len(data):
            return n
        pos = start + 5 + data[start + 3]
        n += 1


def throughput(fn, chunks: list[bytes]) -> float:
    """Frames per CPU-second of this process (``time.process_time``): on a shared machine
    wall time also counts other processes' turns, CPU time counts only ours."""
    t0 = time.process_time()
    n = fn(chunks)
    return n / (time.process_time() - t0)


def decode_reader(chunks: list[bytes]) -> int:
    reader = XbusReader()
    return sum(len(reader.feed(c)) for c in chunks)


def decode_samples(chunks: list[bytes]) -> int:
    imu = XbusImu()
    return sum(len(imu.feed(c)) for c in chunks)


def scan(chunks: list[bytes]) -> int:
    return byte_scan(b''.join(chunks))  # joining is part of the baseline's work


def bench_decode(repeats: int) -> None:
    data = recorded_stream(50.0)
    chunks = [data[i : i + CHUNK] for i in range(0, len(data), CHUNK)]
    frames = byte_scan(data)
    assert decode_reader(chunks) == frames == 20_000, 'reader and scan disagree'
    best = {'reader': 0.0, 'samples': 0.0, 'scan': 0.0}
    for _ in range(repeats):  # interleaved, so load changes hit all three alike
        for name, fn in (('reader', decode_reader), ('samples', decode_samples), ('scan', scan)):
            best[name] = max(best[name], throughput(fn, chunks))
    reader_rate, sample_rate, scan_rate = best['reader'], best['samples'], best['scan']
    print(
        f'decode a recorded 400 Hz MTi stream ({frames} frames, {len(data) / frames:.1f} B '
        f'each); best of {repeats}, frames per CPU-second'
    )
    print(f'  XbusReader (frame+check+decode): {reader_rate:10,.0f} frames/s  (goal >= 100,000)')
    print(f'  XbusImu (-> ImuSample):          {sample_rate:10,.0f} frames/s')
    print(f'  baseline byte scan (boundaries): {scan_rate:10,.0f} frames/s')
    print(f'  ratio reader / byte scan:        {reader_rate / scan_rate:10.3f}')
    print(f'  goal met: {reader_rate >= GOAL_FRAMES_S}')


def _serve(queue: mp.Queue, stop: mp.synchronize.Event) -> None:
    """Child process: the simulated MTi and a subscriber on imu/data (as arm_kinematics
    would be), so neither is counted in the driver's CPU."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu

    from arm_tracking.simulation.xsens_device import SimulatedXsens

    rclpy.init()
    listener = rclpy.create_node('bench_listener')
    received = [0]

    def count(_msg: Imu) -> None:
        received[0] += 1

    listener.create_subscription(Imu, '/upper_arm/imu/data', count, qos_profile_sensor_data)
    executor = SingleThreadedExecutor()
    executor.add_node(listener)
    with SimulatedXsens(rate_hz=400.0, baud=921600) as device:
        queue.put(device.port)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    queue.put(received[0])
    rclpy.try_shutdown()


def bench_cpu(seconds: float) -> None:
    import rclpy
    import serial
    from rclpy.parameter import Parameter

    from arm_tracking.nodes._runtime import make_executor
    from arm_tracking.nodes.imu_driver import ImuDriverNode

    ctx = mp.get_context('spawn')
    queue: mp.Queue = ctx.Queue()
    stop = ctx.Event()
    server = ctx.Process(target=_serve, args=(queue, stop), daemon=True)
    server.start()
    try:
        port = queue.get(timeout=30.0)
        rclpy.init()
        params = [Parameter('port', value=port), Parameter('baud', value=921600)]
        node = ImuDriverNode(namespace='upper_arm', parameter_overrides=params)
        executor = make_executor()  # what run_node uses
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        time.sleep(3.0)  # configuration, clock filter warm-up
        samples0 = node.link.samples
        cpu, wall = cpu_over(seconds)
        samples = node.link.samples - samples0
        stats = node.link.stats()
        node.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()

        # baseline: read the same stream (the device keeps measuring) and do nothing with it
        stream = serial.Serial(port, 921600, timeout=0.05)
        done = threading.Event()
        received = [0]

        def read_loop() -> None:
            while not done.is_set():
                received[0] += len(stream.read(max(1, stream.in_waiting)))

        reader = threading.Thread(target=read_loop, daemon=True)
        reader.start()
        time.sleep(1.0)
        bytes0 = received[0]
        base_cpu, base_wall = cpu_over(seconds)
        base_bytes = received[0] - bytes0
        done.set()
        reader.join()
        stream.close()
    finally:
        stop.set()
        delivered = queue.get(timeout=10.0)
        server.join(timeout=5.0)
    share = cpu / wall
    base_share = base_cpu / base_wall
    print(
        f'CPU of one imu_driver node at 400 Hz over {wall:.1f} s ({samples / wall:.1f} samples/s,'
    )
    print(f'  drops {stats["dropped_samples"]}, checksum errors {stats["checksum_errors"]},')
    print(f'  imu/data delivered to a subscriber in another process: {delivered})')
    print(f'  imu_driver node:          {100 * share:6.2f} % of one core  (goal <= 5 %)')
    print(
        f'  baseline bare read loop:  {100 * base_share:6.2f} % of one core '
        f'({base_bytes / base_wall:,.0f} B/s)'
    )
    print(f'  ratio node / baseline:    {share / base_share:6.2f}')
    print(f'  goal met: {share <= GOAL_CPU}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='CPU measurement window')
    parser.add_argument('--repeats', type=int, default=9, help='decode repetitions (best kept)')
    parser.add_argument('--skip-cpu', action='store_true', help='only the decode benchmark')
    args = parser.parse_args()
    bench_decode(args.repeats)
    if not args.skip_cpu:
        bench_cpu(args.seconds)


if __name__ == '__main__':
    main()
