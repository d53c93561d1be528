"""Vectorised fixed-point text formatting of numeric tables (CSV, TUM) with numpy.

``'%.9f' % value`` costs a Python call per value; a 10-minute session has millions of them.
Here every field of every row is built as digit bytes in one (rows, width) array with numpy
integer arithmetic, and the unused leading positions are dropped (marked with a NUL byte, then
removed from the piece's bytes at once), so the output is the same text as ``'%.{d}f'`` (to the
last digit, up to rounding of ``value * 10**d``) at a small fraction of the cost.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
CHUNK_ROWS = 16384  # rows per piece: its buffers stay in the caches
DROPPED = 0  # the byte that marks a position left out of the text (no field may contain it)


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


def _digits(out: NDArray[np.uint8], value: NDArray[np.integer[Any]]) -> None:
    """The last ``out.shape[1]`` decimal digits of ``value`` (zero padded) into ``out``;
    ``value`` must have no more digits than that."""
    end = out.shape[1]
    if end == 0:
        return
    n = value.shape[0]
    # int32 divides ~3x faster than int64: every fraction, and whole parts below 2**31
    fits = end <= 9 or (n > 0 and int(value.max()) < 2**31)
    rest = value.astype(np.int32, copy=False) if fits else value
    # Four digits at a time: each group (below 10**4) in int16, twice the lanes of int32; one
    # digit per step, right to left, by a division by the constant 10 (fast; % is not), its
    # ASCII code stored in a row of a (digits, n) block (contiguous), and the block copied
    # into the strided columns of ``out`` at once: twice as fast as a column per digit.
    block = np.empty((end, n), dtype=np.uint8)
    column = end
    while column > 0:
        take = min(4, column)
        if column > take:
            higher = rest // 10_000
            group = np.multiply(higher, -10_000)
            group += rest
            rest = higher
        else:
            group = rest  # the leading digits: no more of them than ``take``
        g = group.astype(np.int16)
        for c in range(column - 1, column - take, -1):
            g_higher = g // 10
            digit = np.multiply(g_higher, -10, dtype=np.int16)
            digit += g
            digit += ord('0')
            block[c] = digit
            g = g_higher
        g += ord('0')
        block[column - take] = g
        column -= take
    out[:] = block.T


def _fixed_parts(
    column: Fixed,
) -> tuple[NDArray[np.int64], NDArray[np.signedinteger[Any]], NDArray[np.bool_]]:
    """Whole part, fraction (as an integer of ``decimals`` digits) and sign of each value."""
    d = column.decimals
    values = np.asarray(column.values, dtype=np.float64)
    # whole and fractional parts apart: exact for large values (stamps in seconds since 1970)
    scaled = np.abs(values)
    whole_f = np.floor(scaled)
    scaled -= whole_f
    scaled *= 10.0**d
    np.rint(scaled, out=scaled)
    fraction: NDArray[np.signedinteger[Any]] = (
        scaled.astype(np.int32) if d <= 9 else scaled.astype(np.int64)  # what _digits divides
    )
    whole = whole_f.astype(np.int64)
    carry = fraction >= 10**d  # a fraction that rounded up to one
    if carry.any():
        whole += carry
        fraction[carry] = 0
    negative = values < 0
    if negative.any():
        negative &= (whole > 0) | (fraction > 0)  # no "-0.000"
    return whole, fraction, negative


@dataclass(frozen=True)
class _Number:
    """A Fixed column of one piece, split for writing; its text is [-]whole[.fraction]."""

    whole: NDArray[np.int64]
    fraction: NDArray[np.signedinteger[Any]]
    negative: NDArray[np.bool_]
    decimals: int
    signed: bool  # some value needs a '-' (else no sign column)
    top: int  # the largest whole part
    low: int  # the smallest

    @staticmethod
    def of(column: Fixed) -> _Number:
        whole, fraction, negative = _fixed_parts(column)
        n = whole.shape[0]
        return _Number(
            whole,
            fraction,
            negative,
            column.decimals,
            bool(np.any(negative)),
            int(whole.max()) if n else 0,
            int(whole.min()) if n else 0,
        )

    @property
    def whole_digits(self) -> int:  # of the largest whole part
        return len(str(self.top))

    @property
    def fewest_digits(self) -> int:  # of the smallest: columns before that many are on every row
        return len(str(self.low))

    @property
    def width(self) -> int:
        return int(self.signed) + self.whole_digits + (1 + self.decimals if self.decimals else 0)

    def write(self, chars: NDArray[np.uint8]) -> None:
        """Sign, whole digits (leading zeros dropped), point and fraction into the block."""
        if self.signed:
            chars[:, 0] = np.where(self.negative, ord('-'), DROPPED)
            chars = chars[:, 1:]
        k = self.whole_digits
        # leading digits every row shares (a stamp's "1700000" in seconds, a 0 in metres) are
        # the same bytes on each row: written once and repeated, the rest computed
        top, low = self.top, self.low
        varying = next((j for j in range(k) if top // 10**j == low // 10**j), k)
        if varying < k:
            chars[:, : k - varying] = np.frombuffer(
                str(top).encode()[: k - varying], dtype=np.uint8
            )
        if varying:
            prefix = (top // 10**varying) * 10**varying  # 0 when no digit is shared
            _digits(chars[:, k - varying : k], self.whole - prefix if prefix else self.whole)
        if self.fewest_digits < k:  # leading zeros to drop on some rows
            digits_needed = np.searchsorted(10 ** np.arange(1, k), self.whole, side='right') + 1
            for i in range(k - self.fewest_digits):  # column i holds the digit of 10**(k-1-i)
                np.copyto(chars[:, i], DROPPED, where=k - 1 - i >= digits_needed)
        if self.decimals:
            chars[:, k] = ord('.')
            _digits(chars[:, k + 1 :], self.fraction)


def _width(f: Field, number: _Number | None) -> int:
    if isinstance(f, str):
        return len(f.encode('utf-8'))
    if isinstance(f, Fixed):
        assert number is not None
        return number.width
    return max((len(w.encode('utf-8')) for w in f.words), default=0)


def _write_choice(chars: NDArray[np.uint8], column: Choice) -> None:
    table = np.full((len(column.words), chars.shape[1]), DROPPED, dtype=np.uint8)
    for i, w in enumerate(column.words):  # each word, its unused end dropped
        table[i, : len(w.encode('utf-8'))] = np.frombuffer(_text(w), dtype=np.uint8)
    chars[:] = table[np.asarray(column.index, dtype=np.intp)]


def _text(literal: str) -> bytes:
    encoded = literal.encode('utf-8')
    if bytes([DROPPED]) in encoded:
        raise ValueError(f'table text {literal!r} holds a NUL byte (it marks dropped positions)')
    return encoded


def format_rows(fields: Sequence[Field], rows: int, chunk_rows: int = CHUNK_ROWS) -> bytes:
    """Text of ``rows`` rows, each the concatenation of the fields, ending with a newline."""
    return b''.join(iter_rows(fields, rows, chunk_rows))


def iter_rows(fields: Sequence[Field], rows: int, chunk_rows: int = CHUNK_ROWS) -> Iterator[bytes]:
    """``format_rows`` in pieces of ``chunk_rows`` rows (for writing long tables to a file).

    Each piece is one (rows, width) byte array that every field fills in its own columns;
    the positions left out (the sign and the leading zeros of numbers, the unused end of
    shorter words) hold DROPPED, removed from the piece's bytes in one pass.
    """
    for start in range(0, rows, chunk_rows):
        stop = min(rows, start + chunk_rows)
        n = stop - start
        pieces: list[Field] = []
        for f in (*fields, '\n'):
            if isinstance(f, Fixed):
                pieces.append(Fixed(f.values[start:stop], f.decimals))
            elif isinstance(f, Choice):
                pieces.append(Choice(f.index[start:stop], f.words))
            else:
                pieces.append(f)
        numbers = {i: _Number.of(f) for i, f in enumerate(pieces) if isinstance(f, Fixed)}
        widths = [_width(f, numbers.get(i)) for i, f in enumerate(pieces)]
        chars = np.empty((n, sum(widths)), dtype=np.uint8)
        column = 0
        for i, (f, width) in enumerate(zip(pieces, widths, strict=True)):
            block = slice(column, column + width)
            if isinstance(f, str):
                chars[:, block] = np.frombuffer(_text(f), dtype=np.uint8)
            elif isinstance(f, Fixed):
                numbers[i].write(chars[:, block])
            else:
                _write_choice(chars[:, block], f)
            column += width
        # bytes.replace removes a byte faster than a boolean mask over the array selects
        yield chars.tobytes().replace(bytes([DROPPED]), b'')
