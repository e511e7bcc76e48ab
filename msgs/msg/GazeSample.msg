# One eye-tracker sample (paper: Pupil Core, 100 Hz, 0.6 deg accuracy).
std_msgs/Header header            # stamp: device time of the sample; frame_id: viewer frame

uint8 STATUS_VALID=0
uint8 STATUS_BLINK=1              # eyes closed: no gaze
uint8 STATUS_LOW_CONFIDENCE=2     # pupil detection below the confidence threshold
uint8 STATUS_LOST=3               # tracking lost / dropout
uint8 STATUS_INVALID_INPUT=4      # the source gave a non-finite direction

geometry_msgs/Vector3 direction   # unit gaze direction in the viewer frame; (0, 0, 0) when not valid
float64 azimuth                   # radians, atan2(y, x) of direction; positive to the left
float64 elevation                 # radians, asin(z) of direction; positive up
float32 confidence                # pupil detection confidence in [0, 1]
bool valid                        # true only for STATUS_VALID
uint8 status                      # STATUS_*
