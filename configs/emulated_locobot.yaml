# The thesis's robot, a LoCoBot (Kobuki base + RPLIDAR A2), with its devices emulated byte for
# byte on this machine, so the real drivers run end to end without the hardware:
#   build/bin/cmn-hw emulate --config configs/emulated_locobot.yaml     (one terminal: the devices)
#   build/bin/cmnd --config configs/emulated_locobot.yaml --goal 10 20  (another: the daemon)
# tools/run-emulated-demo does both. cmnd reads the Kobuki and the RPLIDAR through ptys at the
# ports below, exactly as it reads /dev/kobuki and /dev/rplidar on the robot (configs/locobot.yaml);
# the emulators put the simulator's world (hal.emulator) behind them, in real time. The RealSense is
# off: its emulator lives inside the tests (a V4L2 node cannot be emulated across processes).
# Every key, its unit, default and range: docs/config.md.

hal:
  kind: devices
  base: kobuki
  usb_hotplug: false          # ptys are not USB devices: an unplug shows as a read error at once
  kobuki:
    port: ../build/emulated/kobuki     # relative to this file
  rplidar:
    port: ../build/emulated/rplidar
    mount_yaw_deg: 180                 # the device's 0 degrees points backwards, as mounted on a LoCoBot
  emulator:
    world: maps/aws_small_house.yaml
    registration: maps/aws_small_house_0.4m.reg.yaml
    seed: 7
    start: [-0.3, 1.5, 0.6]            # x_m, y_m, yaw_rad in the world; cmnd is not told
    rplidar_model: a2m8

map:
  coarse: maps/aws_small_house_0.4m.cmap
  cell_size_hint_m: 0.4
  scale: known   # the map was derived at 0.4 m: these real-time tests do not spend time on the scale

status:
  socket: ../build/emulated/cmnd.sock
  group: ""   # owner-only: root and the daemon's own user may send motion commands
