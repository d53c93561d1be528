"""Bounds-checked little-endian reading and writing of NatNet fields.

Every read checks the bytes remain first, so a truncated or corrupt packet ends in a
:class:`NatNetError` naming the message, version and byte offset, never in ``struct.error`` or
``IndexError``; every count is checked against the bytes left before anything is allocated.
"""

from __future__ import annotations

import struct
from typing import Any, NamedTuple, NoReturn

from arm_tracking.natnet.errors import NatNetError

I16 = struct.Struct('<h')
U16 = struct.Struct('<H')
I32 = struct.Struct('<i')
U32 = struct.Struct('<I')
U64 = struct.Struct('<Q')
F32 = struct.Struct('<f')
F64 = struct.Struct('<d')
VEC3 = struct.Struct('<3f')
QUAT = struct.Struct('<4f')
HEADER = struct.Struct('<HH')  # message id, payload byte count

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class Version(NamedTuple):
    """A NatNet (or application) version; compares like a tuple, so ``v >= (4, 1)`` works."""

    major: int
    minor: int = 0
    build: int = 0
    revision: int = 0

    @classmethod
    def parse(cls, text: str | tuple[int, ...] | Version) -> Version:
        """'3.0', '4.1.0.0' or a tuple; raises NatNetError for anything else."""
        if isinstance(text, Version):
            return text
        if isinstance(text, tuple):
            parts = list(text)
        else:
            try:
                parts = [int(p) for p in str(text).strip().split('.')]
            except ValueError:
                raise NatNetError(f'invalid NatNet version {text!r}') from None
        if not 1 <= len(parts) <= 4 or any(not 0 <= int(p) <= 255 for p in parts):
            raise NatNetError(f'invalid NatNet version {text!r}')
        return cls(*(int(p) for p in parts))

    def __str__(self) -> str:
        text = f'{self.major}.{self.minor}'
        if self.build or self.revision:
            text += f'.{self.build}.{self.revision}'
        return text


class Reader:
    """A cursor over one packet; ``offset`` is relative to the start of the UDP payload."""

    __slots__ = ('data', 'end', 'message', 'offset', 'version')

    def __init__(
        self,
        data: bytes,
        message: str,
        version: Version | None,
        offset: int = 0,
        end: int | None = None,
    ) -> None:
        self.data = data
        self.offset = offset
        self.end = len(data) if end is None else end
        self.message = message
        self.version = version

    def fail(self, problem: str, offset: int | None = None) -> NoReturn:
        raise NatNetError(
            problem,
            message=self.message,
            version=None if self.version is None else str(self.version),
            offset=self.offset if offset is None else offset,
        )

    @property
    def remaining(self) -> int:
        return self.end - self.offset

    def take(self, size: int, what: str) -> int:
        """Reserve ``size`` bytes; returns their start offset."""
        start = self.offset
        if size > self.end - start:
            self.fail(f'{what} needs {size} bytes but only {self.end - start} remain')
        self.offset = start + size
        return start

    def unpack(self, fmt: struct.Struct, what: str) -> tuple[Any, ...]:
        return fmt.unpack_from(self.data, self.take(fmt.size, what))

    def i16(self, what: str) -> int:
        return int(I16.unpack_from(self.data, self.take(2, what))[0])

    def u16(self, what: str) -> int:
        return int(U16.unpack_from(self.data, self.take(2, what))[0])

    def i32(self, what: str) -> int:
        return int(I32.unpack_from(self.data, self.take(4, what))[0])

    def u32(self, what: str) -> int:
        return int(U32.unpack_from(self.data, self.take(4, what))[0])

    def u64(self, what: str) -> int:
        return int(U64.unpack_from(self.data, self.take(8, what))[0])

    def f32(self, what: str) -> float:
        return float(F32.unpack_from(self.data, self.take(4, what))[0])

    def f64(self, what: str) -> float:
        return float(F64.unpack_from(self.data, self.take(8, what))[0])

    def vec3(self, what: str) -> Vec3:
        x, y, z = VEC3.unpack_from(self.data, self.take(12, what))
        return (x, y, z)

    def quat(self, what: str) -> Quat:
        x, y, z, w = QUAT.unpack_from(self.data, self.take(16, what))
        return (x, y, z, w)

    def count(self, what: str, min_item_size: int) -> int:
        """An int32 element count, checked against the bytes that remain (no allocation first)."""
        start = self.offset
        n = self.i32(f'{what} count')
        if n < 0:
            self.fail(f'{what} count {n} is negative', start)
        if n * max(min_item_size, 1) > self.end - self.offset:
            self.fail(
                f'{what} count {n} needs at least {n * max(min_item_size, 1)} bytes but only '
                f'{self.end - self.offset} remain',
                start,
            )
        return n

    def cstring(self, what: str) -> str:
        """A NUL-terminated string (UTF-8; undecodable bytes replaced, never an exception)."""
        start = self.offset
        nul = self.data.find(b'\0', start, self.end)
        if nul < 0:
            self.fail(f'{what} has no NUL terminator before the end of the packet')
        self.offset = nul + 1
        return self.data[start:nul].decode('utf-8', errors='replace')

    def fixed_string(self, size: int, what: str) -> str:
        """A fixed-size NUL-padded string field (e.g. the 256-byte application name)."""
        start = self.take(size, what)
        raw = self.data[start : start + size]
        nul = raw.find(b'\0')
        if nul < 0:
            self.fail(f'{what} is not NUL-terminated within its {size} bytes', start)
        return raw[:nul].decode('utf-8', errors='replace')

    def version4(self, what: str) -> Version:
        start = self.take(4, what)
        return Version(*self.data[start : start + 4])

    def expect_end(self) -> None:
        if self.offset != self.end:
            self.fail(f'{self.end - self.offset} bytes left over after the message')


class Writer:
    """Accumulates a payload; ``pack`` appends struct-packed fields."""

    __slots__ = ('parts',)

    def __init__(self) -> None:
        self.parts: list[bytes] = []

    def pack(self, fmt: struct.Struct, *values: Any) -> None:
        self.parts.append(fmt.pack(*values))

    def raw(self, data: bytes) -> None:
        self.parts.append(data)

    def cstring(self, text: str) -> None:
        encoded = text.encode('utf-8')
        if b'\0' in encoded:
            raise NatNetError(f'string {text!r} contains a NUL byte')
        self.parts.append(encoded + b'\0')

    def fixed_string(self, text: str, size: int) -> None:
        encoded = text.encode('utf-8')
        if len(encoded) >= size or b'\0' in encoded:
            raise NatNetError(f'string {text!r} does not fit a {size}-byte NUL-terminated field')
        self.parts.append(encoded.ljust(size, b'\0'))

    def version4(self, version: Version) -> None:
        self.parts.append(bytes(version))

    def getvalue(self) -> bytes:
        return b''.join(self.parts)

    def __len__(self) -> int:
        return sum(len(p) for p in self.parts)
