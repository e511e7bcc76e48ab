# The scene as the operator sees it on the screen, published by the world at its
# publish rate and latched (transient local) so late joiners get the last one.
std_msgs/Header header          # stamp: sim time of the world state; frame_id: "world"

# display: what the screen shows besides the scene (paper §3.2 trial protocol)
uint8 DISPLAY_REST=0            # rest period: nothing to do
uint8 DISPLAY_FIXATION=1        # fixation cross: bring the controller back to the rest pose
uint8 DISPLAY_CUE=2             # the coloured disk is shown: do the task
uint8 DISPLAY_DONE=3            # trial over (released / failed), waiting for the next rest

uint32 trial_id                 # 0 before the first trial
string scene_name               # scene file stem, e.g. "lined_up"
string configuration            # "lined_up", "triangle", or a scene's own name
uint8 display                   # DISPLAY_*
geometry_msgs/Pose viewer_pose  # the operator's viewpoint (the virtual camera that renders the screen), world frame; looks along its +x axis, +z up
float64 viewer_hfov             # horizontal field of view of the screen as seen by the operator, radians
geometry_msgs/Pose rest_pose    # where the controller/gripper must be during fixation, world frame
SceneObject[] objects           # pickables, place targets, the effector, static scenery
