# The intent estimator's output for one AoI sample (paper §4): every intent's
# log-likelihood of the last window under its GHMM, and the winner if above kappa.
std_msgs/Header header            # stamp: the stamp of the AoI sample that completed the window

int32 NONE=-1

# input_status: whether the AoI sample could be scored (gaze_intent_nodes/intent/estimator.py). Any value
# but INPUT_OK: the sample was refused and nothing in this estimate is a score (log_likelihoods all -inf,
# probabilities all 0, winner NONE, window_samples 0); the window is kept as it was for the next good sample.
uint8 INPUT_OK=0                  # scored (an invalid sample, e.g. a blink, carries the last window's estimate)
uint8 INPUT_BAD_SHAPE=1           # likelihoods are not one per AoI (names)
uint8 INPUT_OUT_OF_RANGE=2        # a valid sample's likelihood is not finite or outside [0, 1] (AoiLikelihoods.msg)
uint8 INPUT_BAD_LAYOUT=3          # names/kinds/indices form no AoI layout the model can score (duplicate or missing
                                  # indices, no effector, naive model with other than 3 pickables and 3 place targets)
uint8 INPUT_BAD_STAMP=4           # stamped more than 3 s ahead of the estimator's clock (sim time in the graph)

string[] intent_names             # e.g. "pick_0".."pick_2", "place_0".."place_2"
float64[] log_likelihoods         # window log-likelihood per intent (same order); -inf when not scored
float64[] probabilities           # softmax over intents of log_likelihoods / window_samples (per-sample rate), sums to 1; 0 where not scored
int32 winner                      # index into intent_names, or NONE (no score above kappa / no valid window)
string winner_name                # intent_names[winner] or ""
bool confident                    # winner != NONE
float64 confidence                # probabilities[winner], 0 when NONE (gaze_intent_nodes/intent/decision.py)
float64 kappa                     # the threshold used
float64 window_s                  # window length in seconds
uint32 window_samples             # valid samples in the scored window
string model_kind                 # "naive" or "semantic"
string model_id                   # identifier of the loaded model file
uint8 input_status                # INPUT_*
