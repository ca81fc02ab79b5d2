# The control side's state for RViz and rosbag record, sampled from the 1 kHz loop (SI units).
Header header                           # stamp: when sampled; frame_id: the base frame
string phase                            # free, holding:<track id> or holding:unseen
float64 guidance_weight                 # 1 with fresh parts, fading to 0 when they stop
float64 parts_age_s                     # since the last new FixtureSet
geometry_msgs/Vector3 guidance_force    # the guidance force on the operator's hand [N], base frame
geometry_msgs/Point tool_position       # [m], base frame
float64 master_tank_J                   # the energy tanks' levels [J]
float64 slave_tank_J
