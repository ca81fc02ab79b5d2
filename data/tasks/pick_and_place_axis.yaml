# The simulated teleoperation session's task with the goal as the hole's axis (vfix teleop --sim
# --task data/tasks/pick_and_place_axis.yaml): pick_and_place.yaml, but while a bolt is held the
# fixture attracts its lower end towards the half-line down the hole's axis rather than the hole's
# top centre, so an end already in the hole is centred and never pulled back up. The guidance's
# strength is the paper's (under 10 % of the ~9 N the wrist carries while holding).
# Units: N, m, s. Base frame: x forward, y left, z up.
fixtures:
  saturation_N: 0.9        # total guidance; while holding it stays under 10 % of the ~9 N the wrist carries
  capture_radius_m: 0.02
  blend_time_s: 0.2
  tool_radius_m: 0.01
  goal_attracts_held_end: true  # holding: the fixture pulls on the held bolt's lower end, not on the tool
  profile:
    gain_N: 0.8
    length_m: 0.02
    core_radius_m: 0.004
    range_m: 0.08
  classes:
    bolt:
      free: attract
      holding: repel
      graspable: true
    fixture:
      free: none
      holding: attract
      graspable: false
      attract_to: axis     # holding: towards the half-line down the hole's axis (never pulls the end back up)
      exclusion_radius_m: 0.045
  occupancy:
    enabled: false
perception:                # what the user knows of their fixture (the simulated world's block); stereo refines its height
  fixture_length_m: 0.06
  fixture_width_m: 0.045
  fixture_height_m: 0.03
