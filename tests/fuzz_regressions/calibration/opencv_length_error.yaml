%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.1240999999999997e+02, 0., 3.1425000000000000e+02, 0.,
       6.1064999999999998e+02, 2.3778000000000000e+02, 0., 0., 1. ]
dist*rtion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   : 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
fps: 30.
rolling_shutter_line