# The scene as the operator sees it on the screen, published by the world at its
# publish rate and latched (transient local) so late joiners get the last one.
std_msgs/Header header          # stamp: sim time of the world state; frame_id: "world"
uint32 trial_id                 # 0 before the first trial
string scene_name               # scene file stem, e.g. "lined_up"
string configuration            # "lined_up", "triangle", or a scene's own name
geometry_msgs/Pose viewer_pose  # the operator's viewpoint (the virtual head/camera looking at the screen scene), world frame; viewer looks along its +x axis, z up
bool cue_visible                # true once the task cue (the coloured disk) is shown
SceneObject[] objects           # pickables, place targets, the effector, static scenery
