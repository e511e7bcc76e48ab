# What the (synthetic) operator's hand does with the VR controller, already mapped
# into the robot's world frame (the controller-to-gripper mapping of §3.2).
std_msgs/Header header            # frame_id: "world"
geometry_msgs/Pose pose           # where the hand puts the gripper wrist, world frame
float32 trigger                   # analogue trigger travel in [0, 1]
bool trigger_pressed              # trigger past its click point (the grasp command)
