# cmnd on the built-in simulator: the AWS small house (configs/maps/LICENSE.md) as the world and a
# coarse map derived from it at 0.4 m cells. Every key, its unit, default and range: docs/config.md.
# Installed as /etc/cmn/cmnd.yaml, with the map paths rewritten to /usr/share/cmn/maps (CMakeLists.txt).

hal:
  kind: sim
  sim:
    world: maps/aws_small_house.yaml
    time_scale: 1        # real time
    seed: 1
    registration: maps/aws_small_house_0.4m.reg.yaml   # only for the true cell in `cmnctl metrics`
    # start: [0.0, 0.0, 0.0]   # x_m, y_m, yaw_rad in the world's frame; unset: random free pose

map:
  coarse: maps/aws_small_house_0.4m.cmap
  # The derived map's cells are 0.4 m. The robot estimates the map's scale while it localizes
  # (map.scale estimate): this .cmap records a nominal 0.4 m, which is only its prior (searched
  # from 0.2 to 0.8 m; without one, 0.2-1.0 m). Give map.cell_size_hint_m to override the prior,
  # and `scale: known` as well when the cell size is exact.

control:
  rate_hz: 100

supervisor:
  rate_hz: 5

status:
  socket: /run/cmnd/cmnd.sock
  group: cmn
