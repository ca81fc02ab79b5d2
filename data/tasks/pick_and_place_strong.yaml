# The second guidance design of the simulated teleoperation session (vfix teleop --sim --task
# data/tasks/pick_and_place_strong.yaml): the goal as the hole's axis (pick_and_place_axis.yaml)
# and the guidance three times as strong, beyond the paper's ratio (the fixtures' pull reaches about
# 22 % of the ~9 N the wrist carries while holding), to measure what stronger guidance buys.
# Units: N, m, s. Base frame: x forward, y left, z up.
fixtures:
  saturation_N: 2.7        # total guidance; about 22 % of the ~9 N the wrist carries while holding
  capture_radius_m: 0.02
  blend_time_s: 0.2
  tool_radius_m: 0.01
  goal_attracts_held_end: true  # holding: the fixture pulls on the held bolt's lower end, not on the tool
  profile:
    gain_N: 2.4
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
