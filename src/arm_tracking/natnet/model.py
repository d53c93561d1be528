"""NAT_MODELDEF (message 5): the data descriptions (model definitions), per NatNet version.

Layout (NatNet SDK PacketClient / NatNetClient.py): dataset count i32, then per dataset a type
i32 [4.1+: the dataset's byte count i32, checked] and the description:

- 0 marker set: name, marker count, marker names (C strings)
- 1 rigid body: [2.0+: name], id i32, parent id i32, offset 3 f32; [4.2+: rotation offset
  x, y, z, w f32]; 3.0+: marker count, marker offsets 3 f32 each, active labels i32 each; 4.0+:
  marker names (C strings)
- 2 skeleton: name, id, rigid body count, rigid body descriptions
- 3 force plate: id, serial, width f32, length f32, origin 3 f32, 12x12 f32 calibration matrix,
  4x3 f32 corners, plate type i32, channel data type i32, channel count, channel names
- 4 device: id, name, serial, device type i32, channel data type i32, channel count, names
- 5 camera: name, position 3 f32, orientation x, y, z, w f32
- 6 asset (4.1+): name, asset type i32, id i32, rigid body count, rigid body descriptions,
  marker count, markers (name, id, position 3 f32, size f32, params u16)

Rigid-body description per version, checked against NatNet SDK PacketClient.cpp 3.0.1 and
NatNetClient.py 4.1 and 2025 (read, not copied): 2.x has no marker list; 3.x adds marker offsets
and active labels but no marker names; 4.0 and 4.1 add the marker names; 4.2 adds the rotation
offset (a quaternion right after the position offset). The 4.1+ dataset byte count counts one
description (unlike a frame section's, which counts all items of the section).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from arm_tracking.natnet.wire import F32, I32, QUAT, U16, VEC3, Quat, Reader, Vec3, Version, Writer


@dataclass(frozen=True)
class MarkerSetDescription:
    name: str
    marker_names: tuple[str, ...] = ()


@dataclass(frozen=True)
class RigidBodyMarkerDescription:
    offset: Vec3
    active_label: int = 0
    name: str = ''  # 4.0+


@dataclass(frozen=True)
class RigidBodyDescription:
    name: str
    id: int
    parent_id: int = -1
    offset: Vec3 = (0.0, 0.0, 0.0)
    markers: tuple[RigidBodyMarkerDescription, ...] = ()  # 3.0+
    rotation_offset_xyzw: Quat = (0.0, 0.0, 0.0, 1.0)  # 4.2+


@dataclass(frozen=True)
class SkeletonDescription:
    name: str
    id: int
    rigid_bodies: tuple[RigidBodyDescription, ...] = ()


@dataclass(frozen=True)
class ForcePlateDescription:
    id: int
    serial: str
    width: float
    length: float
    origin: Vec3
    calibration_matrix: tuple[tuple[float, ...], ...]  # 12 x 12
    corners: tuple[Vec3, ...]  # 4
    plate_type: int
    channel_data_type: int
    channel_names: tuple[str, ...] = ()


@dataclass(frozen=True)
class DeviceDescription:
    id: int
    name: str
    serial: str
    device_type: int
    channel_data_type: int
    channel_names: tuple[str, ...] = ()


@dataclass(frozen=True)
class CameraDescription:
    name: str
    position: Vec3
    orientation_xyzw: Quat


@dataclass(frozen=True)
class MarkerDescription:
    name: str
    id: int
    position: Vec3
    size: float
    params: int


@dataclass(frozen=True)
class AssetDescription:
    name: str
    asset_type: int
    id: int
    rigid_bodies: tuple[RigidBodyDescription, ...] = ()
    markers: tuple[MarkerDescription, ...] = ()


Description = (
    MarkerSetDescription
    | RigidBodyDescription
    | SkeletonDescription
    | ForcePlateDescription
    | DeviceDescription
    | CameraDescription
    | AssetDescription
)

TYPE_CODES: dict[type, int] = {
    MarkerSetDescription: 0,
    RigidBodyDescription: 1,
    SkeletonDescription: 2,
    ForcePlateDescription: 3,
    DeviceDescription: 4,
    CameraDescription: 5,
    AssetDescription: 6,
}


@dataclass(frozen=True)
class ModelDefinitions:
    """All descriptions in the order the server sent them."""

    items: tuple[Description, ...] = field(default_factory=tuple)

    def _of(self, kind: type) -> tuple[object, ...]:
        return tuple(d for d in self.items if isinstance(d, kind))

    @property
    def marker_sets(self) -> tuple[MarkerSetDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, MarkerSetDescription))

    @property
    def rigid_bodies(self) -> tuple[RigidBodyDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, RigidBodyDescription))

    @property
    def skeletons(self) -> tuple[SkeletonDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, SkeletonDescription))

    @property
    def force_plates(self) -> tuple[ForcePlateDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, ForcePlateDescription))

    @property
    def devices(self) -> tuple[DeviceDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, DeviceDescription))

    @property
    def cameras(self) -> tuple[CameraDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, CameraDescription))

    @property
    def assets(self) -> tuple[AssetDescription, ...]:
        return tuple(d for d in self.items if isinstance(d, AssetDescription))

    def rigid_body_names(self) -> dict[int, str]:
        """Rigid body id -> name, including skeleton and asset bones."""
        names = {d.id: d.name for d in self.rigid_bodies}
        return names


def _names(r: Reader, what: str) -> tuple[str, ...]:
    n = r.count(what, 1)
    return tuple(r.cstring(what) for _ in range(n))


def _rigid_body(r: Reader, v: Version) -> RigidBodyDescription:
    name = r.cstring('rigid body name') if v >= (2, 0) else ''
    rb_id = r.i32('rigid body id')
    parent_id = r.i32('rigid body parent id')
    offset = r.vec3('rigid body offset')
    rotation: Quat = r.quat('rigid body rotation offset') if v >= (4, 2) else (0.0, 0.0, 0.0, 1.0)
    markers: tuple[RigidBodyMarkerDescription, ...] = ()
    if v >= (3, 0):
        n = r.count('rigid body marker', 16 + (1 if v >= (4, 0) else 0))
        start = r.take(12 * n, 'rigid body marker offsets')
        offsets = [VEC3.unpack_from(r.data, start + 12 * i) for i in range(n)]
        start = r.take(4 * n, 'rigid body marker active labels')
        labels = [I32.unpack_from(r.data, start + 4 * i)[0] for i in range(n)]
        names = [r.cstring('rigid body marker name') for _ in range(n)] if v >= (4, 0) else []
        markers = tuple(
            RigidBodyMarkerDescription((o[0], o[1], o[2]), int(label), names[i] if names else '')
            for i, (o, label) in enumerate(zip(offsets, labels, strict=True))
        )
    return RigidBodyDescription(name, rb_id, parent_id, offset, markers, rotation)


def _force_plate(r: Reader) -> ForcePlateDescription:
    fp_id = r.i32('force plate id')
    serial = r.cstring('force plate serial')
    width = r.f32('force plate width')
    length = r.f32('force plate length')
    origin = r.vec3('force plate origin')
    start = r.take(144 * 4, 'force plate calibration matrix')
    flat = [F32.unpack_from(r.data, start + 4 * i)[0] for i in range(144)]
    matrix = tuple(tuple(flat[12 * i : 12 * i + 12]) for i in range(12))
    corners = tuple(r.vec3('force plate corner') for _ in range(4))
    plate_type = r.i32('force plate type')
    data_type = r.i32('force plate channel data type')
    names = _names(r, 'force plate channel name')
    return ForcePlateDescription(
        fp_id, serial, width, length, origin, matrix, corners, plate_type, data_type, names
    )


def _device(r: Reader) -> DeviceDescription:
    dev_id = r.i32('device id')
    name = r.cstring('device name')
    serial = r.cstring('device serial')
    device_type = r.i32('device type')
    data_type = r.i32('device channel data type')
    names = _names(r, 'device channel name')
    return DeviceDescription(dev_id, name, serial, device_type, data_type, names)


def _asset(r: Reader, v: Version) -> AssetDescription:
    name = r.cstring('asset name')
    asset_type = r.i32('asset type')
    asset_id = r.i32('asset id')
    n = r.count('asset rigid body', 20)
    bodies = tuple(_rigid_body(r, v) for _ in range(n))
    n = r.count('asset marker', 23)
    markers = []
    for _ in range(n):
        m_name = r.cstring('asset marker name')
        m_id = r.i32('asset marker id')
        pos = r.vec3('asset marker position')
        size = r.f32('asset marker size')
        params = r.u16('asset marker params')
        markers.append(MarkerDescription(m_name, m_id, pos, size, params))
    return AssetDescription(name, asset_type, asset_id, bodies, tuple(markers))


def decode_model_definitions(r: Reader, version: Version) -> ModelDefinitions:
    n = r.count('dataset', 5)
    items: list[Description] = []
    for _ in range(n):
        type_at = r.offset
        kind = r.i32('dataset type')
        end = -1
        if version >= (4, 1):
            size_at = r.offset
            size = r.i32('dataset byte count')
            if size < 0 or size > r.remaining:
                r.fail(f'dataset byte count {size} exceeds the {r.remaining} bytes left', size_at)
            end = r.offset + size
        item: Description
        if kind == 0:
            item = MarkerSetDescription(r.cstring('marker set name'), _names(r, 'marker name'))
        elif kind == 1:
            item = _rigid_body(r, version)
        elif kind == 2:
            sk_name = r.cstring('skeleton name')
            sk_id = r.i32('skeleton id')
            k = r.count('skeleton rigid body', 20)
            item = SkeletonDescription(
                sk_name, sk_id, tuple(_rigid_body(r, version) for _ in range(k))
            )
        elif kind == 3:
            item = _force_plate(r)
        elif kind == 4:
            item = _device(r)
        elif kind == 5:
            item = CameraDescription(
                r.cstring('camera name'), r.vec3('camera position'), r.quat('camera orientation')
            )
        elif kind == 6:
            item = _asset(r, version)
        else:
            r.fail(f'unknown dataset type {kind}', type_at)
        if end >= 0 and r.offset != end:
            r.fail(f'dataset of type {kind} ends at byte {r.offset}, its byte count says {end}')
        items.append(item)
    return ModelDefinitions(tuple(items))


def _write_rigid_body(w: Writer, d: RigidBodyDescription, v: Version) -> None:
    if v >= (2, 0):
        w.cstring(d.name)
    w.pack(I32, d.id)
    w.pack(I32, d.parent_id)
    w.pack(VEC3, *d.offset)
    if v >= (4, 2):
        w.pack(QUAT, *d.rotation_offset_xyzw)
    if v >= (3, 0):
        w.pack(I32, len(d.markers))
        for m in d.markers:
            w.pack(VEC3, *m.offset)
        for m in d.markers:
            w.pack(I32, m.active_label)
        if v >= (4, 0):
            for m in d.markers:
                w.cstring(m.name)


def _write_names(w: Writer, names: tuple[str, ...]) -> None:
    w.pack(I32, len(names))
    for name in names:
        w.cstring(name)


def _write_item(w: Writer, d: Description, v: Version) -> None:
    if isinstance(d, MarkerSetDescription):
        w.cstring(d.name)
        _write_names(w, d.marker_names)
    elif isinstance(d, RigidBodyDescription):
        _write_rigid_body(w, d, v)
    elif isinstance(d, SkeletonDescription):
        w.cstring(d.name)
        w.pack(I32, d.id)
        w.pack(I32, len(d.rigid_bodies))
        for rb in d.rigid_bodies:
            _write_rigid_body(w, rb, v)
    elif isinstance(d, ForcePlateDescription):
        w.pack(I32, d.id)
        w.cstring(d.serial)
        w.pack(F32, d.width)
        w.pack(F32, d.length)
        w.pack(VEC3, *d.origin)
        for row in d.calibration_matrix:
            for value in row:
                w.pack(F32, value)
        for corner in d.corners:
            w.pack(VEC3, *corner)
        w.pack(I32, d.plate_type)
        w.pack(I32, d.channel_data_type)
        _write_names(w, d.channel_names)
    elif isinstance(d, DeviceDescription):
        w.pack(I32, d.id)
        w.cstring(d.name)
        w.cstring(d.serial)
        w.pack(I32, d.device_type)
        w.pack(I32, d.channel_data_type)
        _write_names(w, d.channel_names)
    elif isinstance(d, CameraDescription):
        w.cstring(d.name)
        w.pack(VEC3, *d.position)
        w.pack(QUAT, *d.orientation_xyzw)
    else:
        w.cstring(d.name)
        w.pack(I32, d.asset_type)
        w.pack(I32, d.id)
        w.pack(I32, len(d.rigid_bodies))
        for rb in d.rigid_bodies:
            _write_rigid_body(w, rb, v)
        w.pack(I32, len(d.markers))
        for m in d.markers:
            w.cstring(m.name)
            w.pack(I32, m.id)
            w.pack(VEC3, *m.position)
            w.pack(F32, m.size)
            w.pack(U16, m.params)


def encode_model_definitions(defs: ModelDefinitions, version: Version) -> bytes:
    w = Writer()
    w.pack(I32, len(defs.items))
    for d in defs.items:
        w.pack(I32, TYPE_CODES[type(d)])
        body = Writer()
        _write_item(body, d, version)
        data = body.getvalue()
        if version >= (4, 1):
            w.pack(I32, len(data))
        w.raw(data)
    return w.getvalue()
