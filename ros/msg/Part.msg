# One part the camera side found. SI units, in the frame of the PartSet's header (REP 103).
int32 track_id                  # stable over frames, unique within a PartSet
string class_name               # a class of the task file: "bolt", "fixture", ...
geometry_msgs/Point position    # the reference point [m]: a bolt's top centre, the fixture's hole
bool has_pose                   # true when pose holds a 6-DoF pose (the fixture's footprint, CAD matching)
geometry_msgs/Pose pose
string mesh_resource            # the part's CAD model (file:// URI), when the task file gives one
