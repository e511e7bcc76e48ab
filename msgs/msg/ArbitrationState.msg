# What the arbitration node did with one command (for recording and evaluation).
std_msgs/Header header

uint8 MODE_OFF=0                  # pure teleoperation: user's command passed through
uint8 MODE_BLEND=1                # linear policy blending toward the most likely goal
uint8 MODE_EXPECTED=2             # blending toward the probability-weighted goal (all goals)

uint8 mode                        # MODE_* in effect for this command
string mode_name
float64 alpha                     # assistance weight in [0, 1): command = (1 - alpha) user + alpha assist
string assisted_goal              # intent name assisted toward ("" when none)
int32 assisted_goal_index         # index into the estimate's intents, -1 when none
geometry_msgs/Pose assist_pose    # the assistance pose (valid when alpha > 0)
geometry_msgs/Pose user_pose      # the user's commanded pose
geometry_msgs/Pose command_pose   # the pose sent to the world
bool estimate_stale               # true: no fresh estimate (deadline / liveliness), assistance off
bool clamped                      # true: the command was clamped to the workspace or speed limit
string reason                     # why alpha has its value
