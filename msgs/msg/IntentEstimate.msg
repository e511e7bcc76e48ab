# The intent estimator's output for one AoI sample (paper §4): every intent's
# log-likelihood of the last window under its GHMM, and the winner if above kappa.
std_msgs/Header header            # stamp: the stamp of the AoI sample that completed the window

int32 NONE=-1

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
