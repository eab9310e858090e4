# The paper's experiment (Trigatti et al.), on sprayplan's built-in painter6.
# One cubic B-spline (chord-length parameter, SciPy's default end conditions) through 17
# waypoints: a painting raster of four horizontal strokes about 2.0 m wide, 0.25 m apart,
# each pinned by two waypoints 0.12 m from its ends, joined by the spline's U-turns
# (the short vertical moves), plus a lead-out; 9.16 m long, in the vertical plane
# x = 2.0 m, centred 1.15 m high and 0.3 m to the side. Gun axis normal to the plane
# (pointing +x). At a constant 1 m/s joint 3 would need 2.6x its acceleration limit in
# the U-turns; the planner slows down there only.
robot: painter6
seed_q_deg: [0, 30, 0, -40, 60, -40]
limits:
  speed: 1.0                     # m/s
  joint_acceleration_deg: 540    # deg/s^2, every joint
sample_time: 0.004               # s
output_dt: 0.004                 # s
path:
  waypoints:
    - {xyz: [2.000, -0.7165, 1.525], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.5945, 1.525], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.1945, 1.525], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.3165, 1.525], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.3165, 1.275], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.1945, 1.275], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.5945, 1.275], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.7165, 1.275], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.7165, 1.025], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.5945, 1.025], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.1945, 1.025], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.3165, 1.025], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.3165, 0.775], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, 1.1945, 0.775], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.5945, 0.775], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.7165, 0.775], rpy_deg: [0, 90, 0]}
    - {xyz: [2.000, -0.8665, 0.775], rpy_deg: [0, 90, 0]}
