# The command the gripper world executes: where the wrist should go and whether
# the fingers close. Published by the arbitration node (blended or pass-through).
std_msgs/Header header            # stamp: time of the user command it derives from; frame_id: "world"
geometry_msgs/Pose pose           # target wrist pose, world frame
bool grasp                        # true: close the fingers
