world: aws_small_house.yaml
coarse: aws_small_house_0.4m.cmap
affine:
  - [2.5, 0, 25.25]
  - [0, -2.5, 15.25]
