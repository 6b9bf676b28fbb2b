# A small CI scene for the marker front end: a room whose north wall carries eight
# markers; the robot strafes along it facing the wall (heading hold), at about 2 m and
# then at about 1 m, so markers are in view at many distances and angles.
name: marker_wall_small
materials:
  - {name: gallery_wall, family: plaster, color: [0.70, 0.70, 0.67], contrast: 1.5, seed: 31}
  - {name: side_wall, family: noise, color: [0.62, 0.60, 0.56], seed: 32}
spaces:
  - id: gallery
    kind: room
    min: [0.0, 0.0]
    max: [8.0, 5.0]
    height: 2.7
    materials: {walls: side_wall, north: gallery_wall}
markers:
  dictionary: DICT_APRILTAG_36h11
  size: 0.17
  margin_cells: 2
  list:
    - {id: 11, wall: gallery/north, along: 1.0, height: 1.10}
    - {id: 12, wall: gallery/north, along: 1.9, height: 1.30}
    - {id: 13, wall: gallery/north, along: 2.8, height: 1.00}
    - {id: 14, wall: gallery/north, along: 3.7, height: 1.25}
    - {id: 15, wall: gallery/north, along: 4.6, height: 1.05}
    - {id: 16, wall: gallery/north, along: 5.5, height: 1.20}
    - {id: 17, wall: gallery/north, along: 6.4, height: 1.10}
    - {id: 18, wall: gallery/north, along: 7.3, height: 1.30}
    - {id: 19, wall: gallery/west, along: 3.5, height: 1.15}
    - {id: 20, wall: gallery/east, along: 3.5, height: 1.15}
rooms:
  - {id: 2, name: gallery, kind: room, walls: [gallery/north, gallery/south, gallery/west, gallery/east]}
camera:
  exposure_s: 0.008
  readout_s: 0.02
trajectory:
  heading: hold
  hold_heading_deg: 90
  speed: 0.6
  mount_height: 0.75
  mount_pitch_deg: 10
  mount_forward: 0.3
  waypoints:
    - [1.0, 2.4]
    - [7.0, 2.4]
    - [7.0, 3.4]
    - [1.0, 3.4]
