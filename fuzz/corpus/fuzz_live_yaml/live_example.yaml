# vfix's live session on the paper's hardware (vfix teleop --config live.yaml --out DIR;
# vfix devices --config live.yaml probes each device). Units SI, frames REP 103 (base: x forward,
# y left, z up); paths relative to this file. Every key is checked: an unknown or missing one,
# an empty workspace, a force limit above the Omega 7's 12 N or a slave timeout shorter than two
# FRI cycles is refused with the file, line and field.
task: ../tasks/pick_and_place.yaml
calibration: /etc/vfix/stereo_calib          # left.yaml + right.yaml (ROS), or intrinsics.yml + extrinsics.yml (vfix calibrate)
duration_s: 0                                # 0: until Ctrl-C
frames:
  T_tool_camera:                             # the left camera's optical frame in the tool frame (hand-eye calibration)
    translation_m: [0.06, 0.0, -0.20]        # tool z points down from the flange: 20 cm above the TCP, 6 cm ahead
    rpy_deg: [0, 0, 90]                    # or matrix: [[..], [..], [..]]
  R_tool_sensor: {rpy_deg: [0, 0, 0]}        # the Net F/T's frame in the tool frame
limits:
  position_scale: 4.5                        # tool motion per handle motion
  workspace_lo_base_m: [0.25, -0.35, 0.02]   # the tool's set-point stays in this box
  workspace_hi_base_m: [0.75, 0.35, 0.45]
  max_master_force_N: 12
  slave_timeout_ms: 10                       # master force to zero when the arm's state is older
  camera_timeout_ms: 500                     # no stereo pair for this long ends the session
devices:
  arm:     {driver: fri, port: 49938, cycle_ms: 5}          # the KRC runs drivers/fri/vfix_fri.src
  master:  {driver: force-dimension, library: libdhd.so}     # Force Dimension's SDK (dlopen); device_id: -1 = first
  wrist:   {driver: netft, host: 192.168.1.1, counts_per_force: 1000000, counts_per_torque: 1000000}
  gripper: {driver: robotiq, transport: tcp, host: 192.168.1.11, port: 502}   # or transport: rtu, device: /dev/ttyUSB0
  cameras: {driver: aravis, left_id: "Allied Vision-Mako G-125C-LEFT", right_id: "Allied Vision-Mako G-125C-RIGHT",
            trigger: hardware, pixel_format: BayerRG8, exposure_us: 8000}
