# Node `arbitration` (gaze_intent_nodes): blends assistance into the user's command
# (policy blending, Dragan & Srinivasa 2013; see gaze_intent_core/arbitration/core.py).
# Read by the node and by the in-process loop (gaze_intent_experiments: datagen.loop, closed_loop).
# Every parameter is described once, in gaze_intent_core/arbitration/params.py, whose defaults
# equal the values here (tests/test_arbitration_params.py).
/**:
  ros__parameters:
    use_sim_time: true
    mode: "off"                  # off = pure teleoperation | blend = toward the most probable goal
                                 # | expected = toward the probability-weighted goal
                                 # | autopilot = blend, and the robot takes the final approach when sure
    # alpha = arbitration(confidence) x proximity(distance), rate-limited
    confidence_threshold: 0.5    # goal probability (renormalised over the goals the grasp state allows)
    confidence_full: 0.85        #   below threshold alpha = 0, linear to alpha_max at confidence_full
    alpha_max: 0.8               # < 1: the user always keeps 20 % of the command (the pick offset stays
                                 #   capped by pick_max_offset_m, so this firms up the final alignment)
    near_m: 0.10                 # goals other than pick_/place_: full assistance within 10 cm,
    far_m: 0.30                  #   none beyond 30 cm (the scenes' cylinders are 21-30 cm apart)
    pick_near_m: 0.05            # pick: full assistance with the hand within 5 cm (horizontally) of the
    pick_far_m: 0.12             #   cylinder axis, none beyond 12 cm: only the final alignment is helped
    place_near_m: 0.10           # place (horizontal help over the disk, the height stays the user's): full
    place_far_m: 0.30            #   within 10 cm, none beyond 30 cm (recognition is most reliable there)
    stable_s: 0.3                # the same goal must lead the estimate this long before alpha rises
    alpha_rise_per_s: 2.0
    alpha_fall_per_s: 10.0       # 0.8 -> 0 in 80 ms on disagreement / no winner
    # disagreement (a refused goal stays refused for disagree_hold_s):
    # place: the hand over another disk (within place_near_m of it, nearer than to the goal); the operator's own
    #   corrections over the disk (its depth judgement errs by several cm) are not judged
    # pick: the hand heading away from the axis horizontally outside pick_free_m; other goals: the hand
    #   moving away from the goal
    disagree_speed: 0.06         # [m/s] hand speed above which its direction is judged
    disagree_cos: -0.1           # hand moving away from the goal (> ~95 deg) = disagreement
    disagree_min_dist_m: 0.03
    pick_free_m: 0.12            # = pick_far_m: never judged where the pick help acts (the align corrections
                                 #   and the descent go any way); 0: the 3-D velocity rule
    disagree_hold_s: 1.0         # that goal is refused this long
    velocity_tau_s: 0.06
    estimate_timeout_s: 0.1      # by stamp; the QoS deadline (50 ms) / liveliness catch a dead stream live
    # safety
    max_speed: 1.5               # [m/s] the world's drive limit
    workspace_min: [-0.60, -0.70, 0.005]   # = workspace of config/scenes/*.yaml
    workspace_max: [0.60, 0.70, 0.60]
    obstacle_clearance_m: 0.03
    pick_hand_sd_m: 0.04         # > 0: pick goal probabilities x exp(-d^2 / 2 sd^2) of the slow hand's horizontal
    pick_hand_speed_m_s: 0.25    #   distance d to each axis (capped at pick_far_m), while slower than this (the
                                 #   gaze estimate is often unsure or says the neighbour at the final alignment;
                                 #   0: gaze only)
    pick_centre_height_m: 0.02   # > 0: pick help = onto the axis horizontally at the user's height (along the line
                                 #   of sight only below the cylinder top + this); 0: the sliding pre-grasp pose
    pick_max_offset_m: 0.04      # before the grasp the gripper stays within 4 cm of the hand's command: the
                                 #   operator who knows assistance is on judges the pull by where it goes
                                 #   (operator/response.py), and its primary-movement errors are a few cm
    pick_alpha_max: 1.0          # toward a pick goal: the help takes the whole alignment error within the cap (the
                                 #   trusting operator leaves that share to the robot; 0.8 left presses off the axis)
    place_alpha_max: 0.85        # while carrying, toward the disk: the operator's judged disk position errs by
    place_max_offset_m: 0.15     #   5-20 cm in depth, so the place help is strong (horizontal only, capped 15 cm)
    place_offset_speed_m_s: 0.4  #   and the offset moves at most 0.4 m/s (alpha falling cannot jerk the load)
    # goal poses
    grasp_depth_m: 0.06
    approach_back_m: 0.08
    approach_up_m: 0.10
    place_release_height_m: 0.01
    latch_release_m: 0.04
    latch_decay_speed: 0.08
    # mode autopilot: the robot takes the final approach when sure and the hand agrees (core.py, autopilot.py)
    autopilot_confidence: 0.9    # goal probability at which it takes over (lets go below confidence_full)
    autopilot_agree_cos: 0.5     # the hand heads toward the goal within 60 deg (or is slower than disagree_speed)
    autopilot_speed_m_s: 0.10    # [m/s] a careful final approach a person can follow
    autopilot_handback_m: 0.04   # the hand 4 cm farther from the goal than its closest approach: handed back
    autopilot_place_above_m: 0.05  # place: first to 5 cm above the place pose, then down
    autopilot_pick_above_m: 0.03 # pick: onto the axis first (3 cm above the top at least), then down; 0: via the
                                 #   pre-grasp point, whose path the operator read as a pull away from the axis
    autopilot_place: 0.0         # 0: the place stays the blend's help (the robot's slow carry dropped loads and
                                 #   was released off the disk); 1: the robot takes the place approach too
