# vfix's default task: the paper's bolt pick-and-place. These values equal the built-in defaults
# (a test checks it); copy this file to change them. Units: N, m, s. Base frame: x forward, y left, z up.
fixtures:
  saturation_N: 10.0       # limit on the total guidance force (the Omega 7 gives 12 N continuous)
  capture_radius_m: 0.02   # closing the gripper this close to a graspable part grasps it
  blend_time_s: 0.2        # a phase switch blends the old field into the new one over this time
  tool_radius_m: 0.01      # the tool is a sphere of this radius for mesh and occupancy fixtures
  goal_attracts_held_end: false  # holding: the goal pulls on the held part's lower end (its height below the tool)
  profile:                 # every class starts from this profile
    gain_N: 3.0            # K: force at the surface / at the core edge scale
    length_m: 0.02         # lambda: F = K exp(-d / lambda)
    core_radius_m: 0.004   # inside, a linear spring of matching force (no chatter on the target)
    range_m: 0.08          # beyond it the force is 0; the outer half tapers smoothly
  classes:                 # roles: attract, repel or none; per-class gain_N, length_m, core_radius_m, range_m
    bolt:
      free: attract        # phase FREE: all bolts attract
      holding: repel       # phase HOLDING(id): the other bolts repel (the held one does nothing)
      graspable: true
    fixture:
      free: none
      holding: attract     # the goal, while a bolt is held
      graspable: false
      attract_to: point    # point: its reference point; axis: the half-line down from it (a hole: never pulls back up)
      exclusion_radius_m: 0.045  # the occupancy fixture leaves this much room around it (0: occupancy's default)
  occupancy:               # occupied space that is no known part repels
    enabled: true
    gain_N: 2.0
    length_m: 0.01
    core_radius_m: 0.0
    range_m: 0.04
    exclusion_radius_m: 0.03   # around each part's reference point (vertical cylinder)...
    exclusion_above_m: 0.02    # ...up to this far above it
    cell_m: 0.01               # distance grid cell (node distances are exact to the voxels)
