"""The ``arm-tracking`` entry point's process settings (src/arm_tracking/cli.py)."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from arm_tracking import cli

GLIBC = platform.libc_ver()[0] == 'glibc'


@pytest.mark.skipif(not GLIBC, reason='mallopt is glibc only')
def test_allocator_tunables_are_set_in_a_fresh_process() -> None:
    """In a child (this process's allocator stays as it is): mallopt accepts both values."""
    code = 'from arm_tracking.cli import tune_allocator; print(tune_allocator())'
    env = {k: v for k, v in os.environ.items() if not k.startswith('MALLOC_')}
    out = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == 'True'


def test_a_users_malloc_environment_wins(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('MALLOC_TRIM_THRESHOLD_', '131072')
    assert cli.tune_allocator() is False


def test_openblas_runs_single_threaded_unless_the_user_says_otherwise() -> None:
    code = 'import os, arm_tracking.cli; print(os.environ["OPENBLAS_NUM_THREADS"])'
    for given, expected in ((None, '1'), ('4', '4')):
        env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
        if given is not None:
            env['OPENBLAS_NUM_THREADS'] = given
        out = subprocess.run(
            [sys.executable, '-c', code], capture_output=True, text=True, check=True, env=env
        )
        assert out.stdout.strip() == expected


def test_the_program_exits_with_the_commands_code_and_all_its_output(
    tmp_path, fixtures_dir
) -> None:
    """``run_program`` ends the process without the interpreter's teardown: every line must
    still reach a pipe (hundreds of kB, beyond any buffer) and the code must be the command's."""
    import json

    frames = (fixtures_dir / 'xsens' / 'einride-xsens-go' / '1' / 'output.bin').read_bytes()
    path = tmp_path / 'long.bin'
    path.write_bytes(frames * 40)  # 4000 messages
    done = subprocess.run(
        [sys.executable, '-m', 'arm_tracking.cli', 'xbus-decode', str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(done.stdout) > 256_000 and len(lines) == 4001
    assert json.loads(lines[-1])['summary']['messages'] == 4000
    missing = subprocess.run(
        [sys.executable, '-m', 'arm_tracking.cli', 'xbus-decode', str(tmp_path / 'nope.bin')],
        capture_output=True,
        text=True,
        check=False,
    )
    assert missing.returncode == 2 and 'nope.bin' in missing.stderr
