# A CAN-bus base (two ODrive axes speaking CAN Simple, FW 0.5) and an RPLIDAR A2, emulated on this
# machine: the ODrive pair on an AF_UNIX SOCK_SEQPACKET socket that carries the same 16-byte
# struct can_frame records as SocketCAN (this kernel has no PF_CAN), the RPLIDAR on a pty.
#   build/bin/cmn-hw emulate --config configs/emulated_odrive.yaml
#   build/bin/cmnd --config configs/emulated_odrive.yaml --goal 10 20
# On the robot the interface is can0 (configs/odrive_can.yaml). Every key: docs/config.md.

hal:
  kind: devices
  base: odrive_can
  usb_hotplug: false
  odrive_can:
    interface: unix:../build/emulated/odrive.sock   # relative to this file
    left_node: 0
    right_node: 1
    wheel_radius_m: 0.0825
    track_width_m: 0.35
    right_mirrored: true
    firmware: "0.5"
    watchdog_timeout_s: 0.5
    watchdog_set_over_usb: true      # the emulated FW 0.5 axes run their watchdog as odrivetool left it
  rplidar:
    port: ../build/emulated/rplidar
  emulator:
    world: maps/aws_small_house.yaml
    registration: maps/aws_small_house_0.4m.reg.yaml
    seed: 7
    start: [-0.3, 1.5, 0.6]
    rplidar_model: a2m8

map:
  coarse: maps/aws_small_house_0.4m.cmap
  cell_size_hint_m: 0.4
  scale: known   # the map was derived at 0.4 m: these real-time tests do not spend time on the scale

status:
  socket: ../build/emulated/cmnd.sock
  group: ""
