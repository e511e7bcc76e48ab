# Trial protocol events and ground truth (paper §3.2). Only the world publishes
# this; the intent estimator must never subscribe to it. Reliable, transient local.
std_msgs/Header header

uint8 EVENT_REST=0            # rest period begins (controller may move freely)
uint8 EVENT_FIXATION=1        # fixation cross shown; waiting for the controller at the rest pose
uint8 EVENT_TRIAL_START=2     # cue shown: the pick phase (pick_<pick_target>) begins
uint8 EVENT_GRASP=3           # trigger pressed and the target is held: the place phase (place_<place_target>) begins
uint8 EVENT_GRASP_ATTEMPT=4   # trigger pressed without a hold (a missed grasp attempt)
uint8 EVENT_RELEASE=5         # trigger released while holding
uint8 EVENT_TRIAL_END=6       # outcome known: see success / failure_reason
uint8 EVENT_RESET=7           # world reset by service

uint8 FAILURE_NONE=0
uint8 FAILURE_TOPPLED=1             # the target (or another cylinder) tipped over
uint8 FAILURE_DROPPED=2             # the held cylinder slipped out before a valid release
uint8 FAILURE_FELL_OFF_TABLE=3      # a cylinder left the table
uint8 FAILURE_NO_GRASP_TIMEOUT=4    # no successful grasp before the pick timeout
uint8 FAILURE_PLACE_TIMEOUT=5       # no release at the target before the place timeout
uint8 FAILURE_MISPLACED=6           # released farther than the success radius from the disk
uint8 FAILURE_WRONG_OBJECT=7        # a cylinder other than the target was grasped
uint8 FAILURE_ABORTED=8             # trial stopped by a reset or shutdown
uint8 FAILURE_TOO_MANY_ATTEMPTS=9   # more failed grasp presses than the scene allows (protocol.max_grasp_attempts)

uint32 trial_id
uint8 event                    # EVENT_*
string scene_name
string configuration           # "lined_up", "triangle", ...
int32 pick_target              # index of the cylinder to pick (a_i)
int32 place_target             # index of the place position (b_j)
string intention               # ground-truth intention of the phase that starts: "pick_<i>", "place_<j>" or ""
uint32 grasp_attempts          # trigger presses so far in this trial (1 = grasped at the first attempt)
bool success                   # EVENT_TRIAL_END only
uint8 failure_reason           # FAILURE_*, EVENT_TRIAL_END only
string failure_detail          # human-readable detail of the failure
uint64 seed                    # seed the trial was started with
