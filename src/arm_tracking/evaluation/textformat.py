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
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
CHUNK_ROWS = 16384  # rows per piece: its buffers stay in the caches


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
    # int32 divides ~3x faster than int64: every fraction, and whole parts below 2**31
    fits = end <= 9 or (value.shape[0] > 0 and int(value.max()) < 2**31)
    rest = value.astype(np.int32) if fits else value
    # one digit per step, right to left: a division by the constant 10 (fast; % is not) and
    # the digit's ASCII code stored straight into its column (cheaper than a table lookup)
    for column in range(end - 1, 0, -1):
        higher = rest // 10
        digit = np.multiply(higher, -10)
        digit += rest
        digit += ord('0')
        out[:, column] = digit
        rest = higher
    if end:
        rest = rest + ord('0')
        out[:, 0] = rest


def _fixed_parts(column: Fixed) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """Whole part, fraction (as an integer of ``decimals`` digits) and sign of each value."""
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
    return whole, fraction, negative


@dataclass(frozen=True)
class _Number:
    """A Fixed column of one piece, split for writing; its text is [-]whole[.fraction]."""

    whole: NDArray[np.int64]
    fraction: NDArray[np.int64]
    negative: NDArray[np.bool_]
    decimals: int
    signed: bool  # some value needs a '-' (else no sign column)
    whole_digits: int  # of the largest whole part
    fewest_digits: int  # of the smallest: columns before that many are kept on every row

    @staticmethod
    def of(column: Fixed) -> _Number:
        whole, fraction, negative = _fixed_parts(column)
        n = whole.shape[0]
        top = int(whole.max()) if n else 0
        low = int(whole.min()) if n else 0
        return _Number(
            whole,
            fraction,
            negative,
            column.decimals,
            bool(np.any(negative)),
            len(str(top)),
            len(str(low)),
        )

    @property
    def width(self) -> int:
        return int(self.signed) + self.whole_digits + (1 + self.decimals if self.decimals else 0)

    def write(self, chars: NDArray[np.uint8], keep: NDArray[np.bool_]) -> None:
        """Sign, whole digits (leading zeros dropped), point and fraction into the block."""
        if self.signed:
            chars[:, 0] = ord('-')
            keep[:, 0] = self.negative
            chars, keep = chars[:, 1:], keep[:, 1:]
        k = self.whole_digits
        # leading digits every row shares (a stamp's "1700000" in seconds, a 0 in metres) are
        # the same bytes on each row: written once and repeated, the rest computed
        top = int(self.whole.max()) if self.whole.shape[0] else 0
        low = int(self.whole.min()) if self.whole.shape[0] else 0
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
                keep[:, i] = k - 1 - i < digits_needed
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


def _write_choice(chars: NDArray[np.uint8], keep: NDArray[np.bool_], column: Choice) -> None:
    encoded = [w.encode('utf-8') for w in column.words]
    width = chars.shape[1]
    table = np.zeros((len(encoded), width), dtype=np.uint8)
    lengths = np.zeros(len(encoded), dtype=np.int64)
    for i, w in enumerate(encoded):
        table[i, : len(w)] = np.frombuffer(w, dtype=np.uint8)
        lengths[i] = len(w)
    index = np.asarray(column.index, dtype=np.intp)
    chars[:] = table[index]
    keep[:] = np.arange(width)[None, :] < lengths[index][:, None]


def format_rows(fields: Sequence[Field], rows: int, chunk_rows: int = CHUNK_ROWS) -> bytes:
    """Text of ``rows`` rows, each the concatenation of the fields, ending with a newline."""
    return b''.join(iter_rows(fields, rows, chunk_rows))


def iter_rows(fields: Sequence[Field], rows: int, chunk_rows: int = CHUNK_ROWS) -> Iterator[bytes]:
    """``format_rows`` in pieces of ``chunk_rows`` rows (for writing long tables to a file).

    Each piece is one (rows, width) byte array that every field fills in its own columns,
    and one mask of the bytes kept (the sign and the leading zeros of numbers, the unused end
    of shorter words are dropped): a single compaction per piece.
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
        keep = np.ones(chars.shape, dtype=bool)
        column = 0
        for i, (f, width) in enumerate(zip(pieces, widths, strict=True)):
            block = slice(column, column + width)
            if isinstance(f, str):
                chars[:, block] = np.frombuffer(f.encode('utf-8'), dtype=np.uint8)
            elif isinstance(f, Fixed):
                numbers[i].write(chars[:, block], keep[:, block])
            else:
                _write_choice(chars[:, block], keep[:, block], f)
            column += width
        yield chars.ravel()[keep.ravel()].tobytes()  # a flat mask: ~40 % faster than 2-D
