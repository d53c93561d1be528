"""Offline evaluation speed and memory (issues 6, 15 and 16), on the kinds of session a user has.

- raw IMU: three IMUs at 400 Hz raw ``/<segment>/imu/data`` and three OptiTrack rigid bodies at
  240 Hz (``arm-tracking simulate``); the evaluation runs the kinematics offline.
- fused: the same session as a device without orientation output records it (``simulate
  --raw``: ``/<segment>/imu/data_raw`` at 400 Hz, ``imu/mag`` at 100 Hz); the evaluation fuses
  them (``orientation_source: vqf_9d``, one compiled VQF pass per sensor and a warm start),
  then runs the kinematics offline: the raw IMU kind with the fusion in the path.
- poses only: the same session as ``arm_kinematics`` records it, three ``/arm/<joint>/pose`` at
  400 Hz (the offline kinematics of the raw session, written as PoseStamped) beside the same
  OptiTrack topics: 1.15 M messages in 10 minutes.

For each kind it measures in one run, interleaved, best of ``--repeat``:

  (a) rosbags: read every message raw, no deserialisation          (the floor)
  (b) rosbags: read and deserialise every message                   (one object per message)
  (c) ``arm-tracking evaluate BAG`` end to end, as a subprocess      (reading, kinematics,
      alignment, metrics, errors.csv, tum/, plots, report: everything a user waits for)

and prints (c)/(a) in wall and in CPU time (goals: poses only <= 1.5 wall and <= 2.0 CPU, raw
IMU and fused <= 2.0 wall) and (b)/(c) (goal >= 3). With ``--hours H`` (default 1) it also
writes an H-hour raw session and reports the peak memory of ``arm-tracking evaluate`` on it
(goal <= 1 GB): the sum over the command and the helpers it forks, sampled from /proc.

    .venv/bin/python bench/evaluate.py [--minutes 10] [--hours 1] [--repeat 5] [--storage sqlite3]
        [--kinds raw,poses,fused]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, '-m', 'arm_tracking.cli']
# The command as installed runs from compiled bytecode (pip and colcon write the .pyc files):
# a PYTHONDONTWRITEBYTECODE in the caller's environment would add ~0.1 s of compiling the
# package's sources to every run, a cost no installed user pays.
COMMAND_ENV = {k: v for k, v in os.environ.items() if k != 'PYTHONDONTWRITEBYTECODE'}


def simulate(bag: Path, duration_s: float, storage: str, raw: bool = False) -> None:
    t = time.perf_counter()
    options = ['--raw', '--mag-rate', '100'] if raw else []
    subprocess.run(
        [
            *CLI,
            'simulate',
            '--out',
            str(bag),
            '--duration',
            str(duration_s),
            '--storage',
            storage,
            *options,
        ],
        check=True,
        stdout=subprocess.DEVNULL,
        cwd=ROOT,
    )
    print(f'simulated {duration_s:g} s session in {time.perf_counter() - t:.1f} s: {bag}')


def poses_only(raw_bag: Path, bag: Path, storage: str) -> None:
    """The raw session as the live system records it: the offline kinematics' joint positions
    as ``/arm/<joint>/pose`` (arm_base, identity orientation) at the IMU stamps, and the
    OptiTrack topics as they are."""
    import numpy as np

    from arm_tracking.bagio import PoseSeries, read_bag, write_bag
    from arm_tracking.evaluation.config import EvaluationConfig
    from arm_tracking.kinematics.offline import imu_joint_tracks
    from arm_tracking.vocabulary import JOINTS, SEGMENTS

    t = time.perf_counter()
    series = read_bag(raw_bag)
    config = EvaluationConfig()
    imu = {s: series[topic] for s, topic in config.kinematics.imu_topics.items() if s in SEGMENTS}
    tracks, *_ = imu_joint_tracks(imu, config, list(JOINTS))
    out: dict[str, Any] = {}
    for joint, track in tracks.items():
        n = len(track)
        stamps = np.rint(track.t_s * 1e9).astype(np.int64)
        identity = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        out[f'/arm/{joint}/pose'] = PoseSeries(stamps, 'arm_base', track.position_m, identity)
    out.update({k: v for k, v in series.items() if k.startswith('/optitrack/')})
    write_bag(bag, out, storage=storage)
    print(f'wrote the poses-only session in {time.perf_counter() - t:.1f} s: {bag}')


Timing = tuple[float, float]  # (wall s, CPU s: user + system)


def raw_read(bag: Path) -> tuple[Timing, int]:
    from rosbags.rosbag2 import Reader

    t, cpu = time.perf_counter(), time.process_time()
    count = size = 0
    with Reader(bag) as reader:
        for _, _, raw in reader.messages():
            count += 1
            size += len(raw)
    return (time.perf_counter() - t, time.process_time() - cpu), count


def deserialise_read(bag: Path) -> tuple[Timing, int]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t, cpu = time.perf_counter(), time.process_time()
    count = 0
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            store.deserialize_cdr(raw, connection.msgtype)
            count += 1
    return (time.perf_counter() - t, time.process_time() - cpu), count


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def fused_config(path: Path) -> Path:
    """The package's evaluate.yaml with the raw topics fused (vqf_9d with imu/mag)."""
    import yaml

    from arm_tracking.evaluation.config import default_config_path

    config = yaml.safe_load(default_config_path().read_text())
    kinematics = config['kinematics']
    kinematics['imu_topics'] = {s: f'/{s}/imu/data_raw' for s in kinematics['imu_topics']}
    kinematics['orientation_source'] = 'vqf_9d'
    path.write_text(yaml.safe_dump(config))
    return path


def evaluate(bag: Path, out: Path, config: Path | None = None) -> Timing:
    """Wall and CPU time (the process and its joined children) of the command, end to end."""
    t, cpu = time.perf_counter(), _children_cpu_s()
    options = [] if config is None else ['--config', str(config)]
    subprocess.run(
        [*CLI, 'evaluate', str(bag), '--out', str(out), '--quiet', '--force', *options],
        check=True,
        stdout=subprocess.DEVNULL,
        cwd=ROOT,
        env=COMMAND_ENV,
    )
    return time.perf_counter() - t, _children_cpu_s() - cpu


def _tree_pss_kb(pid: int) -> int:
    """Memory (KiB) of a process and all its descendants, from /proc: proportional set size,
    so the pages a forked child still shares with its parent count once."""
    total, stack = 0, [pid]
    while stack:
        p = stack.pop()
        try:
            rollup = Path(f'/proc/{p}/smaps_rollup').read_text()
            total += int(next(x for x in rollup.splitlines() if x.startswith('Pss:')).split()[1])
            for task in Path(f'/proc/{p}/task').iterdir():
                stack += [int(c) for c in (task / 'children').read_text().split()]
        except (OSError, StopIteration, ValueError):
            continue  # the process ended meanwhile
    return total


def peak_memory_mb(bag: Path, out: Path) -> tuple[float, float]:
    """Peak memory (MB) of ``arm-tracking evaluate``: (the whole process tree, its forked
    readers and plotter included, sampled every 10 ms; the largest single process's resident
    size, from getrusage)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    process = subprocess.Popen(
        [*CLI, 'evaluate', str(bag), '--out', str(out), '--quiet', '--force'],
        stdout=subprocess.DEVNULL,
        cwd=ROOT,
        env=COMMAND_ENV,
    )
    peak_kb = 0
    while process.poll() is None:
        peak_kb = max(peak_kb, _tree_pss_kb(process.pid))
        time.sleep(0.01)
    if process.returncode != 0:
        raise subprocess.CalledProcessError(process.returncode, process.args)
    single_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if single_kb <= before:
        single_kb = peak_kb  # an earlier child was larger: getrusage cannot tell
    return peak_kb / 1024.0, single_kb / 1024.0  # KiB on Linux


GOALS = {
    'poses': {'wall': 1.5, 'CPU': 2.0},
    'raw': {'wall': 2.0, 'CPU': None},
    'fused': {'wall': 2.0, 'CPU': None},
}
LABELS = {
    'a': 'rosbags raw read, no deserialisation',
    'b': 'rosbags read + deserialise',
    'c': 'arm-tracking evaluate, end to end',
}


def measure(
    bag: Path, work: Path, repeat: int, kind: str, config: Path | None = None
) -> dict[str, Timing]:
    """Interleaved repeats of (a), (b), (c); the best of each (the machine is shared and noisy;
    CPU time, printed beside wall time, is the steadier measure on a loaded machine)."""
    runs: dict[str, list[Timing]] = {'a': [], 'b': [], 'c': []}
    count = 0
    for k in range(repeat):
        a, count = raw_read(bag)
        b, _ = deserialise_read(bag)
        c = evaluate(bag, work / f'results_{kind}_{k}', config)
        for key, value in zip('abc', (a, b, c), strict=True):
            runs[key].append(value)
        print(
            f'  run {k + 1}: wall/CPU (a) {a[0]:.2f}/{a[1]:.2f} s  (b) {b[0]:.2f}/{b[1]:.2f} s  '
            f'(c) {c[0]:.2f}/{c[1]:.2f} s'
        )
    best = {k: (min(v[0] for v in runs[k]), min(v[1] for v in runs[k])) for k in runs}
    print(f'{kind} session, {count} messages (best of runs):')
    for key, label in LABELS.items():
        print(f'  ({key}) {label:<38}: wall {best[key][0]:7.2f} s   CPU {best[key][1]:7.2f} s')
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--minutes', type=float, default=10.0, help='speed session length')
    parser.add_argument('--hours', type=float, default=1.0, help='memory session (0: skip)')
    parser.add_argument('--repeat', type=int, default=5, help='runs per figure (best counts)')
    parser.add_argument('--storage', choices=('sqlite3', 'mcap'), default='sqlite3')
    parser.add_argument(
        '--kinds', default='poses,raw,fused', help='session kinds: poses, raw, fused'
    )
    parser.add_argument('--workdir', type=Path, default=None, help='keep bags and results here')
    args = parser.parse_args()

    work = args.workdir or Path(tempfile.mkdtemp(prefix='bench_evaluate_'))
    work.mkdir(parents=True, exist_ok=True)
    raw_bag = work / f'session_{args.minutes:g}min_{args.storage}'
    if not raw_bag.exists():
        simulate(raw_bag, args.minutes * 60.0, args.storage)
    kinds = [k.strip() for k in args.kinds.split(',') if k.strip()]
    bags = {
        'raw': raw_bag,
        'poses': work / f'session_{args.minutes:g}min_poses_{args.storage}',
        'fused': work / f'session_{args.minutes:g}min_data_raw_{args.storage}',
    }
    if 'poses' in kinds and not bags['poses'].exists():
        poses_only(raw_bag, bags['poses'], args.storage)
    if 'fused' in kinds and not bags['fused'].exists():
        simulate(bags['fused'], args.minutes * 60.0, args.storage, raw=True)
    configs = {'fused': fused_config(work / 'fused.yaml')}

    ratios = {}
    for kind in kinds:
        best = measure(bags[kind], work, args.repeat, kind, configs.get(kind))
        ratios[kind] = best
    print(f'{args.minutes:g}-minute sessions, {args.storage}: (c)/(a), best of {args.repeat}')
    for kind, best in ratios.items():
        for i, name in enumerate(('wall', 'CPU')):
            goal = GOALS[kind][name]
            print(
                f'  {kind:>5} {name:>4}: (c)/(a) = {best["c"][i] / best["a"][i]:.2f}'
                + (f' (goal <= {goal})' if goal is not None else '')
                + f'   (b)/(c) = {best["b"][i] / best["c"][i]:.2f} (goal >= 3)'
            )

    if args.hours > 0:
        long_bag = work / f'session_{args.hours:g}h_{args.storage}'
        if not long_bag.exists():
            simulate(long_bag, args.hours * 3600.0, args.storage)
        tree, single = peak_memory_mb(long_bag, work / 'results_long')
        print(
            f'{args.hours:g}-hour session: peak memory of arm-tracking evaluate {tree:.0f} MB, '
            f'all its processes together (goal <= 1024 MB); largest single process {single:.0f} MB'
        )
    print(f'bags and results in {work}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
