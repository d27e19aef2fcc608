# The thesis's robot on real hardware: a LoCoBot (Kobuki base, RPLIDAR A2, RealSense D435) with
# the udev rules of systemd/udev/60-cmn.rules installed (/dev/kobuki, /dev/rplidar). Bring-up,
# wiring, permissions and what was tested: docs/hardware.md. Every key: docs/config.md.
# Copy to /etc/cmn/cmnd.yaml and point map.coarse at your own sketch.

hal:
  kind: devices
  base: kobuki
  usb_hotplug: true
  kobuki:
    port: /dev/kobuki
    gyro_heading: true
  rplidar:
    port: /dev/rplidar
    baud: 0                  # A2M8 answers at 115200, A2M12 at 256000: 0 asks at each
    mount_yaw_deg: 180       # measure yours: `cmn-hw rplidar /dev/rplidar` and hold a box in front
    mount_x_m: 0.0
  realsense:
    enabled: true
    serial: ""               # the only D435 attached; give its serial (`cmn-hw list`) when there are two
    width_px: 848
    height_px: 480
    fps: 15
    # Per-unit intrinsics of the 848x480 depth stream (rs-enumerate-devices -c on any machine
    # with librealsense); these are typical D435 values, not yours.
    fx: 421.0
    fy: 421.0
    ppx: 424.0
    ppy: 240.0
    mount_x_m: 0.05
    mount_z_m: 0.55
    mount_pitch_deg: 10

map:
  coarse: maps/aws_small_house_0.4m.cmap   # replace with your own sketch (cmn-map)
  # The robot estimates the map's scale (0.2-1.0 m per cell by default). If you know your sketch's
  # cell size roughly, give it as a prior (it may be off by 2x): cell_size_hint_m: 0.4

status:
  socket: /run/cmnd/cmnd.sock
  group: cmn
