"""The results folder (docs/architecture.md §5), one writer per module (``WRITER = ...``):
``metrics.json``, ``errors.csv``, ``tum/``, the figures (``plots``) and ``report.md``."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

from arm_tracking.evaluation.outputs.base import FileEntry, OutputWriter
from arm_tracking.evaluation.pipeline import EvaluationResult
from arm_tracking.registry import Registry

OUTPUT_WRITERS: Registry[OutputWriter] = Registry(
    __name__, 'WRITER', OutputWriter, 'output writer'
)


# How long the figures' child may take: to draw (generous: hours of data), to send it the
# result, and to end once told to (then it is terminated, then killed).
DRAW_TIMEOUT_S = 600.0
SEND_TIMEOUT_S = 60.0
END_TIMEOUT_S = 5.0


class ForkedWriters:
    """The figure writers in a forked child process, started before the result exists: it
    imports what they need (matplotlib) while this process reads the bag and aligns, then
    draws while this one writes the tables (both CPU bound: a second core shortens the wait).

    Only for single-threaded callers such as the command line: forking a process with running
    threads (a ROS node) is unsafe. :meth:`start` gives None where fork is unavailable. The
    child never outlives an error: every wait on it has a timeout, after which it is
    terminated (:meth:`cancel`), so a child stuck anywhere cannot hang this process.
    """

    def __init__(self, process: Any, connection: Any, writers: list[OutputWriter]) -> None:
        self._process = process
        self._connection = connection
        self.writers = writers

    @staticmethod
    def start() -> ForkedWriters | None:
        import multiprocessing

        if 'fork' not in multiprocessing.get_all_start_methods():
            return None
        writers = [w for w in OUTPUT_WRITERS.values() if w.is_plot]
        context = multiprocessing.get_context('fork')
        receive, send = context.Pipe(duplex=False)
        process = context.Process(target=_serve, args=(receive, writers), daemon=True)
        process.start()
        receive.close()
        return ForkedWriters(process, send, writers)

    def write(self, result: EvaluationResult, out_dir: Path, folder: list[FileEntry]) -> None:
        """Sends the job; OSError when the child does not take it (ended, or stuck: a large
        result blocks in the pipe until the child reads it, so the send has a deadline)."""
        import threading

        job = ([w.shrink(result) for w in self.writers], out_dir, folder)
        failure: list[BaseException] = []

        def send() -> None:
            try:
                self._connection.send(job)
            except Exception as exc:  # BrokenPipeError: the child has ended
                failure.append(exc)

        sender = threading.Thread(target=send, name='figures-send', daemon=True)
        sender.start()
        sender.join(SEND_TIMEOUT_S)
        if sender.is_alive() or failure:
            # the pipe may be full: no stop message; the child's end unblocks the send
            self._process.terminate()
            sender.join(END_TIMEOUT_S)
            self._end()
            why = failure[0] if failure else f'not taken within {SEND_TIMEOUT_S:g} s'
            raise OSError(f'{out_dir}: the figures child process failed ({why})')
        self._connection.close()

    def join(self, what: Path) -> None:
        self._process.join(DRAW_TIMEOUT_S)
        if self._process.is_alive():
            self.cancel()
            raise OSError(f'{what}: drawing the figures took longer than {DRAW_TIMEOUT_S:g} s')
        if self._process.exitcode != 0:
            raise OSError(f'{what}: drawing the figures failed in the child process')

    def cancel(self) -> None:
        """No result to draw (the evaluation failed): the child ends without writing, or is
        terminated (then killed) when it does not end in time. Idempotent."""
        if not self._connection.closed:
            with contextlib.suppress(OSError, ValueError):
                self._connection.send(None)  # nothing sent before it: never blocks
        self._end()

    def _end(self) -> None:
        """Close the pipe; the child gets END_TIMEOUT_S to end, then is terminated, killed."""
        with contextlib.suppress(OSError):
            self._connection.close()
        self._process.join(END_TIMEOUT_S)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(END_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(END_TIMEOUT_S)


def _serve(connection: Any, writers: list[OutputWriter]) -> None:
    import gc

    # a short-lived child: the cycle collector would only walk the parent's objects and
    # matplotlib's (~5 % of the child's time); its memory is returned when it ends
    gc.disable()
    for writer in writers:
        writer.prepare()
    job = connection.recv()
    if job is not None:
        results, out_dir, folder = job
        for writer, result in zip(writers, results, strict=True):
            writer.write(result, out_dir, folder)


def write_results(
    result: EvaluationResult,
    out_dir: Path,
    plots: bool = True,
    parallel: bool = False,
    forked: ForkedWriters | None = None,
) -> Path:
    """Write the whole results folder and return its path.

    ``parallel``: draw the figures in a forked child (:class:`ForkedWriters`; started here
    unless ``forked`` is one started earlier). Single-threaded callers only.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    writers = [w for w in OUTPUT_WRITERS.values() if plots or not w.is_plot]
    folder = [entry for w in writers for entry in w.files(result)]
    if plots and parallel and forked is None:
        forked = ForkedWriters.start()
    if not plots and forked is not None:
        forked.cancel()
        forked = None
    try:
        if forked is not None:
            forked.write(result, out_dir, folder)
        _write_all(
            [w for w in writers if forked is None or w not in forked.writers],
            result,
            out_dir,
            folder,
        )
        if forked is not None:
            forked.join(out_dir)
    finally:
        if forked is not None:
            forked.cancel()  # reaped on every path (a no-op once it has ended)
    return out_dir


def _write_all(
    writers: list[OutputWriter], result: EvaluationResult, out_dir: Path, folder: list[FileEntry]
) -> None:
    for writer in writers:
        writer.write(result, out_dir, folder)


__all__ = ['OUTPUT_WRITERS', 'FileEntry', 'ForkedWriters', 'OutputWriter', 'write_results']
