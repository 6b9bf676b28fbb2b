# A small CI scene: a 12 m corridor with a side room through one door.
# Ten markers on the corridor walls; the robot walks the corridor and turns back.
name: corridor_small
materials:
  - {name: corridor_wall, family: posters, color: [0.72, 0.70, 0.66], tile_m: 3.0, seed: 21}
  - {name: room_wall, family: brick, color: [0.60, 0.36, 0.28], tile_m: 2.0, seed: 22}
spaces:
  - id: corridor
    kind: corridor
    min: [0.0, 0.0]
    max: [12.0, 2.2]
    height: 2.6
    materials: {walls: corridor_wall}
    doors:
      - {wall: north, along: 8.0, width: 0.9, height: 2.05}
  - id: office
    kind: room
    min: [6.5, 2.2]
    max: [10.5, 6.0]
    height: 2.6
    materials: {walls: room_wall}
markers:
  dictionary: DICT_APRILTAG_36h11
  size: 0.17
  margin_cells: 2
  list:
    - {id: 1, wall: corridor/north, along: 1.5, height: 1.15}
    - {id: 2, wall: corridor/south, along: 2.5, height: 1.20}
    - {id: 3, wall: corridor/north, along: 4.0, height: 1.10}
    - {id: 4, wall: corridor/south, along: 5.0, height: 1.15}
    - {id: 5, wall: corridor/north, along: 6.3, height: 1.20}
    - {id: 6, wall: corridor/south, along: 7.5, height: 1.10}
    - {id: 7, wall: corridor/north, along: 9.5, height: 1.15}
    - {id: 8, wall: corridor/south, along: 10.0, height: 1.20}
    - {id: 9, wall: corridor/east, along: 1.1, height: 1.15}
    - {id: 10, wall: office/north, along: 8.5, height: 1.20}
rooms:
  - {id: 1, name: corridor, kind: corridor, walls: [corridor/north, corridor/south]}
camera:
  exposure_s: 0.008
  readout_s: 0.02
trajectory:
  speed: 0.8
  mount_height: 0.75
  mount_pitch_deg: 8
  waypoints:
    - [0.8, 1.1]
    - [2.8, 1.1]
    - {turn_deg: 90}         # look at the north wall (markers 1, 3)
    - {pause_s: 0.5}
    - {turn_deg: -180}       # and at the south wall (markers 2, 4)
    - {turn_deg: 90}
    - [10.5, 1.1]
    - {turn_deg: 180}        # sweeps the east wall (marker 9)
    - [6.0, 1.1]
    - {turn_deg: -90}        # faces the south wall (marker 6)
    - {pause_s: 0.5}
