"""Operator profiles: every parameter of the synthetic operator, validated.

A profile is one YAML file in ``config/operators/`` with the sections below
(``name``, ``style``, ``description``, ``gaze``, ``hand``, ``perception``,
``response``, ``head``). Every
field of every section must be present and nothing else may be: a missing or an
unknown key, a wrong type or an out-of-range value is refused with an error that
names the file and the key (``config/operators/op1.yaml: gaze.fixation_mean_s
must be in [0.05, 2], got 3.0``). A new user is a new file.

Where the defaults come from (each field's ``doc`` says more):
- Styles: seed 001 §4.2.1 -- *target-oriented* operators keep the gaze on the
  goal, *gripper followers* glance at the target and then follow the gripper.
- Fixation durations: gamma distributed, mean 200-400 ms in scene viewing and
  visually guided action (Rayner 1998; Henderson 2003; Land & Hayhoe 2001).
- Saccades: main sequence ``D = slope * A + intercept`` with about 2.2 ms/deg
  and 21 ms (Carpenter 1988; Baloh et al. 1975); saccades are hypometric by
  about 10 % and followed by a corrective saccade (Becker 1989).
- Blinks: about 15/min at rest, fewer during visually demanding task phases,
  100-400 ms long (Bentivoglio et al. 1997; Stern et al. 1984).
- Hand: minimum-jerk point-to-point profiles (Flash & Hogan 1985), duration by
  Fitts' law (Fitts 1954), signal-dependent endpoint noise (Harris & Wolpert
  1998), corrective sub-movements (Meyer et al. 1988), physiological tremor
  8-12 Hz, well below 1 mm at the hand (Elble 1986).
- Depth: on a 2-D screen a depth step dx at viewing range r moves the image by
  about dx * h / r^2 (h: eye height above the table), so a fixed visual error
  becomes a depth error growing with r^2 -- worse for the rear position, as the
  paper argues for pick_0 (§3.4).
- Response to assistance (operator/response.py, used only while assistance is
  on): visual reaction time 50-200 ms (Helander et al. 1987); letting go when
  the robot moves the right way and intervening when it moves the wrong way
  (Aronson & Short, HRI 2024, arXiv 2403.12023). No published value exists for
  the deviation at which people resist, the trust dynamics or the angle that
  counts as "my way": each field's doc gives the plausible range the closed-loop
  report's sensitivity table spans (reports/*closed_loop*).
The numeric defaults of the shipped profiles are tuned by
``python -m gaze_intent_experiments.calibration`` against §3.4 (pick success,
picking time, gaze-time shares); see that module.
"""
import dataclasses
import math
import os
from dataclasses import dataclass, field, fields
from typing import Any

from gaze_intent_core.yaml_file import YamlFileError, read_yaml

STYLES = ("target_oriented", "gripper_follower")


class ProfileError(ValueError):
    """A profile file is malformed; the message names the file and the key."""


def _f(lo, hi, doc):
    """A float field with an inclusive range and a description (no default: every key is
    required)."""
    return field(metadata={"range": (lo, hi), "doc": doc, "type": float})


def _i(lo, hi, doc):
    return field(metadata={"range": (lo, hi), "doc": doc, "type": int})


@dataclass(frozen=True)
class GazeParams:
    """Eyes: scanpath policy (what to look at next) and oculomotor statistics."""

    # -- fixation durations (gamma) ------------------------------------------------------
    fixation_mean_s: float = _f(0.05, 2.0, "mean fixation duration (gamma), s; 0.2-0.4 s in scene "
                                           "viewing (Henderson 2003)")
    fixation_shape: float = _f(1.0, 30.0, "gamma shape k of fixation durations (CV = 1/sqrt(k))")
    fixation_min_s: float = _f(0.02, 0.5, "shortest fixation, s (express fixations ~80-100 ms)")
    glance_fixation_mean_s: float = _f(0.05, 1.5, "mean duration of a glance (monitoring, "
                                                  "distractor), s; shorter than target dwells")
    planning_glance_mean_s: float = _f(0.05, 2.0, "mean fixation on the cue disk at cue onset "
                                                  "(planning glance, §3.4), s")
    cue_latency_mean_s: float = _f(0.05, 1.0, "latency of the first saccade after cue onset, s "
                                              "(saccadic reaction time ~200-250 ms)")
    cue_latency_sd_s: float = _f(0.0, 0.5, "sd of that latency, s")
    # -- scanpath policy ----------------------------------------------------------------
    reach_monitor_prob: float = _f(0.0, 1.0, "during the reach, probability that a gaze shift "
                                             "away from the home AoI goes to the gripper "
                                             "(monitoring glance, §3.4)")
    reach_shift_prob: float = _f(0.0, 1.0, "during reach/transport, probability that a fixation "
                                           "ends with a shift away from the home AoI (else a "
                                           "refixation on it)")
    follower_target_prob: float = _f(0.0, 1.0, "gripper followers: probability that a shift from "
                                               "the gripper goes back to the target (seed 001 "
                                               "§4.2.1)")
    distractor_glance_prob: float = _f(0.0, 10.0, "during the reach, weight of a glance at a "
                                                  "neighbouring pickable at zero distance (§3.4: "
                                                  "more when close)")
    distractor_distance_m: float = _f(0.01, 2.0, "distance scale of that weight: weight * exp(-d "
                                                 "/ scale) summed over distractors")
    final_approach_dist_m: float = _f(0.0, 0.5, "gripper-target distance below which the gaze "
                                                "stays on the target (guiding the final approach)")
    grasp_check_extra_s: float = _f(0.0, 3.0, "after the hand sees the object rise, how long the "
                                              "eyes keep checking it before moving to the place "
                                              "target (§3.4, ~30 % of the place phase)")
    place_monitor_prob: float = _f(0.0, 1.0, "during the transport, probability that a shift from "
                                             "the home AoI goes to the gripper and its load")
    place_distractor_prob: float = _f(0.0, 1.0, "probability that a shift during the transport "
                                                "goes to another cylinder (pick distractors in "
                                                "place, Fig. 5)")
    rest_scan_radius_m: float = _f(0.0, 1.0, "during rest, fixations wander over the scene within "
                                             "this radius of the table centre, m")
    # -- saccades -----------------------------------------------------------------------
    saccade_slope_s_per_deg: float = _f(0.0005, 0.01, "main sequence slope, s/deg (~2.2 ms/deg, "
                                                      "Carpenter 1988)")
    saccade_intercept_s: float = _f(0.005, 0.1, "main sequence intercept, s (~21 ms)")
    saccade_gain: float = _f(0.5, 1.2, "mean saccade amplitude gain (< 1: hypometric, ~0.9, "
                                       "Becker 1989)")
    saccade_gain_sd: float = _f(0.0, 0.3, "sd of the amplitude gain")
    corrective_threshold_deg: float = _f(0.1, 10.0, "a landing error above this triggers a "
                                                    "corrective saccade")
    corrective_latency_s: float = _f(0.05, 0.5,
                                     "fixation before a corrective saccade, s (~130 ms)")
    # -- fixation point ---------------------------------------------------------------------
    fixation_jitter_frac: float = _f(0.0, 1.0, "sd of the fixation point on an object as a "
                                               "fraction of its half-size (people do not fixate "
                                               "exact centres)")
    drift_deg_per_sqrt_s: float = _f(0.0, 2.0, "ocular drift during a fixation, random-walk sd in "
                                               "deg/sqrt(s) (~0.1-0.3)")
    pursuit_gain: float = _f(0.0, 1.2, "smooth pursuit gain on the moving gripper (~0.9)")
    pursuit_speed_deg_s: float = _f(0.0, 30.0, "gripper image speed above which following it "
                                               "counts as smooth pursuit, deg/s")
    # -- blinks -------------------------------------------------------------------------------
    blink_rate_per_min: float = _f(0.0, 60.0, "spontaneous blink rate at rest, 1/min (~15)")
    blink_task_factor: float = _f(0.0, 2.0, "blink-rate multiplier during the cue (visual demand "
                                            "inhibits blinks, Stern 1984)")
    blink_duration_mean_s: float = _f(0.05, 0.6, "mean blink duration, s (~0.15)")
    blink_duration_sd_s: float = _f(0.0, 0.2, "sd of the blink duration, s")


@dataclass(frozen=True)
class HandParams:
    """Hand: movement timing, trajectories, noise, grasp and release behaviour."""

    onset_after_gaze_s: float = _f(0.0, 2.0, "hand onset after the eyes first land on the pick "
                                             "target, s (gaze leads the hand)")
    onset_sd_s: float = _f(0.0, 1.0, "sd of that onset delay, s")
    fitts_a_s: float = _f(0.0, 2.0, "Fitts' law intercept a of MT = a + b log2(2D/W), s")
    fitts_b_s: float = _f(0.0, 2.0, "Fitts' law slope b, s/bit")
    fitts_width_m: float = _f(0.005, 0.5, "effective target width W in Fitts' law, m")
    duration_sd_frac: float = _f(0.0, 0.5, "relative sd of movement durations")
    endpoint_sd_frac: float = _f(0.0, 0.2, "signal-dependent endpoint noise: sd = frac * "
                                           "amplitude per axis (Harris & Wolpert 1998)")
    path_curvature_frac: float = _f(0.0, 0.3, "sd of the lateral bow of a movement path as a "
                                              "fraction of its length (hand paths are slightly "
                                              "curved)")
    approach_back_m: float = _f(0.0, 0.4, "pre-grasp point this far toward the viewer from the "
                                          "grasp point, m")
    approach_up_m: float = _f(0.0, 0.4, "pre-grasp point this far above the grasp point (above "
                                        "the cylinder top when the front is blocked), m")
    grasp_depth_m: float = _f(0.0, 0.3, "aimed TCP height below the cylinder top, m (fingertips "
                                        "straddle the upper part)")
    correction_threshold_m: float = _f(0.001, 0.2, "a perceived gripper-target error above this "
                                                   "starts a corrective sub-movement, m")
    correction_gain: float = _f(0.3, 1.5, "fraction of the perceived error a correction removes")
    correction_duration_s: float = _f(0.05, 2.0, "duration of a corrective sub-movement, s "
                                                 "(~0.2-0.4 s, Meyer et al. 1988)")
    correction_dwell_s: float = _f(0.0, 2.0, "visual check between sub-movements, s")
    max_corrections: int = _i(0, 20, "corrective sub-movements before pressing the trigger anyway")
    trigger_press_s: float = _f(0.01, 1.0, "trigger travel time from open to fully pressed (and "
                                           "back), s")
    grasp_settle_s: float = _f(0.0, 2.0, "wait after pressing before lifting (fingers close), s")
    lift_height_m: float = _f(0.0, 0.5, "lift above the grasp height before transport, m")
    lift_duration_s: float = _f(0.05, 3.0, "duration of the lift, s")
    lift_detect_m: float = _f(0.002, 0.2, "the object is seen as held when it rose this much with "
                                          "the gripper; as missed when the gripper rose this much "
                                          "without it, m")
    max_grasp_attempts: int = _i(1, 20, "grasp attempts before giving up on the trial")
    regrasp_back_m: float = _f(0.0, 0.3, "after a miss, back off this far (up and toward the "
                                         "viewer) before re-approaching, m")
    final_approach_speed_m_s: float = _f(0.01, 2.0, "mean speed cap of the last sub-movement, "
                                                    "pre-grasp to grasp: it takes at least "
                                                    "distance / this before the duration noise (a "
                                                    "careful, visually guided final approach; "
                                                    "Jeannerod 1984: the slow phase of the "
                                                    "reach), m/s")
    bump_detect_m: float = _f(0.002, 0.1, "before the press, the target seen moving this much (or "
                                          "the gripper seen this far from where the hand put it: "
                                          "blocked) is a bump: stop, back off, re-approach, m")
    bump_reaction_s: float = _f(0.05, 1.0, "visual reaction time to a bump before the hand stops "
                                           "and backs off, s (~0.2-0.3)")
    max_bumps: int = _i(0, 10, "bumps the operator reacts to per trial; later ones it ignores "
                               "(impatience)")
    transport_clearance_m: float = _f(0.0, 0.5, "the held cylinder's bottom is carried this high "
                                                "above the table, m")
    place_release_height_m: float = _f(0.0, 0.1, "released with the cylinder's bottom this high "
                                                 "above the table, m")
    place_tolerance_m: float = _f(0.001, 0.3, "released when the load is seen within this "
                                              "distance of the disk centre, m")
    retract_height_m: float = _f(0.0, 0.5, "after the release the gripper moves up this much, m")
    rest_tolerance_m: float = _f(0.001, 0.2, "at the fixation cross the hand corrects until "
                                             "within this distance of the rest pose, m")
    tremor_amplitude_m: float = _f(0.0, 0.005, "physiological tremor amplitude per axis (8-12 "
                                               "Hz), m")
    drift_amplitude_m: float = _f(0.0, 0.02, "slow postural sway amplitude per axis (0.2-1 Hz), m")
    orientation_sd_rad: float = _f(0.0, 0.5, "sd of the wrist orientation about the upright pose "
                                             "per movement, rad")
    orientation_sway_rad: float = _f(0.0, 0.2, "slow orientation sway amplitude, rad")


@dataclass(frozen=True)
class PerceptionParams:
    """What the eyes can tell the hand: localisation of targets and of the gripper-target error."""

    localisation_sd_deg: float = _f(0.0, 5.0, "visual direction error of a target's position (per "
                                              "movement plan), deg")
    depth_gain: float = _f(0.0, 20.0, "depth is judged from foreshortening: depth sd = gain * "
                                      "localisation sd * r^2 / h (h: eye height over the table)")
    depth_bias_frac: float = _f(-0.3, 0.3, "relative bias of the perceived range (negative: "
                                           "targets seem nearer; depth compression in virtual "
                                           "scenes)")
    relative_sd_deg: float = _f(0.0, 5.0, "error of the seen gripper-target offset (feedback "
                                          "during corrections), deg")
    eccentricity_gain: float = _f(0.0, 5.0, "error multiplier per 10 deg of the target's "
                                            "eccentricity from the screen centre (peripheral "
                                            "screen regions are judged worse)")
    occlusion_gain: float = _f(0.0, 10.0, "error multiplier when another object lies in front of "
                                          "the target on the line of sight (triangle position 0, "
                                          "§3.4)")


@dataclass(frozen=True)
class ResponseParams:
    """Response to assistance it sees (operator/response.py); no effect without assistance."""

    reaction_time_s: float = _f(0.03, 0.5, "visual reaction time from first seeing a wrong pull "
                                           "to pushing back, s; plausible 0.05-0.2 (Helander et "
                                           "al. 1987)")
    agree_angle_deg: float = _f(5.0, 90.0, "the gripper goes where the operator intends when its "
                                           "seen motion points, horizontally, within this angle "
                                           "of the direction to the operator's own target (still, "
                                           "or moving with the hand: when the pull, gripper - "
                                           "hand, points so from the hand), deg; plausible 30-60 "
                                           "(no published value)")
    resist_deviation_m: float = _f(0.005, 0.1, "a pull that does not go the operator's way is "
                                               "resisted once the gripper is seen this far from "
                                               "where the hand put it, m; plausible 0.01-0.04 (no "
                                               "published threshold; the unassisted bump rule "
                                               "takes 3 cm for blocked)")
    trust_gain_per_s: float = _f(0.0, 10.0, "trust (0-1, the share of a seen error left to the "
                                            "robot) rises at this rate per second of seen pull "
                                            "that goes the operator's way, 1/s; plausible 0.5-2 "
                                            "(Aronson & Short 2024: users let go within a second "
                                            "or two)")
    trust_recovery_s: float = _f(0.0, 30.0, "after a wrong pull trust is 0 and starts rising "
                                            "again only after this long, s; plausible 1-5 (no "
                                            "published value)")


@dataclass(frozen=True)
class HeadParams:
    """The head while the eyes move (operator.head): what a headset that tracks no eyes sees.

    Gaze shifts within the eyes' comfortable range are made by the eyes alone;
    beyond it the head takes a share of the excess, starts later and moves slower
    than the eyes (Stahl 1999: eye-only range ~5-20 deg between people, head gain
    beyond it 0.3-0.9; Freedman & Sparks 1997; in VR headsets the head moves even
    for small shifts, Sidenmark & Gellersen 2019). The shipped values are picked
    within those ranges as individual habits; nothing is calibrated to a result.
    """

    follow_gain: float = _f(0.0, 1.0, "share of a gaze shift's excess over the eye-only range "
                                      "that the head turns (0.3-0.9, Stahl 1999)")
    eye_only_range_deg: float = _f(0.0, 30.0, "largest eye-in-head offset the eyes hold without a "
                                              "head movement, deg (~5-20, Stahl 1999)")
    time_constant_s: float = _f(0.02, 1.0, "first-order lag of the head behind its target "
                                           "direction, s (head movements last 0.2-0.6 s)")
    sway_sd_deg: float = _f(0.0, 5.0, "sd of the head's slow sway and tracking noise around its "
                                      "target, deg")
    sway_time_s: float = _f(0.05, 10.0, "correlation time of that sway, s")


@dataclass(frozen=True)
class OperatorProfile:
    name: str
    style: str
    description: str
    gaze: GazeParams
    hand: HandParams
    perception: PerceptionParams
    response: ResponseParams
    head: HeadParams


_SECTIONS = {"gaze": GazeParams, "hand": HandParams, "perception": PerceptionParams,
             "response": ResponseParams, "head": HeadParams}
_TOP_KEYS = ("name", "style", "description") + tuple(_SECTIONS)


def schema():
    """Return the documented schema, {section: {key: (type, (lo, hi), doc)}} (docs, tests)."""
    return {sec: {f.name: (f.metadata["type"].__name__, f.metadata["range"],
                           f.metadata["doc"]) for f in fields(cls)}
            for sec, cls in _SECTIONS.items()}


def _section(cls, data, where, sec):
    if not isinstance(data, dict):
        raise ProfileError("%s: '%s' must be a mapping, got %r" % (where, sec,
                                                                   type(data).__name__))
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ProfileError("%s: unknown key %s.%s" % (where, sec, unknown[0]))
    missing = [n for n in names if n not in data]
    if missing:
        raise ProfileError("%s: missing key %s.%s" % (where, sec, missing[0]))
    values = {}
    for f in fields(cls):
        v = data[f.name]
        typ = f.metadata["type"]
        lo, hi = f.metadata["range"]
        key = "%s.%s" % (sec, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProfileError("%s: %s must be a number, got %r" % (where, key, v))
        if typ is int and not isinstance(v, int):
            raise ProfileError("%s: %s must be an integer, got %r" % (where, key, v))
        if not math.isfinite(v) or not lo <= v <= hi:
            raise ProfileError("%s: %s must be in [%g, %g], got %r" % (where, key, lo, hi, v))
        values[f.name] = typ(v)
    return cls(**values)


def profile_from_dict(data, where="<dict>"):
    """Validate a parsed profile mapping; raise ProfileError naming `where` and the key."""
    if not isinstance(data, dict):
        raise ProfileError("%s: a profile must be a mapping with keys %s"
                           % (where, ", ".join(_TOP_KEYS)))
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise ProfileError("%s: unknown key %s" % (where, unknown[0]))
    for k in _TOP_KEYS:
        if k not in data:
            raise ProfileError("%s: missing key %s" % (where, k))
    for k in ("name", "description"):
        if not isinstance(data[k], str) or (k == "name" and not data[k]):
            raise ProfileError("%s: %s must be a non-empty string, got %r" % (where, k, data[k]))
    if data["style"] not in STYLES:
        raise ProfileError("%s: style must be one of %s, got %r" % (where, ", ".join(STYLES),
                                                                    data["style"]))
    sections = {sec: _section(cls, data[sec], where, sec) for sec, cls in _SECTIONS.items()}
    prof = OperatorProfile(name=data["name"], style=data["style"],
                           description=data["description"], **sections)
    g = prof.gaze
    if g.fixation_min_s >= g.fixation_mean_s:
        raise ProfileError("%s: gaze.fixation_min_s (%g) must be below gaze.fixation_mean_s (%g)"
                           % (where, g.fixation_min_s, g.fixation_mean_s))
    return prof


def load_profile(path):
    """Load and validate one profile YAML file."""
    if not os.path.isfile(path):
        raise FileNotFoundError("operator profile %s: no such file" % path)
    try:
        data = read_yaml(path, mapping=False)    # profile_from_dict says what a profile must be
    except YamlFileError as exc:
        raise ProfileError("%s: %s" % (path, exc.problem)) from None
    return profile_from_dict(data, where=path)


def profile_to_dict(profile):
    """The YAML-ready mapping of a profile (round-trips through profile_from_dict)."""
    return dataclasses.asdict(profile)


def with_overrides(profile, **sections: Any):
    """Return a copy with some fields replaced, validated (e.g. hand={'fitts_b_s': 0.3})."""
    d = profile_to_dict(profile)
    for sec, vals in sections.items():
        if isinstance(vals, dict):
            d[sec].update(vals)
        else:
            d[sec] = vals
    return profile_from_dict(d, where="<overrides of %s>" % profile.name)
