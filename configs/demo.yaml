# The README's demo (tools/run-demo): configs/sim.yaml's robot and maps, ten times faster than real
# time, from a fixed start with an unknown heading, and a status socket only this account (and
# root) may drive: no group, so it runs as any user. Every key, its unit, default and range:
# docs/config.md.

hal:
  kind: sim
  sim:
    world: maps/aws_small_house.yaml
    registration: maps/aws_small_house_0.4m.reg.yaml
    time_scale: 10
    seed: 7
    # no start: a random free pose (and heading) drawn from the seed

map:
  coarse: maps/aws_small_house_0.4m.cmap
  # No cell size is configured: the robot estimates the map's scale while it localizes, from the
  # .cmap's recorded 0.4 m as a prior only (searched from 0.2 to 0.8 m); `cmnctl status` shows it.

status:
  # Relative to this file: build/demo/ of the checkout (tools/run-demo creates it), not the
  # world-writable /tmp. tools/run-demo passes the same path with --socket.
  socket: ../build/demo/cmnd.sock
  group: ""   # owner-only: root and the daemon's own user may send motion commands
