"""NAT_FRAMEOFDATA (message 7): one frame of motion-capture data, per NatNet version.

Layout (little-endian), section by section:

- frame number i32
- marker sets: count i32 [4.1+: byte count i32], each: name (C string), count i32, xyz f32
- legacy "other"/unlabeled markers: count [4.1+: byte count], xyz f32 each
- rigid bodies: count [4.1+: byte count], each: id i32, position 3 f32, orientation x, y, z, w
  f32; before 3.0 a marker list (count, positions; 2.0+: ids i32, sizes f32); 2.0+ mean error
  f32; 2.6+ params u16 (bit 0 = tracking valid)
- skeletons (2.1+): count [4.1+: byte count], each: id i32, rigid body count, rigid bodies
- assets (4.1+): count, byte count, each: id, rigid bodies (id, position, orientation, mean
  error, params), markers (id, position, size, params, residual)
- labeled markers (2.3+): count [4.1+: byte count], each: id i32 (model id << 16 | marker id),
  position, size f32; 2.6+ params u16 (bit 0 occluded, 1 point-cloud solved, 2 model solved,
  3 has model, 4 unlabeled, 5 active); 3.0+ residual f32
- force plates (2.9+) and devices (2.11+): count [4.1+: byte count], each: id, channel count,
  each channel: frame count i32, f32 values
- before 3.0: software latency f32 (seconds)
- timecode u32, timecode subframe u32; timestamp f64 (2.7+) or f32 (seconds)
- 3.0+: camera mid-exposure, camera data received, transmit timestamps u64 (server clock ticks)
- 4.1+: precision timestamp seconds u32, fractional seconds u32
- frame params u16 (bit 0 recording, bit 1 tracked models changed), end-of-data tag i32

Checked against (read, not copied): NatNet SDK PacketClient.cpp 2.x and 3.0.1 (Linux port
b4be1/packet-client-linux) and NatNetClient.py 4.1 / 2025 (OptiTrack/optitrack-blender and the
SDK's current sample), libmotioncapture's optitrack.cpp (4.1, tested against Motive 3.1):

- 4.1+ byte counts: every section (the eight above) has one, an i32 directly AFTER its item
  count; it counts the bytes of that section's items only (not the count or itself), so a
  reader can skip the section (``UnpackDataSize(..., skip)`` adds it to the pointer).
- the software latency f32 before the timecode exists in 2.x only (removed in 3.0).
- the end-of-data tag (i32, 0) closes the frame in every version: PacketClient reads it from
  2.x to 4.x (4.x even locates the frame params as "payload size - 6"); the real NatNet 3.0
  capture in the fixtures ends with it. NatNetClient.py simply ignores the last 4 bytes.

The 4.1+ byte counts are checked: the items must occupy exactly the stated bytes.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import partial
from typing import Any, NamedTuple, NoReturn

from arm_tracking.natnet.records import Records
from arm_tracking.natnet.wire import F32, I32, VEC3, Quat, Reader, Vec3, Version, Writer

# Labeled marker parameter bits (NatNet SDK sMarker::params).
MARKER_OCCLUDED = 0x01
MARKER_POINT_CLOUD_SOLVED = 0x02
MARKER_MODEL_SOLVED = 0x04
MARKER_HAS_MODEL = 0x08
MARKER_UNLABELED = 0x10
MARKER_ACTIVE = 0x20
RIGID_BODY_TRACKING_VALID = 0x01
FRAME_RECORDING = 0x01
FRAME_MODELS_CHANGED = 0x02


class RigidBodyMarker(NamedTuple):
    """A marker inside a rigid body record (NatNet before 3.0 only)."""

    position: Vec3
    id: int = 0
    size: float = 0.0


class RigidBody(NamedTuple):
    """A rigid body pose; flat fields so decoding builds it straight from the unpacked tuple."""

    id: int
    x: float
    y: float
    z: float
    qx: float
    qy: float
    qz: float
    qw: float
    mean_error: float = 0.0
    params: int = RIGID_BODY_TRACKING_VALID
    markers: tuple[RigidBodyMarker, ...] = ()

    @classmethod
    def of(
        cls,
        id: int,
        position: Vec3,
        orientation_xyzw: Quat,
        *,
        mean_error: float = 0.0,
        params: int = RIGID_BODY_TRACKING_VALID,
        markers: tuple[RigidBodyMarker, ...] = (),
    ) -> RigidBody:
        return cls(id, *position, *orientation_xyzw, mean_error, params, markers)

    @property
    def position(self) -> Vec3:
        return (self.x, self.y, self.z)

    @property
    def orientation_xyzw(self) -> Quat:
        return (self.qx, self.qy, self.qz, self.qw)

    @property
    def tracking_valid(self) -> bool:
        return bool(self.params & RIGID_BODY_TRACKING_VALID)


class Skeleton(NamedTuple):
    id: int
    rigid_bodies: tuple[RigidBody, ...]


class LabeledMarker(NamedTuple):
    """A labeled marker; ``id`` packs the model id (high 16 bits) and marker id (low 16)."""

    id: int
    x: float
    y: float
    z: float
    size: float
    params: int = 0
    residual: float = 0.0

    @classmethod
    def of(
        cls,
        id: int,
        position: Vec3,
        size: float,
        *,
        params: int = 0,
        residual: float = 0.0,
    ) -> LabeledMarker:
        return cls(id, *position, size, params, residual)

    @property
    def position(self) -> Vec3:
        return (self.x, self.y, self.z)

    @property
    def model_id(self) -> int:
        return (self.id >> 16) & 0xFFFF

    @property
    def marker_id(self) -> int:
        return self.id & 0xFFFF

    @property
    def occluded(self) -> bool:
        return bool(self.params & MARKER_OCCLUDED)


class AssetRigidBody(NamedTuple):
    id: int
    position: Vec3
    orientation_xyzw: Quat
    mean_error: float
    params: int


class AssetMarker(NamedTuple):
    id: int
    position: Vec3
    size: float
    params: int
    residual: float


class Asset(NamedTuple):
    id: int
    rigid_bodies: tuple[AssetRigidBody, ...]
    markers: tuple[AssetMarker, ...]


class MarkerSet(NamedTuple):
    name: str
    markers: Sequence[Vec3]


class AnalogData(NamedTuple):
    """A force plate or device: per channel, the analog samples of this mocap frame."""

    id: int
    channels: tuple[tuple[float, ...], ...]


class FrameOfData(NamedTuple):
    """One NAT_FRAMEOFDATA message (a NamedTuple: immutable and cheap to build at 360 Hz).

    The record arrays are sequences: tuples when built by hand, :class:`Records` (unpacked on
    first use, equal to the tuple of the same items) when decoded by the fast path.
    """

    frame_number: int
    marker_sets: Sequence[MarkerSet] = ()
    unlabeled_markers: Sequence[Vec3] = ()
    rigid_bodies: Sequence[RigidBody] = ()
    skeletons: tuple[Skeleton, ...] = ()
    assets: tuple[Asset, ...] = ()
    labeled_markers: Sequence[LabeledMarker] = ()
    force_plates: tuple[AnalogData, ...] = ()
    devices: tuple[AnalogData, ...] = ()
    timecode: int = 0
    timecode_subframe: int = 0
    timestamp: float = 0.0  # seconds since Motive started streaming
    camera_mid_exposure: int = 0  # server clock ticks (3.0+)
    camera_data_received: int = 0
    transmit: int = 0
    precision_timestamp_s: int = 0  # 4.1+ (PTP seconds, 0 when not available)
    precision_timestamp_fraction: int = 0
    params: int = 0
    software_latency_s: float = 0.0  # before 3.0 only

    @property
    def is_recording(self) -> bool:
        return bool(self.params & FRAME_RECORDING)

    @property
    def tracked_models_changed(self) -> bool:
        return bool(self.params & FRAME_MODELS_CHANGED)


class _Layout:
    """Which fields a version carries, with the structs that read them (cached per version)."""

    def __init__(self, v: Version) -> None:
        self.section_sizes = v >= (4, 1)
        self.rb_inline_markers = v < (3, 0)
        self.rb_marker_ids = v >= (2, 0)
        self.rb_mean_error = v >= (2, 0)
        self.rb_params = v >= (2, 6)
        self.skeletons = v >= (2, 1)
        self.assets = v >= (4, 1)
        self.labeled_markers = v >= (2, 3)
        self.lm_params = v >= (2, 6)
        self.lm_residual = v >= (3, 0)
        self.force_plates = v >= (2, 9)
        self.devices = v >= (2, 11)
        self.double_timestamp = v >= (2, 7)
        self.hires_stamps = v >= (3, 0)
        self.precision_stamp = v >= (4, 1)
        self.software_latency = v < (3, 0)
        # rigid body head: id, position, orientation (+ mean error, params when not inline)
        self.rb_head = struct.Struct('<i3f4f')
        tail = ('f' if self.rb_mean_error else '') + ('H' if self.rb_params else '')
        self.rb_tail = struct.Struct('<' + tail)
        self.rb_full = struct.Struct('<i3f4f' + tail)  # used when no inline markers
        lm = '<i3ff' + ('H' if self.lm_params else '') + ('f' if self.lm_residual else '')
        self.lm = struct.Struct(lm)
        self.asset_rb = struct.Struct('<i3f4ffH')
        self.asset_marker = struct.Struct('<i3ffHf')
        self.timestamp = struct.Struct('<d' if self.double_timestamp else '<f')
        suffix = '<' + ('f' if self.software_latency else '') + 'II'
        suffix += 'd' if self.double_timestamp else 'f'
        suffix += 'QQQ' if self.hires_stamps else ''
        suffix += 'II' if self.precision_stamp else ''
        self.suffix = struct.Struct(suffix + 'Hi')
        # Fast path (3.0+, see _decode_fast): the section header is the count [+ byte count];
        # the frame number is read with the first header, and the sections that are usually
        # empty are read together with their neighbours in one unpack.
        self.fast = v >= (3, 0)
        hdr = 'ii' if self.section_sizes else 'i'
        self.hdr = struct.Struct('<' + hdr)
        self.prefix = struct.Struct('<i' + hdr)  # frame number, marker set header
        middle = hdr * (2 if self.assets else 1)  # skeleton [and asset] section headers
        self.middle = struct.Struct('<' + middle)
        self.middle_zeros = (0,) * len(middle)
        # force plates and devices headers (empty in the fast path), suffix, end-of-data tag
        self.tail = struct.Struct('<' + hdr * 2 + suffix[1:] + 'Hi')
        self.tail_zeros = (0,) * (2 * len(hdr))


_LAYOUTS: dict[Version, _Layout] = {}


def _layout(version: Version) -> _Layout:
    lay = _LAYOUTS.get(version)
    if lay is None:
        if len(_LAYOUTS) >= 64:  # versions come from the network: keep the cache bounded
            _LAYOUTS.clear()
        lay = _LAYOUTS[version] = _Layout(version)
    return lay


_new = tuple.__new__
_new_labeled_marker = partial(_new, LabeledMarker)  # C-level construction, no Python frame
_NO_MARKERS: tuple[tuple[RigidBodyMarker, ...]] = ((),)
_COUNT_AND_SIZE = struct.Struct('<ii')


def _short(r: Reader, at: int, size: int, what: str) -> NoReturn:
    r.offset = at
    r.fail(f'{what} needs {size} bytes but only {r.end - at} remain')


def _section(r: Reader, o: int, name: str, min_item: int, lay: _Layout) -> tuple[int, int, int]:
    """Reads a section's count [and 4.1+ byte count] at ``o``.

    Returns (count, offset of the first item, offset the byte count says the items end at or -1).
    """
    data = r.data
    end = r.end
    at = o
    if lay.section_sizes:
        if o + 8 > end:
            _short(r, o, 8, f'{name} count and byte count')
        n, size = _COUNT_AND_SIZE.unpack_from(data, o)
        o += 8
        if size < 0 or size > end - o:
            r.offset = o - 4
            r.fail(f'{name} byte count {size} exceeds the {end - o} bytes left')
        section_end = o + size
    else:
        if o + 4 > end:
            _short(r, o, 4, f'{name} count')
        n = I32.unpack_from(data, o)[0]
        o += 4
        section_end = -1
    if n < 0 or n * min_item > end - o:
        r.offset = at
        r.fail(
            f'{name} count {n} is impossible: {max(n, 0) * min_item} or more bytes needed, '
            f'{end - o} remain'
        )
    return n, o, section_end


def _section_end(r: Reader, o: int, name: str, expected_end: int) -> None:
    if expected_end >= 0 and o != expected_end:
        r.offset = o
        r.fail(f'{name} items end here but the section byte count says byte {expected_end}')


def _rigid_body_legacy(r: Reader, lay: _Layout) -> RigidBody:
    """A rigid body before NatNet 3.0 (marker list inline)."""
    data = r.data
    t = lay.rb_head.unpack_from(data, r.take(lay.rb_head.size, 'rigid body'))
    per_marker = 12 + (8 if lay.rb_marker_ids else 0)
    n = r.count('rigid body marker', per_marker)
    base = r.take(12 * n, 'rigid body marker positions')
    positions = [VEC3.unpack_from(data, base + 12 * i) for i in range(n)]
    ids = [0] * n
    sizes = [0.0] * n
    if lay.rb_marker_ids:
        base = r.take(4 * n, 'rigid body marker ids')
        ids = list(struct.unpack_from(f'<{n}i', data, base))
        base = r.take(4 * n, 'rigid body marker sizes')
        sizes = list(struct.unpack_from(f'<{n}f', data, base))
    markers = tuple(
        RigidBodyMarker((p[0], p[1], p[2]), i, s)
        for p, i, s in zip(positions, ids, sizes, strict=True)
    )
    tail = lay.rb_tail.unpack_from(data, r.take(lay.rb_tail.size, 'rigid body tail'))
    mean_error = tail[0] if lay.rb_mean_error else 0.0
    params = tail[-1] if lay.rb_params else RIGID_BODY_TRACKING_VALID
    return _new(RigidBody, (*t, mean_error, params, markers))


def _rigid_body_list(r: Reader, o: int, n: int, lay: _Layout) -> tuple[tuple[RigidBody, ...], int]:
    """``n`` rigid bodies at ``o``; returns them and the offset after them."""
    if lay.rb_inline_markers:
        r.offset = o
        bodies = tuple([_rigid_body_legacy(r, lay) for _ in range(n)])
        return bodies, r.offset
    size = lay.rb_full.size * n
    if o + size > r.end:
        _short(r, o, size, f'{n} rigid bodies')
    block = memoryview(r.data)[o : o + size]
    bodies = tuple([_new(RigidBody, t + _NO_MARKERS) for t in lay.rb_full.iter_unpack(block)])
    return bodies, o + size


def _analog(r: Reader, o: int, lay: _Layout, name: str) -> tuple[tuple[AnalogData, ...], int]:
    n, o, end = _section(r, o, name, 8, lay)
    r.offset = o
    items = []
    for _ in range(n):
        item_id = r.i32(f'{name} id')
        n_channels = r.count(f'{name} channel', 4)
        channels = []
        for _ in range(n_channels):
            n_values = r.count(f'{name} channel sample', 4)
            start = r.take(4 * n_values, f'{name} channel samples')
            channels.append(struct.unpack_from(f'<{n_values}f', r.data, start))
        items.append(AnalogData(item_id, tuple(channels)))
    _section_end(r, r.offset, name, end)
    return tuple(items), r.offset


def _markers_block(r: Reader, o: int, n: int, what: str) -> tuple[tuple[Vec3, ...], int]:
    size = 12 * n
    if o + size > r.end:
        _short(r, o, size, what)
    return tuple(VEC3.iter_unpack(memoryview(r.data)[o : o + size])), o + size


def fast_frame_datagram(data: bytes, version: Version) -> FrameOfData | None:
    """A whole NAT_FRAMEOFDATA datagram (header included) through the fast path, or None when
    the fast path does not take it (then decode it with :func:`decode_frame`, try_fast=False)."""
    lay = _LAYOUTS.get(version) or _layout(version)
    if not lay.fast or len(data) < 4 or data[2] | data[3] << 8 != len(data) - 4:
        return None
    try:
        return _decode_fast(data, 4, len(data), lay)
    except struct.error:
        return None


def decode_frame(r: Reader, version: Version, *, try_fast: bool = True) -> FrameOfData:
    """Decode the payload at ``r`` (header already consumed) as a frame of ``version``.

    NatNet 3.0+ frames first go through :func:`_decode_fast` (unless ``try_fast`` is False:
    the caller already tried it); whatever it does not accept (malformed packets, skeletons,
    assets, force plates, devices) is decoded by :func:`_decode_strict`, which names the
    problem and byte offset of a bad packet.
    """
    lay = _layout(version)
    if lay.fast and try_fast:
        try:
            frame = _decode_fast(r.data, r.offset, r.end, lay)
        except struct.error:  # read past the end: the strict decoder says where and why
            frame = None
        if frame is not None:
            r.offset = r.end
            return frame
    return _decode_strict(r, lay)


_ZERO_LATENCY = (0.0,)
_NO_PRECISION_STAMP = (0, 0)


def _make_rigid_body(values: tuple[Any, ...]) -> RigidBody:
    return _new(RigidBody, values + _NO_MARKERS)  # type: ignore[no-any-return]


def _decode_fast(data: bytes, o: int, end: int, lay: _Layout) -> FrameOfData | None:
    """A whole NatNet 3.0+ frame whose skeleton, asset, force plate and device sections are
    empty, or None when the packet is anything else (then the strict decoder runs).

    Accepts exactly what :func:`_decode_strict` accepts (a differential fuzz test checks this):
    every count is checked against the bytes left before a block is sliced, 4.1+ byte counts
    must equal the items' size, and the frame must end exactly at ``end``. The fixed-size record
    arrays (marker positions, rigid bodies, labeled markers) stay the checked bytes, in
    :class:`Records` that unpack and build them on first use; the empty sections are read
    with their neighbours. May raise ``struct.error`` (the caller then falls back).
    """
    sized = lay.section_sizes
    hdr = lay.hdr
    hs = hdr.size

    t = lay.prefix.unpack_from(data, o)
    o += lay.prefix.size
    frame_number = t[0]
    n = t[1]
    marker_sets: tuple[MarkerSet, ...] = ()
    if n:
        if n < 0 or 5 * n > end - o:
            return None
        section_end = o + t[2] if sized else -1
        sets = []
        for _ in range(n):
            nul = data.find(b'\0', o, end)
            if nul < 0:
                return None
            name = data[o:nul].decode('utf-8', errors='replace')
            m = I32.unpack_from(data, nul + 1)[0]
            o = nul + 5
            size = 12 * m
            if m < 0 or size > end - o:
                return None
            sets.append(_new(MarkerSet, (name, Records(data[o : o + size], VEC3, m))))
            o += size
        if sized and o != section_end:
            return None
        marker_sets = tuple(sets)
    elif sized and t[2]:
        return None

    t = hdr.unpack_from(data, o)
    o += hs
    n = t[0]
    size = 12 * n
    if n < 0 or size > end - o or (sized and t[1] != size):
        return None
    unlabeled: Sequence[Vec3] = ()
    if n:
        unlabeled = Records(data[o : o + size], VEC3, n)
        o += size

    t = hdr.unpack_from(data, o)
    o += hs
    n = t[0]
    record = lay.rb_full
    size = record.size * n
    if n < 0 or size > end - o or (sized and t[1] != size):
        return None
    bodies: Sequence[RigidBody] = ()
    if n:
        bodies = Records(data[o : o + size], record, n, _make_rigid_body)
        o += size

    if lay.middle.unpack_from(data, o) != lay.middle_zeros:
        return None  # skeletons or assets
    o += lay.middle.size

    t = hdr.unpack_from(data, o)
    o += hs
    n = t[0]
    record = lay.lm
    size = record.size * n
    if n < 0 or size > end - o or (sized and t[1] != size):
        return None
    labeled: Sequence[LabeledMarker] = ()
    if n:
        labeled = Records(data[o : o + size], record, n, _new_labeled_marker)
        o += size

    tail = lay.tail
    if o + tail.size != end:
        return None
    s = tail.unpack_from(data, o)
    k = len(lay.tail_zeros)
    if s[:k] != lay.tail_zeros:
        return None  # force plates or devices
    head = (frame_number, marker_sets, unlabeled, bodies, (), (), labeled, (), ())
    if lay.precision_stamp:  # timecode ... params, then the latency that 3.0+ lacks
        return _new(FrameOfData, head + s[k:-1] + _ZERO_LATENCY)
    return _new(
        FrameOfData, head + s[k : k + 6] + _NO_PRECISION_STAMP + s[k + 6 : k + 7] + _ZERO_LATENCY
    )


def _decode_strict(r: Reader, lay: _Layout) -> FrameOfData:
    """Any frame, field by field; a bad packet ends in a NatNetError naming problem and offset."""
    data = r.data
    end = r.end
    o = r.offset
    if o + 4 > end:
        _short(r, o, 4, 'frame number')
    frame_number = I32.unpack_from(data, o)[0]
    o += 4

    n, o, sec_end = _section(r, o, 'marker set', 5, lay)
    marker_sets = []
    for _ in range(n):
        r.offset = o
        name = r.cstring('marker set name')
        m = r.count('marker set marker', 12)
        markers, o = _markers_block(r, r.offset, m, 'marker set markers')
        marker_sets.append(MarkerSet(name, markers))
    _section_end(r, o, 'marker set', sec_end)

    n, o, sec_end = _section(r, o, 'unlabeled marker', 12, lay)
    unlabeled, o = _markers_block(r, o, n, 'unlabeled markers')
    _section_end(r, o, 'unlabeled marker', sec_end)

    rb_min = 32 if lay.rb_inline_markers else lay.rb_full.size
    n, o, sec_end = _section(r, o, 'rigid body', rb_min, lay)
    rigid_bodies, o = _rigid_body_list(r, o, n, lay)
    _section_end(r, o, 'rigid body', sec_end)

    skeletons: list[Skeleton] = []
    if lay.skeletons:
        n, o, sec_end = _section(r, o, 'skeleton', 8, lay)
        for _ in range(n):
            r.offset = o
            skeleton_id = r.i32('skeleton id')
            k = r.count('skeleton rigid body', rb_min)
            bodies, o = _rigid_body_list(r, r.offset, k, lay)
            skeletons.append(Skeleton(skeleton_id, bodies))
        _section_end(r, o, 'skeleton', sec_end)

    assets: list[Asset] = []
    if lay.assets:
        n, o, sec_end = _section(r, o, 'asset', 12, lay)
        view = memoryview(data)
        arb = lay.asset_rb
        amk = lay.asset_marker
        for _ in range(n):
            r.offset = o
            asset_id = r.i32('asset id')
            k = r.count('asset rigid body', arb.size)
            base = r.take(arb.size * k, 'asset rigid bodies')
            bodies_a = tuple(
                [
                    AssetRigidBody(t[0], (t[1], t[2], t[3]), (t[4], t[5], t[6], t[7]), t[8], t[9])
                    for t in arb.iter_unpack(view[base : base + arb.size * k])
                ]
            )
            k = r.count('asset marker', amk.size)
            base = r.take(amk.size * k, 'asset markers')
            markers_a = tuple(
                [
                    AssetMarker(t[0], (t[1], t[2], t[3]), t[4], t[5], t[6])
                    for t in amk.iter_unpack(view[base : base + amk.size * k])
                ]
            )
            assets.append(Asset(asset_id, bodies_a, markers_a))
            o = r.offset
        _section_end(r, o, 'asset', sec_end)

    labeled: tuple[LabeledMarker, ...] = ()
    if lay.labeled_markers:
        lm = lay.lm
        n, o, sec_end = _section(r, o, 'labeled marker', lm.size, lay)
        size = lm.size * n
        block = memoryview(data)[o : o + size]
        if lay.lm_residual:
            labeled = tuple(map(_new_labeled_marker, lm.iter_unpack(block)))
        else:
            pad = (0.0,) if lay.lm_params else (0, 0.0)
            labeled = tuple([_new(LabeledMarker, t + pad) for t in lm.iter_unpack(block)])
        o += size
        _section_end(r, o, 'labeled marker', sec_end)

    force_plates: tuple[AnalogData, ...] = ()
    devices: tuple[AnalogData, ...] = ()
    if lay.force_plates:
        force_plates, o = _analog(r, o, lay, 'force plate')
    if lay.devices:
        devices, o = _analog(r, o, lay, 'device')

    suffix = lay.suffix
    if o + suffix.size > end:
        _short(r, o, suffix.size, 'frame suffix (timecode, timestamps, params, end tag)')
    s = suffix.unpack_from(data, o)
    r.offset = o + suffix.size
    latency_s = 0.0
    if lay.software_latency:
        latency_s = s[0]
        s = s[1:]
    i = 3
    mid = received = transmit = prec_s = prec_frac = 0
    if lay.hires_stamps:
        mid, received, transmit = s[3], s[4], s[5]
        i = 6
    if lay.precision_stamp:
        prec_s, prec_frac = s[i], s[i + 1]
        i += 2
    return FrameOfData(
        frame_number,
        tuple(marker_sets),
        unlabeled,
        rigid_bodies,
        tuple(skeletons),
        tuple(assets),
        labeled,
        force_plates,
        devices,
        s[0],
        s[1],
        s[2],
        mid,
        received,
        transmit,
        prec_s,
        prec_frac,
        s[i],
        latency_s,
    )


def _begin_section(w: Writer, n: int, lay: _Layout) -> tuple[int, int]:
    """Writes the count and a byte-count placeholder; returns (placeholder index, size so far)."""
    w.pack(I32, n)
    if not lay.section_sizes:
        return -1, 0
    w.parts.append(b'')
    return len(w.parts) - 1, len(w.parts)


def _end_section(w: Writer, mark: tuple[int, int]) -> None:
    index, first = mark
    if index >= 0:
        w.parts[index] = I32.pack(sum(len(p) for p in w.parts[first:]))


def _write_rigid_body(w: Writer, rb: RigidBody, lay: _Layout) -> None:
    w.pack(lay.rb_head, rb.id, *rb.position, *rb.orientation_xyzw)
    if lay.rb_inline_markers:
        w.pack(I32, len(rb.markers))
        for m in rb.markers:
            w.pack(VEC3, *m.position)
        if lay.rb_marker_ids:
            for m in rb.markers:
                w.pack(I32, m.id)
            for m in rb.markers:
                w.pack(F32, m.size)
    tail: list[float | int] = []
    if lay.rb_mean_error:
        tail.append(rb.mean_error)
    if lay.rb_params:
        tail.append(rb.params)
    w.pack(lay.rb_tail, *tail)


def _write_analog(w: Writer, items: tuple[AnalogData, ...], lay: _Layout) -> None:
    mark = _begin_section(w, len(items), lay)
    for item in items:
        w.pack(I32, item.id)
        w.pack(I32, len(item.channels))
        for channel in item.channels:
            w.pack(I32, len(channel))
            w.raw(struct.pack(f'<{len(channel)}f', *channel))
    _end_section(w, mark)


def encode_frame(frame: FrameOfData, version: Version) -> bytes:
    """The payload (no header) of ``frame`` in ``version``; fields it lacks are dropped."""
    lay = _layout(version)
    w = Writer()
    w.pack(I32, frame.frame_number)
    mark = _begin_section(w, len(frame.marker_sets), lay)
    for ms in frame.marker_sets:
        w.cstring(ms.name)
        w.pack(I32, len(ms.markers))
        for p in ms.markers:
            w.pack(VEC3, *p)
    _end_section(w, mark)
    mark = _begin_section(w, len(frame.unlabeled_markers), lay)
    for p in frame.unlabeled_markers:
        w.pack(VEC3, *p)
    _end_section(w, mark)
    mark = _begin_section(w, len(frame.rigid_bodies), lay)
    for rb in frame.rigid_bodies:
        _write_rigid_body(w, rb, lay)
    _end_section(w, mark)
    if lay.skeletons:
        mark = _begin_section(w, len(frame.skeletons), lay)
        for sk in frame.skeletons:
            w.pack(I32, sk.id)
            w.pack(I32, len(sk.rigid_bodies))
            for rb in sk.rigid_bodies:
                _write_rigid_body(w, rb, lay)
        _end_section(w, mark)
    if lay.assets:
        mark = _begin_section(w, len(frame.assets), lay)
        for asset in frame.assets:
            w.pack(I32, asset.id)
            w.pack(I32, len(asset.rigid_bodies))
            for b in asset.rigid_bodies:
                w.pack(
                    lay.asset_rb, b.id, *b.position, *b.orientation_xyzw, b.mean_error, b.params
                )
            w.pack(I32, len(asset.markers))
            for m in asset.markers:
                w.pack(lay.asset_marker, m.id, *m.position, m.size, m.params, m.residual)
        _end_section(w, mark)
    if lay.labeled_markers:
        mark = _begin_section(w, len(frame.labeled_markers), lay)
        for lm in frame.labeled_markers:
            values: list[float | int] = [lm.id, *lm.position, lm.size]
            if lay.lm_params:
                values.append(lm.params)
            if lay.lm_residual:
                values.append(lm.residual)
            w.pack(lay.lm, *values)
        _end_section(w, mark)
    if lay.force_plates:
        _write_analog(w, frame.force_plates, lay)
    if lay.devices:
        _write_analog(w, frame.devices, lay)
    suffix: list[float | int] = [frame.software_latency_s] if lay.software_latency else []
    suffix += [frame.timecode, frame.timecode_subframe, frame.timestamp]
    if lay.hires_stamps:
        suffix += [frame.camera_mid_exposure, frame.camera_data_received, frame.transmit]
    if lay.precision_stamp:
        suffix += [frame.precision_timestamp_s, frame.precision_timestamp_fraction]
    suffix += [frame.params, 0]
    w.pack(lay.suffix, *suffix)
    return w.getvalue()


__all__ = [
    'FRAME_MODELS_CHANGED',
    'FRAME_RECORDING',
    'MARKER_ACTIVE',
    'MARKER_HAS_MODEL',
    'MARKER_MODEL_SOLVED',
    'MARKER_OCCLUDED',
    'MARKER_POINT_CLOUD_SOLVED',
    'MARKER_UNLABELED',
    'RIGID_BODY_TRACKING_VALID',
    'AnalogData',
    'Asset',
    'AssetMarker',
    'AssetRigidBody',
    'FrameOfData',
    'LabeledMarker',
    'MarkerSet',
    'RigidBody',
    'RigidBodyMarker',
    'Skeleton',
    'decode_frame',
    'encode_frame',
    'fast_frame_datagram',
]
