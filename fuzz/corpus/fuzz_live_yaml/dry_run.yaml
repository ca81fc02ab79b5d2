# The hardware-in-the-loop dry run: every device is a simulated peer started by vfix on this
# machine and spoken to through the real driver and protocol (FRI over UDP, the Force Dimension
# SDK's functions from the tests' fake libdhd.so, RDT over UDP, Modbus TCP, GigE Vision on the
# loopback interface). Run: vfix teleop --config data/live/dry_run.yaml --duration 5 --out DIR
# (after ./scripts/build.sh, which builds the fake libdhd.so). Paths are relative to this file.
task: ../tasks/pick_and_place.yaml
calibration: ../datasets/table_a/calib      # 1292x964, the simulated stereo rig's
duration_s: 5
frames:
  T_tool_camera:                            # left optical frame in the tool frame (hand-eye)
    translation_m: [0.06, 0.0, -0.20]        # tool z points down from the flange: 20 cm above the TCP, 6 cm ahead
    rpy_deg: [0, 0, 90]                      # looking along the tool z, image up = tool x
  R_tool_sensor: {rpy_deg: [0, 0, 0]}
limits:
  position_scale: 4.5
  workspace_lo_base_m: [0.25, -0.35, 0.02]
  workspace_hi_base_m: [0.75, 0.35, 0.45]
  max_master_force_N: 12
  slave_timeout_ms: 10                      # at least two FRI cycles
devices:
  arm:     {driver: sim-krc, cycle_ms: 5}
  master:  {driver: force-dimension, library: ../../build/drivers/fake_dhd/libdhd.so}
  wrist:   {driver: sim-netft}
  gripper: {driver: sim-robotiq}
  cameras: {driver: sim-gige, frame_rate_hz: 30}
