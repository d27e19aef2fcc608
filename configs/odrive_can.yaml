# A CAN-bus base: two ODrive axes (CAN Simple) on can0 and an RPLIDAR. Bring the interface up
# first (docs/hardware.md: bitrate as set in odrivetool, e.g. 500 kbit/s). Every key:
# docs/config.md. Copy to /etc/cmn/cmnd.yaml and point map.coarse at your own sketch.

hal:
  kind: devices
  base: odrive_can
  usb_hotplug: true
  odrive_can:
    interface: can0
    left_node: 0
    right_node: 1
    wheel_radius_m: 0.0825   # measure yours
    track_width_m: 0.35
    right_mirrored: true
    firmware: "0.5"
    watchdog_timeout_s: 0.5
    # FW 0.5 cannot enable the axis watchdog over CAN: set axis.config.enable_watchdog and
    # watchdog_timeout with odrivetool, save, and then say so here.
    watchdog_set_over_usb: false
  rplidar:
    port: /dev/rplidar

map:
  coarse: maps/aws_small_house_0.4m.cmap   # replace with your own sketch (cmn-map)
  # The robot estimates the map's scale (0.2-1.0 m per cell by default). If you know your sketch's
  # cell size roughly, give it as a prior (it may be off by 2x): cell_size_hint_m: 0.4

status:
  socket: /run/cmnd/cmnd.sock
  group: cmn
