base: &b [0, 0, 0]
image: map.pgm
resolution: 0.05
origin: *b
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
