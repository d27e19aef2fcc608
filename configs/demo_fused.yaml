# The demo (configs/demo.yaml) measuring with the LiDAR and a depth camera (issue 13): half the
# house's small obstacles are table tops the LiDAR's plane passes over, a simulated D435 sees them,
# and each measurement is a four-pivot panorama fused with the scan. Slower than the demo (four
# pivots a measurement): a few minutes of wall clock to the goal.
#   mkdir -p build/demo && build/bin/cmnd --config configs/demo_fused.yaml --goal 10 20 --exit-when-arrived
# Every key, its unit, default and range: docs/config.md.

hal:
  kind: sim
  sim:
    world: maps/aws_small_house.yaml
    registration: maps/aws_small_house_0.4m.reg.yaml
    time_scale: 10
    seed: 7
    depth_camera: true        # a D435 decimated to 212 x 120, level at camera_height_m
    camera_height_m: 0.6
    invisible_fraction: 0.5   # of the small obstacles: table tops to the camera, nothing to the LiDAR

map:
  coarse: maps/aws_small_house_0.4m.cmap

perception:
  mode: fused                 # lidar | depth | fused
  obstacle_memory_s: 30       # the camera's obstacles stay in the obstacle stop this long

status:
  socket: ../build/demo/cmnd-fused.sock
  group: ""
