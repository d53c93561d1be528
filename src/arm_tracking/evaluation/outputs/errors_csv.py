"""``errors.csv``: ``t, joint, ex, ey, ez, e_norm`` — t in seconds on the OptiTrack clock,
errors in metres in the OptiTrack frame, scored samples only, sorted by time then joint."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from arm_tracking.evaluation.outputs.base import FileEntry, TableWriter
from arm_tracking.evaluation.pipeline import EvaluationResult
from arm_tracking.evaluation.textformat import CHUNK_ROWS, Choice, Field, Fixed, iter_rows
from arm_tracking.geometry.vectors import row_norms


class ErrorsCsv(TableWriter):
    name = 'errors.csv'
    description = 'per-sample errors'
    order = 1

    def files(self, result: EvaluationResult) -> list[FileEntry]:
        return [('errors.csv', 't, joint, ex, ey, ez, e_norm; metres, OptiTrack clock and frame')]

    def write(self, result: EvaluationResult, out_dir: Path, folder: Sequence[FileEntry]) -> None:
        write_errors_csv(result, out_dir / 'errors.csv')


WRITER = ErrorsCsv()


def write_errors_csv(result: EvaluationResult, path: Path, chunk_rows: int = CHUNK_ROWS) -> None:
    """Scored samples of every joint, sorted by time then joint order; written in time slices
    (each joint's samples are already in time order), so memory stays bounded."""
    names = list(result.joints)
    joints = [(r.t_s[r.scored], np.flatnonzero(r.scored), r) for r in result.joints.values()]
    t_all = np.concatenate([np.zeros(0), *(t for t, _, _ in joints)])
    edges: NDArray[np.float64] = np.unique(np.r_[np.sort(t_all)[::chunk_rows], np.inf])
    del t_all
    with path.open('wb') as f:
        f.write(b't,joint,ex,ey,ez,e_norm\n')
        for lo, hi in itertools.pairwise(edges):
            t_parts, e_parts = [], []
            for t, scored_rows, r in joints:
                a, b = np.searchsorted(t, [lo, hi])
                rows = scored_rows[a:b]
                t_parts.append(t[a:b])
                e_parts.append(r.estimate_m[rows] - r.reference_m[rows])
            if all(np.array_equal(part, t_parts[0]) for part in t_parts[1:]):
                # the joints of one OptiTrack frame share its stamps: rows interleave as
                # they are (time, then joint order), no sort
                t = np.repeat(t_parts[0], len(joints))
                e = np.stack(e_parts, axis=1).reshape(-1, 3)
                joint = np.tile(np.arange(len(joints), dtype=np.intp), t_parts[0].shape[0])
            else:
                t, e = np.concatenate(t_parts), np.concatenate(e_parts)
                joint = np.concatenate(
                    [np.full(p.shape[0], k, dtype=np.intp) for k, p in enumerate(t_parts)]
                )
                order = np.lexsort((joint, t))
                t, e, joint = t[order], e[order], joint[order]
            fields: list[Field] = [Fixed(t, 6), ',', Choice(joint, names)]
            for c in range(3):
                fields += [',', Fixed(e[:, c], 9)]
            fields += [',', Fixed(row_norms(e), 9)]
            f.writelines(iter_rows(fields, t.shape[0]))
