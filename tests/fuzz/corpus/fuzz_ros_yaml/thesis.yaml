# thesis format
resolution: 0.05
occ_thresh_min: 200
occ_thresh_max: 255
