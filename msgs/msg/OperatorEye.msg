# What the (synthetic) operator's eyes do, at the operator model's rate. A real
# eye tracker replaces this stream; the eye_tracker device node adds its error.
std_msgs/Header header            # frame_id: the viewer frame of SceneState.viewer_pose

uint8 MOVEMENT_FIXATION=0
uint8 MOVEMENT_SACCADE=1
uint8 MOVEMENT_BLINK=2
uint8 MOVEMENT_SMOOTH_PURSUIT=3

geometry_msgs/Vector3 direction   # unit gaze direction in the viewer frame (+x forward, z up)
geometry_msgs/Point point_of_regard  # world-frame point the eyes converge on (diagnostic)
uint8 movement                    # MOVEMENT_*
bool eyes_open                    # false during a blink
string fixated                    # operator-model internal: name of the object it means to fixate (diagnostics only; estimators must not use it)
