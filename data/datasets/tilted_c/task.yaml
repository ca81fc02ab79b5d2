# This dataset's task: the fixture's size, as its user would know it; merged over the default
# task (data/tasks/default.yaml). vfix detect DIR reads it when no --task is given.
perception:
  fixture_length_m: 0.0600
  fixture_width_m: 0.0450
  fixture_height_m: 0.0300
