# The AoI analysis of one gaze sample (paper §3.3, eq. 1): for each area of
# interest, the surface integral of the gaze density over its visible triangles,
# normalised by its visible area. Order: pickables by index, place targets by
# index, then the effector (a_0..a_{n-1}, b_0..b_{m-1}, R).
std_msgs/Header header            # stamp: the gaze sample's stamp; frame_id: viewer frame

uint8 STATUS_VALID=0
uint8 STATUS_BLINK=1
uint8 STATUS_LOW_CONFIDENCE=2
uint8 STATUS_LOST=3
uint8 STATUS_NO_SCENE=4           # no scene or gripper pose received yet
uint8 STATUS_INVALID_INPUT=5      # non-finite gaze or degenerate scene

string[] names                    # AoI names, e.g. "a0", "a1", "a2", "b0", "b1", "b2", "R"
string[] object_names             # SceneObject.name each AoI belongs to
uint8[] kinds                     # SceneObject.KIND_* of each AoI
uint32[] indices                  # index within its kind
float64[] likelihoods             # one per AoI, in [0, 1]: the mean of exp(-theta^2 / 2 sigma^2) over the AoI's
                                  # visible area, theta the angle from the gaze (1: all of it at the gaze point;
                                  # 0: nothing visible; gaze_intent_nodes/aoi/analysis.py); all zero when not valid
float64[] visible_fraction        # fraction of each object's facing area that is visible (not occluded, in view) in [0, 1]
bool valid                        # false: blink, low confidence, lost or no scene; consumers must not treat it as zeros
uint8 status                      # STATUS_*
float64 sigma_deg                 # gaze density standard deviation used, degrees
