"""The operator's eyes: a scanpath of fixations, saccades, pursuit and blinks.

The scanpath is a sequence of fixations on objects, each ended by a saccade
whose target is chosen by a task-driven policy (`Eyes._choose`), reproducing the
gaze behaviour of §3.4 and Figs. 4-6 of Fuchs & Belardinelli (2021):
- cue onset: a planning glance at the place target (its colour names the pick
  target), then the pick target;
- reach: a *home* AoI (the pick target for target-oriented operators, the
  gripper for gripper followers after the first look at the target; seed 001
  §4.2.1), refixated, with monitoring glances at the gripper and glances at the
  neighbouring cylinders weighted by exp(-distance / scale) (more when close:
  lined-up position 1, triangle);
- the final approach and the grasp: the pick target;
- after the grasp: the picked object until the hand has seen it rise and
  `grasp_check_extra_s` more (the visual check of the grasp, about the first
  30 % of the place phase), then the place target with monitoring glances;
- place distractors are not drawn, so they are never chosen;
- rest: free viewing of the scene; fixation cross: the screen centre.
Oculomotor statistics: gamma fixation durations, main-sequence saccade
durations, hypometric saccades with corrective saccades, fixation points
jittered over the object, ocular drift, smooth pursuit of the moving gripper,
blinks as a Poisson process suppressed during saccades and reduced in the task
(see profile.py for the sources). The eyes lead the hand: the hand's onset
waits for the first landing on the pick target, the transport for the landing
on the place target (Johansson et al. 2001; Land & Hayhoe 2001).
"""
import math

import numpy as np

from .motion import min_jerk
from .percept import KIND_EFFECTOR, KIND_PICKABLE
from gaze_intent_core.geometry import quat_to_matrix

from .viewgeom import angle_deg, direction_to, perturb_direction, rotate_towards, to_viewer

MOVEMENT_FIXATION = 0
MOVEMENT_SACCADE = 1
MOVEMENT_BLINK = 2
MOVEMENT_SMOOTH_PURSUIT = 3

CROSS = "fixation_cross"   # pseudo-object: the screen centre
SCENE = "scene"            # pseudo-object: a free-viewing point on the table
GRIPPER = "gripper"        # the effector (name resolved from the scene)
# TCP frame: the palm (0.11) and wrist (0.16) above the fingers (world/sim.py)
GRIPPER_CENTRE = np.array([0.0, 0.0, 0.12])
GRIPPER_HALF_SIZE = (0.05, 0.03)               # horizontal, vertical half-size of palm + wrist


class Eyes:
    def __init__(self, profile, rng):
        self.g = profile.gaze
        self.style = profile.style
        self.rng = rng
        self.state = "none"         # fixation | saccade
        self.target = SCENE         # what the current fixation / saccade is on
        # world offset of the fixation point from the target's reference point
        self.anchor = None
        self.free_point = None      # world point for SCENE / CROSS fixations
        self.t_end = -math.inf      # end of the current fixation or saccade
        self.sac_from = None
        self.sac_to = None
        self.sac_t0 = 0.0
        self.drift = np.zeros(2)    # ocular drift (rad) in the viewer's azimuth/elevation
        self.corrective = False     # the current fixation precedes a corrective saccade
        self.glance = False         # the current fixation is a glance away from the home AoI
        self.plan = []              # queued fixation targets (cue onset: disk then pick target)
        self.blink_until = -math.inf
        self.next_blink = None
        self.dir = np.array([1.0, 0.0, 0.0])
        self.pursuit = False
        # (t, target) of every saccade landing, for the task and for tests
        self.landings = []
        self.planning_target = None
        self.aim_anchor = np.zeros(3)
        self.landing_error = 0.0
        # the fixated object's reference point at the last tick (pursuit)
        self.prev_ref = None

    # ---- object reference points -------------------------------------------------------
    def _ref(self, name, percept):
        if name in (SCENE, CROSS):
            return self.free_point
        if name == GRIPPER:
            # The gripper's visible bulk (fingers, palm) lies above the TCP, up to the wrist.
            eff = percept.effector()
            if eff is not None:
                return eff.position + quat_to_matrix(eff.quat) @ GRIPPER_CENTRE
            if percept.gripper_position is not None:
                return percept.gripper_position + GRIPPER_CENTRE
            return None
        o = percept.by_name(name)
        return None if o is None else o.position

    def _jitter(self, name, percept):
        """A fixation point on the object, not its exact centre (landing positions spread over
        the object)."""
        j = self.g.fixation_jitter_frac
        if name in (SCENE, CROSS):
            return np.zeros(3)
        if name == GRIPPER:
            r, h = GRIPPER_HALF_SIZE
        else:
            o = percept.by_name(name)
            r, h = o.radius, o.half_height
        off = np.array([self.rng.normal(0, j * r), self.rng.normal(0, j * r),
                        self.rng.normal(0, j * h)])
        lim = np.array([r, r, max(h, 0.005)])
        off = np.clip(off, -lim, lim)
        if name != GRIPPER and name not in (SCENE, CROSS):
            o = percept.by_name(name)
            if o.kind != KIND_PICKABLE and o.kind != KIND_EFFECTOR:
                off[2] = o.half_height   # a disk is looked at on its top face
        return off

    def point(self, percept):
        ref = self._ref(self.target, percept)
        if ref is None:
            ref = self.free_point if self.free_point is not None else percept.table_centre()
        return ref + (self.anchor if self.anchor is not None else 0.0)

    # ---- the policy ---------------------------------------------------------------------------
    def _distractor_weights(self, pick, percept):
        tgt = percept.by_name(pick)
        out = []
        for o in percept.pickables():
            if o.name == pick or not o.visible or tgt is None:
                continue
            d = float(np.linalg.norm((o.position - tgt.position)[:2]))
            w = self.g.distractor_glance_prob * math.exp(-d / self.g.distractor_distance_m)
            out.append((o.name, w))
        return out

    def _choose(self, t, percept, task, ctx):
        """Next fixation target (name) and whether it is a glance (a short excursion)."""
        g = self.g
        rng = self.rng
        if self.plan:
            return self.plan.pop(0), False
        if ctx == "cross":
            return CROSS, False
        if ctx in ("rest", "none"):
            return SCENE, False
        phase = task.phase
        if phase in ("onset",):
            return task.pick, False
        if phase in ("reach", "align", "approach", "press", "miss"):
            grip_d = self._gripper_distance(percept, task.pick)
            final = grip_d is not None and grip_d < g.final_approach_dist_m and phase != "reach"
            home = task.pick
            if self.style == "gripper_follower" and not final:
                home = GRIPPER
            if self.glance:
                return home, False
            if final:
                if rng.random() < 0.5 * g.reach_monitor_prob:
                    return GRIPPER, True
                return task.pick, False
            if rng.random() >= g.reach_shift_prob:
                return home, False
            distractors = self._distractor_weights(task.pick, percept)
            p_dis = min(0.9, sum(w for _, w in distractors))
            if distractors and rng.random() < p_dis:
                names = [n for n, _ in distractors]
                w = np.array([w for _, w in distractors])
                return names[int(rng.choice(len(names), p=w / w.sum()))], True
            if home == GRIPPER:
                return (task.pick,
                        True) if rng.random() < g.follower_target_prob else (GRIPPER, False)
            if rng.random() < g.reach_monitor_prob:
                return GRIPPER, True
            return home, False
        checking = task.check_done_t is None or t < task.check_done_t
        if phase in ("lift",) or (phase == "check" and checking):
            return task.pick, False
        if phase in ("check", "transport", "place", "release"):
            near = phase in ("place", "release")
            home = task.disk
            on_disk = task.gaze_on_disk_t is not None
            if self.style == "gripper_follower" and phase == "transport" and on_disk:
                home = GRIPPER
            if task.gaze_on_disk_t is None:
                return task.disk, False
            if self.glance:
                return home, False
            if rng.random() >= g.reach_shift_prob:
                return home, False
            if not near and rng.random() < g.place_distractor_prob:
                others = [o.name for o in percept.pickables() if o.name != task.pick and o.visible]
                if others:
                    return others[int(rng.integers(len(others)))], True
            if home == GRIPPER:
                return (task.disk,
                        True) if rng.random() < g.follower_target_prob else (GRIPPER, False)
            p_mon = g.place_monitor_prob * (0.5 if near else 1.0)
            if rng.random() < p_mon:
                # mostly the gripper; its load now and then (the grasp was checked already)
                return (GRIPPER if rng.random() < 0.85 else task.pick), True
            return home, False
        # after the release, until the screen changes: the placed object and the disk
        return (task.disk if rng.random() < 0.6 else task.pick), False

    def _gripper_distance(self, percept, name):
        o = percept.by_name(name)
        if o is None or percept.gripper_position is None:
            return None
        return float(np.linalg.norm(percept.gripper_position - o.position))

    # ---- timing ---------------------------------------------------------------------------------
    def _fix_duration(self, mean):
        k = self.g.fixation_shape
        return max(self.g.fixation_min_s, float(self.rng.gamma(k, mean / k)))

    def _saccade_duration(self, amp_deg):
        return self.g.saccade_intercept_s + self.g.saccade_slope_s_per_deg * amp_deg

    def _blink_rate(self, ctx):
        r = self.g.blink_rate_per_min / 60.0
        return r * (self.g.blink_task_factor if ctx == "task" else 1.0)

    # ---- stepping
    # ----------------------------------------------------------------------------------
    def interrupt(self, t, latency):
        """The task changed what matters: end the current fixation soon (a task-driven saccade)."""
        if self.state == "fixation" and self.t_end > t + latency:
            self.t_end = t + latency

    def queue(self, targets):
        self.plan = list(targets)

    def step(self, t, dt, percept, task, ctx):
        if self.next_blink is None:
            self.next_blink = t + self.rng.exponential(1.0 / max(1e-6, self._blink_rate(ctx)))
        if t < self.blink_until:
            return
        if self.state == "none":
            self.free_point = percept.table_centre()
            self.target, self.anchor = CROSS if ctx == "cross" else SCENE, np.zeros(3)
            self.state, self.t_end = "fixation", t + self._fix_duration(self.g.fixation_mean_s)
            self.dir = direction_to(self.point(percept), percept.viewer_position,
                                    percept.viewer_quat)
        if self.state == "saccade":
            if t >= self.t_end:
                self._land(t, percept, task)
            return
        # fixation: pursuit of a moving target, drift, blinks, then maybe the next saccade
        self._pursue(t, dt, percept)
        self.drift += self.rng.normal(0.0,
                                      math.radians(self.g.drift_deg_per_sqrt_s) * math.sqrt(dt), 2)
        self.drift *= math.exp(-dt / 0.5)   # drift is bounded: slow re-centring by microsaccades
        if t >= self.next_blink:
            dur = max(0.05, self.rng.normal(self.g.blink_duration_mean_s,
                                            self.g.blink_duration_sd_s))
            self.blink_until = t + dur
            self.t_end += dur
            rate = max(1e-6, self._blink_rate(ctx))
            self.next_blink = t + dur + self.rng.exponential(1.0 / rate)
            return
        if t >= self.t_end:
            self._start_saccade(t, percept, task, ctx)

    def _pursue(self, t, dt, percept):
        """Smooth pursuit of a moving fixated object with gain < 1; a catch-up saccade when it
        lags."""
        ref = self._ref(self.target, percept)
        self.pursuit = False
        if ref is None or self.target in (SCENE, CROSS):
            self.prev_ref = None
            return
        ref = np.asarray(ref, float)
        if self.prev_ref is not None and self.anchor is not None:
            step = ref - self.prev_ref
            dist = max(0.1, float(np.linalg.norm(ref - percept.viewer_position)))
            speed_deg = math.degrees(float(np.linalg.norm(step)) / dist) / dt
            if speed_deg > self.g.pursuit_speed_deg_s:
                self.pursuit = True
            self.anchor = self.anchor - (1.0 - self.g.pursuit_gain) * step
            lag_deg = math.degrees(float(np.linalg.norm(self.anchor - self.aim_anchor)) / dist)
            if lag_deg > 2.0 * self.g.corrective_threshold_deg and not self.corrective:
                self.corrective = True        # catch-up saccade onto the object
                self.t_end = t
        self.prev_ref = ref.copy()

    def _start_saccade(self, t, percept, task, ctx):
        # before free_point may move to the next scene point
        cur = self.direction(t, percept)[0]
        if self.corrective:
            name, glance = self.target, self.glance
            gain, aim_anchor = 1.0, self.aim_anchor
        else:
            name, glance = self._choose(t, percept, task, ctx)
            if self._ref(name, percept) is None:
                name, glance = SCENE, False
            if name == SCENE:
                c = percept.table_centre()
                r = self.g.rest_scan_radius_m
                self.free_point = c + np.array([self.rng.uniform(-r, r), self.rng.uniform(-r, r),
                                                0.0])
            elif name == CROSS:
                self.free_point = percept.table_centre()
            aim_anchor = self._jitter(name, percept)
            gain = self.rng.normal(self.g.saccade_gain, self.g.saccade_gain_sd)
        ref = self._ref(name, percept)
        aim_dir = direction_to(ref + aim_anchor, percept.viewer_position, percept.viewer_quat)
        amp = angle_deg(cur, aim_dir)
        if amp < 0.3:
            # a refixation within the fovea is not a saccade: just a new fixation on the same spot
            self.target, self.anchor = name, aim_anchor
            self.glance, self.corrective = glance, False
            self._begin_fixation(t, name, glance)
            return
        land = perturb_direction(rotate_towards(cur, aim_dir, gain),
                                 math.radians(0.1 * amp * self.g.saccade_gain_sd), self.rng)
        self.sac_from, self.sac_to, self.sac_t0 = cur, land, t
        self.t_end = t + self._saccade_duration(amp)
        self.state = "saccade"
        self.target, self.glance = name, glance
        self.aim_anchor = aim_anchor
        self.landing_error = angle_deg(land, aim_dir)
        self.drift = np.zeros(2)

    def _land(self, t, percept, task):
        name = self.target
        ref = self._ref(name, percept)
        dist = float(np.linalg.norm(ref + self.aim_anchor - percept.viewer_position))
        # The landing point expressed on the object, so it moves with it (pursuit of the gripper).
        world_dir = quat_to_matrix(percept.viewer_quat) @ self.sac_to
        self.anchor = percept.viewer_position + world_dir * dist - ref
        self.landings.append((t, name))
        self.prev_ref = None
        self.dir = self.sac_to
        if task is not None:
            if name == task.pick and task.gaze_on_pick_t is None and task.phase == "onset":
                task.gaze_on_pick_t = t
            if name == task.disk and task.holding and task.gaze_on_disk_t is None and \
                    task.check_done_t is not None and t >= task.check_done_t:
                task.gaze_on_disk_t = t
        if self.landing_error > self.g.corrective_threshold_deg and not self.corrective:
            self.corrective = True
            self.state = "fixation"
            self.t_end = t + self.g.corrective_latency_s
            return
        self.corrective = False
        self._begin_fixation(t, name, self.glance)

    def _begin_fixation(self, t, name, glance):
        if name == self.planning_target:
            mean = self.g.planning_glance_mean_s
            self.planning_target = None
        elif glance:
            mean = self.g.glance_fixation_mean_s
        else:
            mean = self.g.fixation_mean_s
        self.state = "fixation"
        self.t_end = t + self._fix_duration(mean)

    def start_cue(self, t, task):
        """Cue onset: after a saccadic reaction time, the planning glance at the disk (§3.4)."""
        self.plan = [task.disk]
        self.planning_target = task.disk
        lat = max(0.08, self.rng.normal(self.g.cue_latency_mean_s, self.g.cue_latency_sd_s))
        if self.state == "fixation":
            self.corrective = False
            self.t_end = t + lat

    # ---- output
    # --------------------------------------------------------------------------------------
    def direction(self, t, percept):
        """(unit direction in the viewer frame, movement type)."""
        if self.state == "saccade":
            tau = min(1.0, max(0.0, (t - self.sac_t0) / max(1e-3, self.t_end - self.sac_t0)))
            return rotate_towards(self.sac_from, self.sac_to, min_jerk(tau)), MOVEMENT_SACCADE
        if self.state == "none":
            return self.dir, MOVEMENT_FIXATION
        p = self.point(percept)
        v = to_viewer(p, percept.viewer_position, percept.viewer_quat)
        d = v / max(1e-9, np.linalg.norm(v))
        az = math.atan2(d[1], d[0]) + self.drift[0]
        el = math.asin(max(-1.0, min(1.0, d[2]))) + self.drift[1]
        d = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        move = MOVEMENT_SMOOTH_PURSUIT if self.pursuit else MOVEMENT_FIXATION
        return d, move

    def point_of_regard(self, t, percept, direction):
        if self.state == "saccade":
            ref = self._ref(self.target, percept)
            dist = float(np.linalg.norm(ref - percept.viewer_position)) if ref is not None else 1.5
            return percept.viewer_position + quat_to_matrix(percept.viewer_quat) @ direction * dist
        return self.point(percept)
