"""The sqlite3 fast path: the messages of many topics in one pass over a bag's ``.db3`` files,
fetching only the bytes each decoder needs.

rosbag2's sqlite3 storage keeps every message as a row ``messages(id, topic_id, timestamp,
data)``. Handing each row to Python costs about as much as decoding it, so one query per block
of rowids asks SQLite itself to concatenate, per topic, the byte pieces of the messages the
topic's decoder needs (its :class:`~arm_tracking.cdr.RecordLayout`: the header and the kept
float64 columns, via ``substr``), and to name the topics of messages that do not have their
layout's size (a block of whole messages with one of another size usually misaligns and then fails
:func:`~arm_tracking.cdr.decode_records`' checks of every message's fixed fields, but an empty
message, or two in one row, would keep it aligned: so the sizes are checked, not inferred).
(Cutting pieces out costs SQLite a function call per row: it pays where it saves half the bytes
or more, e.g. Imu without its covariances, not for a PoseStamped.) A topic's block arrives as one
``bytes`` object that numpy decodes at once; a block with
an odd message (another frame_id length, a layout the decoder rejects) is fetched again whole,
row by row, and decoded message by message. Topics without a fixed layout (MarkerArray) are
fetched row by row. A rowid range is scanned in ascending rowid order, which is the bag's
storage order, so every topic's messages keep that order.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable, Mapping
from pathlib import Path

from arm_tracking.bagio.decoders import TopicDecoder, add_timed

CHUNK_ROWS = 32768  # rows per query: each topic's block stays in the caches
TimeRange = tuple[int | None, int | None]


class SqliteReadError(ValueError):
    """A .db3 file SQLite cannot read (the message names the file)."""


def read_sqlite(
    db_files: list[Path],
    decoders: Mapping[str, TopicDecoder],
    total: int,
    progress: Callable[[int, int], None] | None,
    time_range: TimeRange = (None, None),
) -> int:
    """Feeds every message of the decoders' topics to them; returns the number read."""
    done = 0
    for db in db_files:
        con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
        con.text_factory = bytes  # concatenated blobs come back as their bytes
        try:
            done = _read_file(
                con,
                decoders=decoders,
                done=done,
                total=total,
                progress=progress,
                time_range=time_range,
            )
        except sqlite3.Error as exc:
            raise SqliteReadError(f'{db}: cannot read messages ({exc})') from exc
        finally:
            con.close()
    return done


def _read_file(
    con: sqlite3.Connection,
    *,
    decoders: Mapping[str, TopicDecoder],
    done: int,
    total: int,
    progress: Callable[[int, int], None] | None,
    time_range: TimeRange,
) -> int:
    ids = {
        int(i): name.decode('utf-8')
        for i, name in con.execute('SELECT id, name FROM topics')
        if name.decode('utf-8') in decoders
    }
    lo, hi = con.execute('SELECT min(id), max(id) FROM messages').fetchone()
    if not ids or lo is None:
        return done
    # '+timestamp': a time range must not make SQLite walk the timestamp index instead of rowids
    time_sql, time_args = '', []
    for op, value in (('>=', time_range[0]), ('<', time_range[1])):
        if value is not None:
            time_sql += f' AND +timestamp {op} ?'
            time_args.append(int(value))
    layouts = {}
    for i, name in ids.items():
        first = con.execute(
            'SELECT data FROM messages WHERE topic_id = ? LIMIT 1', (i,)
        ).fetchone()
        layout = decoders[name].layout(first[0]) if first is not None else None
        if layout is not None:
            layouts[i] = layout
    columns = []
    for i, layout in layouts.items():
        expr = 'data'
        if layout.worth_pieces:
            expr = ' || '.join(f'substr(data, {a + 1}, {b - a})' for a, b in layout.pieces())
        columns.append(f"group_concat({expr}, x'') FILTER (WHERE topic_id = {i})")
    # Messages of another size are found apart: their pieces would still fit, and even whole
    # ones can keep the block aligned (an empty message, or two in one row). One column lists
    # the topics of such messages (one CASE per row, not a count per topic: ~10 % of the query).
    sizes = {layout.size for layout in layouts.values()}
    expected = (  # one size for all (poses of one frame_id length): no CASE per row
        str(next(iter(sizes)))
        if len(sizes) == 1
        else 'CASE topic_id '
        + ' '.join(f'WHEN {i} THEN {layout.size}' for i, layout in layouts.items())
        + ' END'
    )
    columns.append(f'group_concat(topic_id) FILTER (WHERE length(data) <> {expected})')
    blocks_sql = f'SELECT {", ".join(columns)} FROM messages WHERE id >= ? AND id < ?{time_sql}'
    one_topic_sql = (
        f'SELECT timestamp, data FROM messages WHERE topic_id = ? AND id >= ? AND id < ?{time_sql}'
    )
    others = [i for i in ids if i not in layouts]
    marks = ','.join('?' * len(others))
    rows_sql = (
        f'SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({marks}) '
        f'AND id >= ? AND id < ?{time_sql}'
    )
    for start in range(int(lo), int(hi) + 1, CHUNK_ROWS):
        rowids = [start, start + CHUNK_ROWS]
        if layouts:
            *blocks, odd_ids = con.execute(blocks_sql, [*rowids, *time_args]).fetchone()
            odd = set() if odd_ids is None else {int(x) for x in odd_ids.split(b',')}
            for (i, layout), block in zip(layouts.items(), blocks, strict=True):
                if block is None:
                    continue
                decoder = decoders[ids[i]]
                if i not in odd and decoder.add_records(block, layout):
                    done += len(block) // layout.fetched_size()
                    continue
                rows = con.execute(one_topic_sql, [i, *rowids, *time_args]).fetchall()
                add_timed(decoder, [r[1] for r in rows], [r[0] for r in rows])
                done += len(rows)
        if others:
            routed: dict[int, tuple[list[bytes], list[int]]] = {i: ([], []) for i in others}
            for topic_id, stamp, data in con.execute(rows_sql, [*others, *rowids, *time_args]):
                payloads, times = routed[int(topic_id)]
                payloads.append(data)
                times.append(stamp)
            for i, (payloads, times) in routed.items():
                add_timed(decoders[ids[i]], payloads, times)
                done += len(payloads)
        if progress is not None:
            progress(done, total)
    return done
