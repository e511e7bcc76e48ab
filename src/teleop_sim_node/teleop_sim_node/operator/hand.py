"""The operator's hand: where it puts the VR controller and when it pulls the trigger.

Control scheme (a two-component model of aiming, Woodworth 1899; Meyer et al.
1988): a planned primary minimum-jerk movement to where the target *seems* to
be, then visually guided corrective sub-movements that compare the gripper and
the target as seen on the screen, then the trigger once the operator believes
the gripper is aligned. The primary movement ends at a pre-grasp point beside
and above the target; there the open gripper is lined up with the target as
seen, then a slow final approach (`final_approach_speed_m_s`) brings the
fingers down around it, and the last corrections pool successive looks (the
error falls as 1/sqrt(looks)). A bump seen before the press (the target moves
or tilts, or the gripper is not where the hand put it) stops the hand after a
visual reaction time; it backs off and approaches again (model._bumped). All
visual estimates carry the depth foreshortening of a 2-D screen
(viewgeom.perceived_offset), so the rear position gets worse
primary movements, more corrections, longer picking times and more misses
(§3.4, Fig. 7). The hand knows its own command (proprioception) but judges
success only by what it sees: the cylinder rising with the gripper is a grasp,
the gripper rising alone is a miss (§3.4: "in absence of any haptic feedback,
the gaze checks that the object is correctly grasped").
"""
import math

import numpy as np

from gaze_intent_core.geometry import quat_multiply, slerp

from .motion import Oscillator, Segment, fitts_duration, rotvec_to_quat
from .viewgeom import eccentricity_deg, occluders, perceived_offset, view_axes

UP = np.array([0.0, 0.0, 1.0])
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


class Hand:
    def __init__(self, profile, rng, position, quat=IDENTITY):
        self.p = profile.hand
        self.per = profile.perception
        self.rng = rng
        self.segments = [Segment(-1e9, 1.0, position, position)]
        self.q_from = np.asarray(quat, float)
        self.q_to = np.asarray(quat, float)
        self.q_t0, self.q_dur = -1e9, 1.0
        self.tremor = Oscillator(rng, self.p.tremor_amplitude_m, 8.0, 12.0)
        self.sway = Oscillator(rng, self.p.drift_amplitude_m, 0.2, 1.0)
        self.rot_sway = Oscillator(rng, self.p.orientation_sway_rad, 0.1, 0.6)
        self.trig_t0, self.trig_from, self.trig_to = -1e9, 0.0, 0.0
        self.next_check = math.inf
        self.corrections = 0
        self.onset_delay = 0.0
        self.mode = "hold"          # hold | rest_return | task
        self.grasp_ref = None       # seen (tcp z, cylinder z) at the start of the lift
        self.load_offset = None     # cylinder centre - TCP once held
        self.aim = None             # intended TCP position of the current step (hand coordinates)

    # ---- outputs ------------------------------------------------------------------------
    def planned_position(self, t):
        seg = self.segments[-1]
        for s in reversed(self.segments):
            if t >= s.t0:
                seg = s
                break
        return seg.position(t)

    def position(self, t):
        return self.planned_position(t) + self.tremor(t) + self.sway(t)

    def quat(self, t):
        tau = min(1.0, max(0.0, (t - self.q_t0) / self.q_dur))
        q = slerp(self.q_from, self.q_to, tau * tau * (3 - 2 * tau))
        return quat_multiply(q, rotvec_to_quat(self.rot_sway(t)))

    def trigger(self, t):
        tau = min(1.0, max(0.0, (t - self.trig_t0) / self.p.trigger_press_s))
        return self.trig_from + (self.trig_to - self.trig_from) * tau

    # ---- movement planning ------------------------------------------------------------------
    def _end_time(self):
        return self.segments[-1].t1

    def moving(self, t):
        return t < self._end_time()

    def _orient(self, t, base, duration):
        self.q_from = self.quat_no_sway(t)
        self.q_to = quat_multiply(base,
                                  rotvec_to_quat(self.rng.normal(0.0, self.p.orientation_sd_rad,
                                                                 3)))
        self.q_t0, self.q_dur = t, max(0.05, duration)

    def quat_no_sway(self, t):
        tau = min(1.0, max(0.0, (t - self.q_t0) / self.q_dur))
        return slerp(self.q_from, self.q_to, tau * tau * (3 - 2 * tau))

    def move_through(self, t, points, widths, bow_up=0.0, max_speeds=None):
        """Chain of minimum-jerk sub-movements from the current plan through `points`.

        Each gets a Fitts duration, signal-dependent endpoint noise and a small
        random bow; `bow_up` lifts the first one's path (clearing other objects);
        `max_speeds` (one per point, None: no limit) caps a sub-movement's mean speed
        (the careful final approach).
        """
        p0 = self.planned_position(t)
        self.segments = [s for s in self.segments if s.t0 <= t][-1:]
        t0 = t
        for i, (p1, w) in enumerate(zip(points, widths)):
            p1 = np.asarray(p1, float)
            d = float(np.linalg.norm(p1 - p0))
            dur = fitts_duration(d, self.p.fitts_a_s, self.p.fitts_b_s, w)
            if max_speeds is not None and max_speeds[i] is not None:
                dur = max(dur, d / max_speeds[i])
            dur *= max(0.3, 1.0 + self.rng.normal(0.0, self.p.duration_sd_frac))
            end = p1 + self.rng.normal(0.0, self.p.endpoint_sd_frac * d, 3)
            bow = self._bow(p0, end, d)
            if i == 0 and bow_up > 0:
                bow = bow + UP * bow_up
            self.segments.append(Segment(t0, dur, p0, end, bow))
            t0 += dur
            p0 = end
        return t0

    def _bow(self, p0, p1, d):
        if d < 1e-6:
            return np.zeros(3)
        u = (p1 - p0) / d
        side = np.cross(u, UP)
        n = np.linalg.norm(side)
        side = side / n if n > 1e-6 else np.array([0.0, 1.0, 0.0])
        return side * self.rng.normal(0.0, self.p.path_curvature_frac * d)

    def correct(self, t, delta):
        """A corrective sub-movement removing `correction_gain` of a perceived error."""
        p0 = self.planned_position(t)
        d = float(np.linalg.norm(delta)) * self.p.correction_gain
        end = (p0 + self.p.correction_gain * np.asarray(delta)
               + self.rng.normal(0.0, self.p.endpoint_sd_frac * d, 3))
        dur = self.p.correction_duration_s * max(
            0.3, 1.0 + self.rng.normal(0.0, self.p.duration_sd_frac))
        self.segments = [s for s in self.segments if s.t0 <= t][-1:]
        self.segments.append(Segment(t, dur, p0, end))
        return t + dur

    def press(self, t, pressed):
        cur = self.trigger(t)
        self.trig_t0, self.trig_from, self.trig_to = t, cur, 1.0 if pressed else 0.0

    # ---- perception for the hand ---------------------------------------------------------------
    def error_scale(self, point, percept, target_obj=None):
        """Multiplier of visual errors at `point`: eccentricity on the screen and occlusion."""
        ecc = eccentricity_deg(point, percept.viewer_position, percept.viewer_quat)
        k = 1.0 + self.per.eccentricity_gain * ecc / 10.0
        if target_obj is not None and occluders(target_obj, percept.pickables(),
                                                percept.viewer_position):
            k *= self.per.occlusion_gain if self.per.occlusion_gain > 1.0 else 1.0
        return k

    def judged(self, point, percept, target_obj=None):
        """Where a target seems to be (a fresh look: absolute localisation)."""
        k = self.error_scale(point, percept, target_obj)
        return np.asarray(point, float) + perceived_offset(
            point, percept.viewer_position, math.radians(self.per.localisation_sd_deg) * k,
            self.per.depth_gain, self.per.depth_bias_frac, self.rng)

    def judged_offset(self, target_point, seen_point, percept, target_obj=None, looks=1):
        """The offset target - gripper as judged from the screen (relative, so no bias).

        `looks`: how many successive checks of the same alignment the judgement pools (the
        gripper held still beside the target, looked at again after each small correction):
        independent looks average, so the error falls as 1/sqrt(looks).
        """
        k = self.error_scale(target_point, percept, target_obj) / math.sqrt(max(1, looks))
        return (np.asarray(target_point, float) - np.asarray(seen_point,
                                                             float)) + perceived_offset(
            target_point, percept.viewer_position, math.radians(self.per.relative_sd_deg) * k,
            self.per.depth_gain, 0.0, self.rng)

    # ---- grasp geometry
    # ---------------------------------------------------------------------------
    def grasp_point(self, cyl):
        top = cyl.position[2] + cyl.half_height
        return np.array([cyl.position[0], cyl.position[1], top - min(self.p.grasp_depth_m,
                                                                     cyl.half_height)])

    def front_blocked(self, cyl, percept):
        """Another cylinder between the target and the viewer's side: approach from above
        (§3.4, triangle 0)."""
        depth, lateral = view_axes(cyl.position, percept.viewer_position)
        for o in percept.pickables():
            if o.name == cyl.name:
                continue
            d = o.position - cyl.position
            along = -float(np.dot(d[:2], depth[:2]))
            across = abs(float(np.dot(d[:2], lateral[:2])))
            clear = cyl.radius + o.radius + 0.05
            if 0 < along < self.p.approach_back_m + clear and across < clear:
                return True
        return False

    def pre_grasp(self, grasp, cyl, percept):
        if self.front_blocked(cyl, percept):
            top = cyl.position[2] + cyl.half_height
            return np.array([grasp[0], grasp[1],
                             top + self.p.approach_up_m + self.p.grasp_depth_m]), True
        depth, _ = view_axes(cyl.position, percept.viewer_position)
        return grasp - depth * self.p.approach_back_m + UP * self.p.approach_up_m, False

    def clearance_bow(self, t, target, percept, exclude=None, hang=0.0, reach=0.0):
        """Upward bow for a path that would pass through other cylinders.

        hang: how far the carried load reaches below the TCP (its bottom), reach: its
        radius; both 0 for the empty gripper (the fingertips are at the TCP).
        """
        p0 = self.planned_position(t)
        need = 0.0
        for o in percept.pickables():
            if o.name == exclude:
                continue
            top = o.position[2] + o.half_height + 0.06
            for s in (0.25, 0.5, 0.75):
                q = p0 + s * (np.asarray(target) - p0)
                low = q[2] - hang
                if np.linalg.norm((q - o.position)[:2]) < o.radius + 0.08 + reach and low < top:
                    need = max(need, (top - low) / (16 * s * s * (1 - s) * (1 - s)))
        return need
