# Live use: `docker compose -f docker/compose.yaml up`. Host network and IPC so DDS discovery and
# NatNet multicast (239.255.42.99, ports 1510/1511) reach the container; the IMU serial devices
# are passed through (edit the device list for your machine). rviz needs an X server:
# run `xhost +local:` on the host first.
name: arm_tracking

services:
  live:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: arm_tracking:jazzy
    network_mode: host
    ipc: host
    devices:
      - /dev/ttyUSB0:/dev/ttyUSB0
      - /dev/ttyUSB1:/dev/ttyUSB1
      - /dev/ttyUSB2:/dev/ttyUSB2
    volumes:
      - ./results:/results
    command: >
      ros2 launch arm_tracking live.launch.py use_rviz:=false
      upper_arm_port:=/dev/ttyUSB0 forearm_port:=/dev/ttyUSB1 hand_port:=/dev/ttyUSB2

  rviz:
    image: osrf/ros:jazzy-desktop
    network_mode: host
    ipc: host
    environment:
      - DISPLAY=${DISPLAY}
      - QT_X11_NO_MITSHM=1
    volumes:
      - /tmp/.X11-unix:/tmp/.X11-unix:rw
      - ../config/arm_tracking.rviz:/arm_tracking.rviz:ro
    command: rviz2 -d /arm_tracking.rviz
