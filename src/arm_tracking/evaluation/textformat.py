"""Vectorised fixed-point text formatting of numeric tables (CSV, TUM) with numpy.

``'%.9f' % value`` costs a Python call per value; a 10-minute session has millions of them.
Here every field of every row is built as digit bytes in one (rows, width) array with numpy
integer arithmetic, and the unused leading positions are dropped by a mask, so the output is the
same text as ``'%.{d}f'`` (to the last digit, up to rounding of ``value * 10**d``) at a small
fraction of the cost.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_ZERO = ord('0')


@dataclass(frozen=True)
class Fixed:
    """A float column written with ``decimals`` digits after the point (like ``%.{d}f``)."""

    values: FloatArray
    decimals: int


@dataclass(frozen=True)
class Choice:
    """A text column picked per row from a small vocabulary (e.g. joint names)."""

    index: NDArray[np.intp]
    words: Sequence[str]


Field = Fixed | Choice | str  # a str is a literal written on every row


def _fixed(column: Fixed) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    d = column.decimals
    values = np.asarray(column.values, dtype=np.float64)
    absolute = np.abs(values)
    # whole and fractional parts apart: exact for large values (stamps in seconds since 1970)
    whole_f = np.floor(absolute)
    fraction = np.rint((absolute - whole_f) * 10.0**d).astype(np.int64)
    whole = whole_f.astype(np.int64)
    carry = fraction >= 10**d
    whole += carry
    fraction -= carry * 10**d
    negative = (values < 0) & ((whole > 0) | (fraction > 0))  # no "-0.000"
    top = int(whole.max()) if whole.shape[0] else 0
    k = max(1, len(str(top)))
    n = whole.shape[0]
    chars = np.zeros((n, 1 + k + 1 + d), dtype=np.uint8)
    keep = np.ones(chars.shape, dtype=bool)
    chars[:, 0] = ord('-')
    keep[:, 0] = negative
    digits_needed = np.ones(n, dtype=np.int64)
    for i in range(1, k):
        digits_needed += whole >= 10**i
    for i in range(k):  # slot 1 + i holds the digit of 10**(k - 1 - i)
        power = k - 1 - i
        chars[:, 1 + i] = _ZERO + (whole // 10**power) % 10
        keep[:, 1 + i] = power < digits_needed
    if d:
        chars[:, 1 + k] = ord('.')
        for i in range(d):
            chars[:, 2 + k + i] = _ZERO + (fraction // 10 ** (d - 1 - i)) % 10
    else:
        keep[:, 1 + k] = False
    return chars, keep


def _choice(column: Choice, n: int) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    encoded = [w.encode('utf-8') for w in column.words]
    width = max((len(w) for w in encoded), default=0)
    table = np.zeros((len(encoded), width), dtype=np.uint8)
    lengths = np.zeros(len(encoded), dtype=np.int64)
    for i, w in enumerate(encoded):
        table[i, : len(w)] = np.frombuffer(w, dtype=np.uint8)
        lengths[i] = len(w)
    index = np.asarray(column.index, dtype=np.intp)
    keep = np.arange(width)[None, :] < lengths[index][:, None]
    return table[index], keep


def format_rows(fields: Sequence[Field], rows: int, chunk_rows: int = 50_000) -> bytes:
    """Text of ``rows`` rows, each the concatenation of the fields, ending with a newline."""
    return b''.join(iter_rows(fields, rows, chunk_rows))


def iter_rows(fields: Sequence[Field], rows: int, chunk_rows: int = 50_000) -> Iterator[bytes]:
    """``format_rows`` in pieces of ``chunk_rows`` rows (for writing long tables to a file)."""
    for start in range(0, rows, chunk_rows):
        stop = min(rows, start + chunk_rows)
        n = stop - start
        parts: list[NDArray[np.uint8]] = []
        masks: list[NDArray[np.bool_]] = []
        for f in (*fields, '\n'):
            if isinstance(f, str):
                literal = np.frombuffer(f.encode('utf-8'), dtype=np.uint8)
                parts.append(np.broadcast_to(literal, (n, literal.shape[0])))
                masks.append(np.ones((n, literal.shape[0]), dtype=bool))
            elif isinstance(f, Fixed):
                c, m = _fixed(Fixed(f.values[start:stop], f.decimals))
                parts.append(c)
                masks.append(m)
            else:
                c, m = _choice(Choice(f.index[start:stop], f.words), n)
                parts.append(c)
                masks.append(m)
        chars = np.hstack(parts)
        keep = np.hstack(masks)
        yield chars[keep].tobytes()
