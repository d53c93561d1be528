"""IMU protocols and the driver's pure logic (no rclpy): Xsens Xbus / MTData2, the home-made
Bluetooth IMU's line protocol, WitMotion frames, device-clock stamping and REP 145 covariances.

Module map (one job each):
  protocols/      the registry of wire protocols (xbus, line, witmotion): one module each
  xbus_ids        protocol constants (message ids, errors, baud codes, data ids, flags)
  xbus_frame      frame encode/decode and checksum
  xbus_messages   configuration payloads and command frames
  mtdata2_types   what each data identifier carries
  mtdata2_decode  MTData2 decoding with per-shape compiled layouts
  mtdata2_encode  MTData2 encoding (simulator, tests)
  enu             NED / NWU -> ENU conversions
  xbus_reader     incremental stream reader with resync and counters
  xbus_config     driver output configuration and required baud rate
  xbus_session    configuring a device over a serial port
  xbus_imu        MTData2 -> ImuSample
  line_protocol   the text line protocol
  witmotion       WitMotion 0x55 frames
  clock_filter    device clock -> host time
  covariance      REP 145 covariance matrices
  serial_link     one port on its own thread: open, configure, read, stamp, reconnect
  link_health     diagnostics level and message
"""
