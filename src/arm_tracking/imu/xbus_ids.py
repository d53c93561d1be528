"""Xbus protocol constants: message ids, error codes, baud rate codes, option flags, data ids.

Source: Xsens "MT Low-Level Communication Protocol Documentation" (document MT0101P), the
reference for MTi 10/100-series devices such as the MTi-G-700. Values are big-endian on the wire.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

PREAMBLE = 0xFA
BUS_ID_MASTER = 0xFF  # "all devices" / the master device on a direct serial link
EXTENDED_LENGTH = 0xFF  # LEN byte value announcing a 2-byte extended length
MAX_STANDARD_PAYLOAD = 254
MAX_EXTENDED_PAYLOAD = 2048  # largest payload an MTi sends; longer frames are treated as garbage


class Mid(IntEnum):
    """Message identifiers (requests are even, device answers are request + 1)."""

    REQ_DID = 0x00
    DEVICE_ID = 0x01
    INIT_MT = 0x02
    INIT_MT_RESULTS = 0x03
    REQ_CONFIGURATION = 0x0C
    CONFIGURATION = 0x0D
    RESTORE_FACTORY_DEF = 0x0E
    RESTORE_FACTORY_DEF_ACK = 0x0F
    GO_TO_MEASUREMENT = 0x10
    GO_TO_MEASUREMENT_ACK = 0x11
    REQ_FW_REV = 0x12
    FIRMWARE_REV = 0x13
    SET_BAUDRATE = 0x18  # empty payload = request current
    SET_BAUDRATE_ACK = 0x19
    REQ_PRODUCT_CODE = 0x1C
    PRODUCT_CODE = 0x1D
    REQ_HARDWARE_VERSION = 0x1E
    HARDWARE_VERSION = 0x1F
    GO_TO_CONFIG = 0x30
    GO_TO_CONFIG_ACK = 0x31
    REQ_DATA = 0x34
    MT_DATA2 = 0x36
    WAKE_UP = 0x3E
    WAKE_UP_ACK = 0x3F
    RESET = 0x40
    RESET_ACK = 0x41
    ERROR = 0x42
    WARNING = 0x43
    SET_OPTION_FLAGS = 0x48
    SET_OPTION_FLAGS_ACK = 0x49
    SET_OUTPUT_CONFIGURATION = 0xC0  # empty payload = request current
    SET_OUTPUT_CONFIGURATION_ACK = 0xC1


MID_NAMES: dict[int, str] = {
    Mid.REQ_DID: 'ReqDID',
    Mid.DEVICE_ID: 'DeviceID',
    Mid.INIT_MT: 'InitMT',
    Mid.INIT_MT_RESULTS: 'InitMTResults',
    Mid.REQ_CONFIGURATION: 'ReqConfiguration',
    Mid.CONFIGURATION: 'Configuration',
    Mid.RESTORE_FACTORY_DEF: 'RestoreFactoryDef',
    Mid.RESTORE_FACTORY_DEF_ACK: 'RestoreFactoryDefAck',
    Mid.GO_TO_MEASUREMENT: 'GoToMeasurement',
    Mid.GO_TO_MEASUREMENT_ACK: 'GoToMeasurementAck',
    Mid.REQ_FW_REV: 'ReqFWRev',
    Mid.FIRMWARE_REV: 'FirmwareRev',
    Mid.SET_BAUDRATE: 'SetBaudrate',
    Mid.SET_BAUDRATE_ACK: 'SetBaudrateAck',
    Mid.REQ_PRODUCT_CODE: 'ReqProductCode',
    Mid.PRODUCT_CODE: 'ProductCode',
    Mid.REQ_HARDWARE_VERSION: 'ReqHardwareVersion',
    Mid.HARDWARE_VERSION: 'HardwareVersion',
    Mid.GO_TO_CONFIG: 'GoToConfig',
    Mid.GO_TO_CONFIG_ACK: 'GoToConfigAck',
    Mid.REQ_DATA: 'ReqData',
    Mid.MT_DATA2: 'MTData2',
    Mid.WAKE_UP: 'WakeUp',
    Mid.WAKE_UP_ACK: 'WakeUpAck',
    Mid.RESET: 'Reset',
    Mid.RESET_ACK: 'ResetAck',
    Mid.ERROR: 'Error',
    Mid.WARNING: 'Warning',
    Mid.SET_OPTION_FLAGS: 'SetOptionFlags',
    Mid.SET_OPTION_FLAGS_ACK: 'SetOptionFlagsAck',
    Mid.SET_OUTPUT_CONFIGURATION: 'SetOutputConfiguration',
    Mid.SET_OUTPUT_CONFIGURATION_ACK: 'OutputConfiguration',
}


def mid_name(mid: int) -> str:
    return MID_NAMES.get(mid, f'Unknown0x{mid:02X}')


class ErrorCode(IntEnum):
    """Payload byte of an Error (0x42) message."""

    INVALID_PERIOD = 0x03
    INVALID_MESSAGE = 0x04
    TIMER_OVERFLOW = 0x1E
    INVALID_BAUDRATE = 0x20
    INVALID_PARAMETER = 0x21
    DEVICE_ERROR = 0x28
    DATA_OVERFLOW = 0x29  # output data does not fit the baud rate
    BUFFER_OVERFLOW = 0x2A


ERROR_TEXT: dict[int, str] = {
    ErrorCode.INVALID_PERIOD: 'invalid sample period',
    ErrorCode.INVALID_MESSAGE: 'invalid message',
    ErrorCode.TIMER_OVERFLOW: 'timer overflow',
    ErrorCode.INVALID_BAUDRATE: 'invalid baud rate',
    ErrorCode.INVALID_PARAMETER: 'invalid parameter',
    ErrorCode.DEVICE_ERROR: 'device error',
    ErrorCode.DATA_OVERFLOW: 'data overflow: baud rate too low for the output configuration',
    ErrorCode.BUFFER_OVERFLOW: 'buffer overflow: the device could not send all data',
}


def error_text(code: int) -> str:
    return ERROR_TEXT.get(code, f'unknown error 0x{code:02X}')


# SetBaudrate payload code -> bits/s. 0x80 is the documented code for 921600; 0x0A is an alias
# some firmware reports.
BAUD_CODES: dict[int, int] = {
    0x80: 921600,
    0x0A: 921600,
    0x00: 460800,
    0x01: 230400,
    0x02: 115200,
    0x03: 76800,
    0x04: 57600,
    0x05: 38400,
    0x06: 28800,
    0x07: 19200,
    0x08: 14400,
    0x09: 9600,
    0x0B: 4800,
}
SUPPORTED_BAUDS: tuple[int, ...] = tuple(sorted(set(BAUD_CODES.values())))


def baud_code(baud: int) -> int:
    """The SetBaudrate code for ``baud``; ValueError naming the supported rates otherwise."""
    for code, value in BAUD_CODES.items():
        if value == baud:
            return code
    raise ValueError(f'baud rate {baud} is not an Xsens rate; supported: {SUPPORTED_BAUDS}')


class OptionFlag(IntFlag):
    """SetOptionFlags bits (payload: set-mask u32, clear-mask u32)."""

    DISABLE_AUTO_STORE = 0x00000001
    DISABLE_AUTO_MEASUREMENT = 0x00000002
    ENABLE_BEIDOU = 0x00000004
    ENABLE_AHS = 0x00000010
    ENABLE_ORIENTATION_SMOOTHER = 0x00000020
    ENABLE_CONFIGURABLE_BUS_ID = 0x00000040
    ENABLE_IN_RUN_COMPASS_CALIBRATION = 0x00000080
    ENABLE_CONFIG_MESSAGE_AT_STARTUP = 0x00000200
    ENABLE_POSITION_VELOCITY_SMOOTHER = 0x00000800
    ENABLE_CONTINUOUS_ZRU = 0x00001000


class Precision(IntEnum):
    """Low two bits of a data identifier: number format of real-valued data."""

    FLOAT32 = 0x0
    FP1220 = 0x1
    FP1632 = 0x2
    FLOAT64 = 0x3


PRECISION_MASK = 0x0003
PRECISION_SIZE: dict[int, int] = {
    Precision.FLOAT32: 4,
    Precision.FP1220: 4,
    Precision.FP1632: 6,
    Precision.FLOAT64: 8,
}


class CoordinateSystem(IntEnum):
    """Bits 2-3 of a data identifier: frame of orientation, free acceleration and velocity."""

    ENU = 0x0
    NED = 0x4
    NWU = 0x8


COORDINATE_MASK = 0x000C
FORMAT_MASK = PRECISION_MASK | COORDINATE_MASK
TYPE_MASK = 0xFFF0  # data identifier without its format bits
RATE_MAX = 0xFFFF  # output-configuration rate meaning "every packet"


class Xdi(IntEnum):
    """MTData2 data identifiers (format bits clear), as an MTi-G-700 sends them."""

    TEMPERATURE = 0x0810
    UTC_TIME = 0x1010
    PACKET_COUNTER = 0x1020
    ITOW = 0x1030
    GNSS_AGE = 0x1040
    PRESSURE_AGE = 0x1050
    SAMPLE_TIME_FINE = 0x1060
    SAMPLE_TIME_COARSE = 0x1070
    FRAME_RANGE = 0x1080
    QUATERNION = 0x2010
    ROTATION_MATRIX = 0x2020
    EULER_ANGLES = 0x2030
    BARO_PRESSURE = 0x3010
    DELTA_V = 0x4010
    ACCELERATION = 0x4020
    FREE_ACCELERATION = 0x4030
    ACCELERATION_HR = 0x4040
    ALTITUDE_MSL = 0x5010
    ALTITUDE_ELLIPSOID = 0x5020
    POSITION_ECEF = 0x5030
    LAT_LON = 0x5040
    GNSS_PVT_DATA = 0x7010
    GNSS_SAT_INFO = 0x7020
    RATE_OF_TURN = 0x8020
    DELTA_Q = 0x8030
    RATE_OF_TURN_HR = 0x8040
    GPS_DOP = 0x8830
    GPS_SOL = 0x8840
    GPS_TIME_UTC = 0x8880
    GPS_SV_INFO = 0x88A0
    RAW_ACC_GYR_MAG_TEMP = 0xA010
    RAW_GYRO_TEMP = 0xA020
    MAGNETIC_FIELD = 0xC020
    VELOCITY_XYZ = 0xD010
    STATUS_BYTE = 0xE010
    STATUS_WORD = 0xE020


# Sample time fine: 10 kHz ticks; the MTi-G-700 resets it at midnight (one day of ticks).
SAMPLE_TIME_FINE_HZ = 10_000
SAMPLE_TIME_FINE_WRAP = 24 * 3600 * SAMPLE_TIME_FINE_HZ


class StatusFlag(IntFlag):
    """Status word bits (MTData2 0xE020) the driver reports; the status byte is bits 0-7."""

    SELF_TEST = 1 << 0
    FILTER_VALID = 1 << 1
    GNSS_FIX = 1 << 2
    CLIP_ACC_X = 1 << 8
    CLIP_ACC_Y = 1 << 9
    CLIP_ACC_Z = 1 << 10
    CLIP_GYR_X = 1 << 11
    CLIP_GYR_Y = 1 << 12
    CLIP_GYR_Z = 1 << 13
    CLIP_MAG_X = 1 << 14
    CLIP_MAG_Y = 1 << 15
    CLIP_MAG_Z = 1 << 16
    CLIPPING = 1 << 19  # any sensor clipped in this sample
    SYNC_IN = 1 << 21
    SYNC_OUT = 1 << 22


CLIP_ACC_MASK = StatusFlag.CLIP_ACC_X | StatusFlag.CLIP_ACC_Y | StatusFlag.CLIP_ACC_Z
CLIP_GYR_MASK = StatusFlag.CLIP_GYR_X | StatusFlag.CLIP_GYR_Y | StatusFlag.CLIP_GYR_Z
CLIP_MAG_MASK = StatusFlag.CLIP_MAG_X | StatusFlag.CLIP_MAG_Y | StatusFlag.CLIP_MAG_Z

# MTi magnetic field output is in arbitrary units normalised to the local earth field at the
# device's magnetic field mapping; the driver scales by this (a parameter) to get tesla.
MAGNETIC_FIELD_AU_TESLA = 50e-6

# Largest output rate per data type of an MTi-G-700 (other types: 400 Hz).
MAX_RATE_HZ: dict[int, int] = {
    Xdi.TEMPERATURE: 1,
    Xdi.BARO_PRESSURE: 50,
    Xdi.MAGNETIC_FIELD: 100,
    Xdi.ACCELERATION_HR: 1000,
    Xdi.RATE_OF_TURN_HR: 1000,
    Xdi.GNSS_PVT_DATA: 4,
    Xdi.GNSS_SAT_INFO: 4,
}
DEFAULT_MAX_RATE_HZ = 400
