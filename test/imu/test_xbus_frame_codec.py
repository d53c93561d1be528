"""Xbus frames: checksum, standard and extended length, clear errors for broken frames."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from arm_tracking.imu.xbus_frame import FrameError, checksum, decode_frame, encode_frame
from arm_tracking.imu.xbus_ids import Mid, baud_code, error_text
from arm_tracking.imu.xbus_messages import (
    FirmwareRevision,
    OutputSetting,
    decode_baudrate,
    decode_firmware_revision,
    decode_output_configuration,
    describe_message,
    encode_firmware_revision,
    encode_output_configuration,
)


def test_go_to_config_is_the_documented_byte_string():
    # MT Low-Level Communication Protocol: GoToConfig = FA FF 30 00 D1
    assert encode_frame(Mid.GO_TO_CONFIG) == bytes.fromhex('faff3000d1')
    assert encode_frame(Mid.GO_TO_MEASUREMENT) == bytes.fromhex('faff1000f1')
    assert encode_frame(Mid.REQ_DID) == bytes.fromhex('faff0000 01'.replace(' ', ''))


def test_checksum_makes_the_sum_zero():
    body = bytes((0xFF, 0x36, 3, 1, 2, 3))
    assert (sum(body) + checksum(body)) & 0xFF == 0


@given(mid=st.integers(0, 255), payload=st.binary(max_size=600))
def test_frames_round_trip_standard_and_extended(mid, payload):
    frame = encode_frame(mid, payload)
    if len(payload) > 254:
        assert frame[3] == 0xFF and int.from_bytes(frame[4:6], 'big') == len(payload)
    else:
        assert frame[3] == len(payload)
    decoded = decode_frame(frame)
    assert (decoded.mid, decoded.payload) == (mid, payload)


def test_broken_frames_raise_with_the_reason():
    good = encode_frame(Mid.MT_DATA2, b'\x10\x20\x02\x00\x01')
    with pytest.raises(FrameError, match='checksum'):
        decode_frame(good[:-1] + bytes((good[-1] ^ 1,)))
    with pytest.raises(FrameError, match='preamble'):
        decode_frame(b'\x00' + good[1:])
    with pytest.raises(FrameError, match='announces'):
        decode_frame(good + b'\x00')
    with pytest.raises(FrameError, match='exceeds'):
        encode_frame(Mid.MT_DATA2, bytes(3000))


def test_configuration_payloads_round_trip():
    settings = [OutputSetting(0x2010, 400), OutputSetting(0x1020, 0xFFFF)]
    assert decode_output_configuration(encode_output_configuration(settings)) == settings
    with pytest.raises(ValueError, match='multiple of 4'):
        decode_output_configuration(b'\x00\x01\x02')
    rev = FirmwareRevision(1, 8, 2, 38, 82012)
    assert decode_firmware_revision(encode_firmware_revision(rev)) == rev
    assert str(decode_firmware_revision(b'\x01\x02\x03')) == '1.2.3'
    assert decode_baudrate(bytes((baud_code(460800),))) == 460800
    with pytest.raises(ValueError, match='not an Xsens rate'):
        baud_code(123456)


def test_error_message_describes_data_overflow():
    described = describe_message(Mid.ERROR, b'\x29')
    assert described['message'] == 'Error' and described['code'] == 0x29
    assert 'baud' in described['text'] and described['text'] == error_text(0x29)
    assert describe_message(Mid.DEVICE_ID, bytes.fromhex('077002a1'))['device_id'] == '077002A1'
    assert describe_message(Mid.PRODUCT_CODE, b'MTi-G-700\0\0')['product_code'] == 'MTi-G-700'
