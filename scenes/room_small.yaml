# A small CI scene for rooms: one four-wall office (5 x 4 m) with three markers on each
# wall, walked once round the inside facing along the path (four corners, each a turn of
# 90 degrees) and back to the start, so the first markers are seen again at the end (a
# revisit). Textured walls (posters, brick, panelling, speckle) so that keypoints carry
# the track between the markers; about 500 frames at 30 frames/s.
name: room_small
materials:
  - {name: office_posters, family: posters, color: [0.72, 0.70, 0.66], tile_m: 3.0, seed: 41}
  - {name: office_brick, family: brick, color: [0.60, 0.36, 0.28], tile_m: 2.0, seed: 42}
  - {name: office_panelling, family: panelling, color: [0.62, 0.47, 0.32], tile_m: 1.5, seed: 43}
  - {name: office_speckle, family: speckle, color: [0.60, 0.58, 0.55], tile_m: 1.0, seed: 44}
spaces:
  - id: office
    kind: room
    min: [0.0, 0.0]
    max: [5.0, 4.0]
    height: 2.7
    materials: {north: office_posters, west: office_brick, east: office_panelling, south: office_speckle}
markers:
  dictionary: DICT_APRILTAG_36h11
  size: 0.17
  margin_cells: 2
  list:
    - {id: 31, wall: office/north, along: 1.2, height: 1.15}
    - {id: 32, wall: office/north, along: 2.5, height: 1.30}
    - {id: 33, wall: office/north, along: 3.8, height: 1.05}
    - {id: 34, wall: office/east, along: 1.0, height: 1.20}
    - {id: 35, wall: office/east, along: 2.0, height: 1.05}
    - {id: 36, wall: office/east, along: 3.0, height: 1.25}
    - {id: 37, wall: office/south, along: 1.2, height: 1.10}
    - {id: 38, wall: office/south, along: 2.5, height: 1.25}
    - {id: 39, wall: office/south, along: 3.8, height: 1.15}
    - {id: 40, wall: office/west, along: 1.0, height: 1.05}
    - {id: 41, wall: office/west, along: 2.0, height: 1.30}
    - {id: 42, wall: office/west, along: 3.0, height: 1.10}
rooms:
  - {id: 3, name: office, kind: room, walls: [office/north, office/south, office/west, office/east]}
camera:
  exposure_s: 0.008
  readout_s: 0.02
trajectory:
  heading: path
  speed: 0.6
  yaw_rate_deg: 40
  mount_height: 0.75
  mount_pitch_deg: 8
  mount_forward: 0.3
  waypoints:
    - [1.2, 1.2]
    - [3.8, 1.2]
    - [3.8, 2.8]
    - [1.2, 2.8]
    - [1.2, 1.2]
    - [2.6, 1.2]
