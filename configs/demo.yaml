# The README's demo (tools/run-demo): configs/sim.yaml's robot and maps, ten times faster than real
# time, from a fixed start with an unknown heading, and a status socket any local user of this
# account may drive (no group). Every key, its unit, default and range: docs/config.md.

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
  cell_size_hint_m: 0.4

status:
  socket: /tmp/cmnd-demo.sock   # tools/run-demo passes its own with --socket
  group: root   # a group every machine has; the daemon's own user may always send motion commands
