image: /home/someone/maps/map.png
resolution: 0.011611161
origin: [0, 0, 0.000000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
