image_width: 1292
image_height: 964
camera_name: left
camera_matrix:
  rows: 3
  cols: 3
  data: [1324.28411618, 0, 645.5, 0, 1324.28411618, 481.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0, 0, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [1324.28411618, 0, 645.5, 0, 0, 1324.28411618, 481.5, 0, 0, 0, 1, 0]
