image: "map.png"
resolution: 0.1
origin: [1.5, -2, 3.14]
negate: true
occupied_thresh: 0.9
free_thresh: 0.25
mode: scale
