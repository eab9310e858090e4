# Generated part hood (tools/gen_parts.py writes hood.stl beside this file), painted by painter6.
robot: painter6
seed_q_deg: [0, 30, 0, -40, 60, -40]
home_q_deg: [0, 0, 10, -40, 60, -40]
part:
  mesh: hood.stl
brush: {fan_width: 0.25, standoff: 0.20, overlap: 0.5, target_thickness_um: 30}
raster: {overspray: 0.10}
gun: {on_delay: 0.03, off_delay: 0.03}
approach: {clearance: 0.15}
limits: {speed: 0.8, joint_acceleration_deg: 540}
