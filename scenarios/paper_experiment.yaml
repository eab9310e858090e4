# The paper's experiment (Trigatti et al.), on sprayplan's built-in painter6.
# One cubic B-spline through 17 waypoints: a painting raster of four horizontal strokes
# (1.9 m wide, 0.25 m apart, joined by short vertical U-turns) in the vertical plane
# x = 2.0 m, centred 1.1 m high and 0.3 m to the side; 9.18 m long. Gun axis normal to
# the plane (pointing +x). At a constant 1 m/s joints 3-5 would need up to 14x their
# acceleration limit in the U-turns: the planner slows down there only.
robot: painter6
seed_q_deg: [0, 30, 0, -40, 60, -40]
limits:
  speed: 1.0                     # m/s
  joint_acceleration_deg: 540    # deg/s^2, every joint
sample_time: 0.004               # s
output_dt: 0.004                 # s
path:
  waypoints:
    - {xyz: [2.000, -0.800, 1.475], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.650, 1.475], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 0.300, 1.475], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.250, 1.475], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.375, 1.350], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.250, 1.225], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 0.300, 1.225], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.650, 1.225], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.775, 1.100], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.650, 0.975], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 0.300, 0.975], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.250, 0.975], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.375, 0.850], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.250, 0.725], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 0.300, 0.725], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.650, 0.725], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.800, 0.725], rpy_deg: [0, 90, 0]}
