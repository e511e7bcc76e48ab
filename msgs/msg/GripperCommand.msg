# The command the gripper world executes: where the gripper should go and whether
# the fingers close. Published by the arbitration node (blended or pass-through).
# The world clamps it to the scene's workspace and rejects non-finite values.
std_msgs/Header header            # stamp: time of the user command it derives from; frame_id: "world"
geometry_msgs/Pose pose           # target TCP pose (midpoint between the fingertips, docs/CONVENTIONS.md), world frame
bool grasp                        # true: close the fingers
