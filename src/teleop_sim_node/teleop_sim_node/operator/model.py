"""The synthetic operator: eyes and hand of a participant of Fuchs & Belardinelli
(2021, §3.2-3.4), driven by explicit time.

    model = OperatorModel(load_profile("config/operators/op1.yaml"), np.random.default_rng(seed),
                          assisted=False)
    eye, hand = model.update(t, percept)      # any call rate >= 50 Hz

The model only sees a `Percept` (what is on the screen: SceneState + the gripper
pose); it never reads the trial's ground truth. It infers its pick target from
the disk's colour, notices grasps, misses and topples from the cylinders' poses
and follows the screen's display phase (rest, fixation cross, cue, done).

Time: the state advances on an internal fixed tick (`tick_s`, 5 ms) up to the
`t` of each call, and the outputs are evaluated at exactly `t` from analytic
trajectories (minimum-jerk hand segments, saccade profiles). Decisions and
random draws happen on ticks, so the behaviour does not depend on the call
rate (only on how fresh the percept is).

Assistance: with `assisted` (the operator knows the robot may move the gripper,
as participants of shared-autonomy studies do) a gripper seen away from where
the hand put it is judged by the response model (operator/response.py: follow
and let go, or push back after a reaction time) instead of being taken for
blocked. Without it the model, its draws and its outputs are the calibrated
unassisted operator's (a test holds them byte-identical).
"""
import math
from dataclasses import dataclass

import numpy as np

from .eyes import CROSS, GRIPPER, MOVEMENT_BLINK, SCENE, Eyes
from .hand import IDENTITY, UP, Hand
from .motion import Segment
from .percept import DISPLAY_CUE, DISPLAY_DONE, DISPLAY_FIXATION
from .response import Response
from .task import Task

TICK_S = 0.005
TRIGGER_CLICK = 0.5       # trigger travel at which the button registers (the grasp command)
TOPPLE_TILT_RAD = 0.6     # a cylinder leaning this far is seen as toppled
# the hand steers, nothing held or pressed
RESPONSE_PHASES = ("reach", "align", "approach", "transport", "place")


@dataclass(frozen=True)
class EyeCommand:
    direction: np.ndarray        # unit vector, viewer frame
    point_of_regard: np.ndarray  # world frame
    movement: int                # MOVEMENT_* (OperatorEye)
    eyes_open: bool
    fixated: str                 # diagnostic: the object the eyes mean to look at ("" for none)


@dataclass(frozen=True)
class HandCommand:
    position: np.ndarray         # TCP, world frame
    quat: np.ndarray             # x y z w, world frame (identity: upright gripper)
    trigger: float               # travel in [0, 1]
    trigger_pressed: bool


class OperatorModel:
    def __init__(self, profile, rng, tick_s=TICK_S, assisted=False):
        self.profile = profile
        self.rng = rng
        self.tick_s = float(tick_s)
        # Separate streams: the eyes' draws must not shift the hand's (and vice versa)
        # when percept timing changes the order of their events.
        self._eye_rng, self._hand_rng, self._task_rng = rng.spawn(3)
        self.eyes = Eyes(profile, self._eye_rng)
        self.hand = None
        self.task = None
        self.tasks = []               # every task started, for calibration and tests
        self.percept = None
        self.t_tick = None
        self.last_trial_id = None
        self.display = None
        self.rest_check = math.inf
        self.response = Response(profile.response,
                                 profile.hand.bump_detect_m) if assisted else None

    def set_assisted(self):
        """Assistance on from now: the response model judges what the gripper does (the live
        node learns the graph's mode from /arbitration/state); it draws nothing, so the streams
        of random draws are those of an operator assisted from the start."""
        if self.response is None:
            self.response = Response(self.profile.response, self.profile.hand.bump_detect_m)

    def set_response(self, params):
        """Another response model (ResponseParams) for an assisted operator, before it runs."""
        if self.response is None:
            raise ValueError("operator %s: a response model needs assistance on (assisted=True)"
                             % self.profile.name)
        self.response = Response(params, self.profile.hand.bump_detect_m)

    # ------------------------------------------------------------------------------------
    def update(self, t, percept=None):
        """Advance to time t with the latest percept; return (EyeCommand, HandCommand) or
        (None, None)."""
        if self.t_tick is not None and self.percept is not None:
            # Ticks before t still see the previous percept: a look at the screen at t
            # cannot inform decisions before t (this keeps the behaviour rate-independent).
            while self.t_tick + self.tick_s < t - 1e-9:
                self.t_tick += self.tick_s
                self._step(self.t_tick)
        if percept is not None:
            self.percept = percept
        if self.percept is None:
            return None, None
        if self.t_tick is None:
            self.t_tick = t
            self.hand = Hand(self.profile, self._hand_rng, self.percept.rest_position,
                             self.percept.rest_quat)
            self._step(t)
        while self.t_tick + self.tick_s <= t + 1e-9:
            self.t_tick += self.tick_s
            self._step(self.t_tick)
        return self._eye_out(t), self._hand_out(t)

    # ---- the task logic, once per tick
    # ----------------------------------------------------------------
    def _step(self, t):
        pc = self.percept
        disp = pc.display
        if disp != self.display:
            self._on_display(t, disp)
            self.display = disp
        if disp == DISPLAY_CUE and self.task is None and pc.trial_id != self.last_trial_id:
            disk = pc.cue_disk()
            pick = pc.pick_by_colour(disk)
            if disk is not None and pick is not None:
                self._start_task(t, pick.name, disk.name)
        if self.task is not None and self.task.phase != "after":
            self._task_step(t)
        elif disp == DISPLAY_FIXATION and t >= self.rest_check:
            self._rest_step(t)
        ctx = ("cross" if disp == DISPLAY_FIXATION else
               ("task" if self.task is not None else "rest"))
        self.eyes.step(t, self.tick_s, pc, self.task, ctx)

    def _on_display(self, t, disp):
        if disp != DISPLAY_CUE and self.task is not None:
            if self.task.phase != "after":
                self._abort(t, "placed" if self.task.released_t is not None else "ended")
            if disp != DISPLAY_DONE:
                self.task = None
        if disp == DISPLAY_FIXATION:
            self.task = None
            h = self.hand
            h.press(t, False)
            pc = self.percept
            end = h.move_through(t, [pc.rest_position], [2 * self.profile.hand.fitts_width_m],
                                 bow_up=h.clearance_bow(t, pc.rest_position, pc))
            h._orient(t, pc.rest_quat, end - t)
            self.rest_check = end + self.profile.hand.correction_dwell_s
            self.eyes.queue([CROSS])
            self.eyes.interrupt(t, max(0.08,
                                       self._task_rng.normal(self.profile.gaze.cue_latency_mean_s,
                                                             self.profile.gaze.cue_latency_sd_s)))

    def _rest_step(self, t):
        """At the fixation cross: correct toward the rest pose as the screen shows it."""
        pc, h = self.percept, self.hand
        hp = self.profile.hand
        if h.moving(t):
            return
        seen = pc.gripper_position if pc.gripper_position is not None else h.planned_position(t)
        err = h.judged_offset(pc.rest_position, seen, pc)
        if np.linalg.norm(err) > hp.rest_tolerance_m:
            end = h.correct(t, err)
        else:
            end = t
        self.rest_check = end + hp.correction_dwell_s

    def _start_task(self, t, pick, disk):
        self.task = Task(trial_id=self.percept.trial_id, t_cue=t, pick=pick, disk=disk, t_phase=t)
        self.task.set_phase(t, "onset")
        self.tasks.append(self.task)
        self.last_trial_id = self.percept.trial_id
        hp = self.profile.hand
        self.hand.onset_delay = max(0.05, self._task_rng.normal(hp.onset_after_gaze_s,
                                                                hp.onset_sd_s))
        self.hand.next_check = math.inf
        self.eyes.start_cue(t, self.task)
        if self.response is not None:
            self.response.new_trial()

    def _abort(self, t, outcome):
        task, h = self.task, self.hand
        if h.trigger(t) > 0.0:
            h.press(t, False)
        if task.phase not in ("onset",):
            h.move_through(t + self.profile.hand.trigger_press_s,
                           [h.planned_position(t) + UP * self.profile.hand.retract_height_m],
                           [2 * self.profile.hand.fitts_width_m])
        task.outcome = task.outcome or outcome
        task.set_phase(t, "after")

    def _seen_tcp(self, t):
        pc = self.percept
        if pc.gripper_position is not None:
            return pc.gripper_position
        return self.hand.planned_position(t)

    def _task_step(self, t):
        task, h, pc = self.task, self.hand, self.percept
        hp = self.profile.hand
        cyl = pc.by_name(task.pick)
        if cyl is None:
            self._abort(t, "ended")
            return
        ph = task.phase
        if ph in ("reach", "align", "approach", "press", "lift") and cyl.tilt() > TOPPLE_TILT_RAD:
            self._abort(t, "toppled")
            return
        if self.response is not None and ph in RESPONSE_PHASES and self._respond(t, cyl):
            return
        if ph in ("reach", "align", "approach") and self._bumped(t, cyl):
            return
        if ph == "onset":
            if task.gaze_on_pick_t is not None and t >= task.gaze_on_pick_t + h.onset_delay:
                self._plan_reach(t, cyl)
        elif ph == "reach":
            if t >= h.next_check:
                task.set_phase(t, "align")
                h.corrections = 0
                self._align_check(t, cyl)
        elif ph == "align":
            if t >= h.next_check:
                self._align_check(t, cyl)
        elif ph == "approach":
            if t >= h.next_check:
                self._approach_check(t, cyl)
        elif ph == "press":
            if t >= h.next_check:
                h.grasp_ref = (float(self._seen_tcp(t)[2]), float(cyl.position[2]))
                p0 = h.planned_position(t)
                h.segments = [s for s in h.segments if s.t0 <= t][-1:]
                dur = hp.lift_duration_s * max(
                    0.3, 1.0 + self._task_rng.normal(0.0, hp.duration_sd_frac))
                h.segments.append(Segment(t, dur, p0, p0 + UP * hp.lift_height_m))
                h.next_check = t + dur + 0.3
                task.set_phase(t, "lift")
        elif ph == "lift":
            dz_g = float(self._seen_tcp(t)[2]) - h.grasp_ref[0]
            dz_c = float(cyl.position[2]) - h.grasp_ref[1]
            if dz_c > hp.lift_detect_m:
                task.held_t = t
                task.check_done_t = t + self.profile.gaze.grasp_check_extra_s
                h.load_offset = cyl.position - self._seen_tcp(t)
                task.set_phase(t, "check")
            elif ((dz_g > 1.5 * hp.lift_detect_m and dz_c < 0.5 * hp.lift_detect_m)
                  or t >= h.next_check):
                self._miss(t, cyl)
        elif ph == "check":
            checked = task.check_done_t is not None and t >= task.check_done_t
            if checked and not getattr(task, "_eyes_told", False):
                task._eyes_told = True
                self.eyes.interrupt(t, 0.05)
            go = task.gaze_on_disk_t is not None and t >= task.gaze_on_disk_t + 0.5 * h.onset_delay
            if go or t >= task.check_done_t + 2.0:
                self._plan_transport(t, cyl)
        elif ph in ("transport", "place"):
            if np.linalg.norm(cyl.position - (self._seen_tcp(t) + h.load_offset)) > 0.08:
                self._abort(t, "dropped")
                return
            if t >= h.next_check:
                if ph == "transport" and task.replan_transport:
                    task.replan_transport = False
                    self._plan_transport(t, cyl)
                elif ph == "transport":
                    task.set_phase(t, "place")
                    h.corrections = 0
                self._place_check(t, cyl)
        elif ph == "release":
            if t >= h.next_check:
                h.move_through(t, [h.planned_position(t) + UP * hp.retract_height_m],
                               [2 * hp.fitts_width_m])
                task.released_t = task.released_t or t
                task.outcome = "placed"
                task.set_phase(t, "after")

    def _plan_reach(self, t, cyl, via=None):
        """The primary movement to the pre-grasp point (beside and above the target as it
        seems to be)."""
        h, pc, hp = self.hand, self.percept, self.profile.hand
        grasp = h.judged(h.grasp_point(cyl), pc, cyl)
        pre, above = h.pre_grasp(grasp, cyl, pc)
        pts = ([via] if via is not None else []) + [pre]
        widths = [2 * hp.fitts_width_m] * len(pts)
        end = h.move_through(t, pts, widths, bow_up=h.clearance_bow(t, pts[0], pc,
                                                                    exclude=cyl.name))
        h._orient(t, IDENTITY, end - t)
        h.aim = pre
        h.next_check = end + hp.correction_dwell_s
        self.task.bump_ref = np.array(cyl.position, float)
        self.task.bump_t = None
        self.task.set_phase(t, "reach")

    def _align_check(self, t, cyl):
        """At the pre-grasp point: line the open gripper up with the target as seen, then the
        slow, visually guided final approach (the fingers only go down around the cylinder once
        they are seen beside it)."""
        h, hp, pc = self.hand, self.profile.hand, self.percept
        if h.moving(t):
            h.next_check = h.segments[-1].t1 + hp.correction_dwell_s
            return
        gp = h.grasp_point(cyl)
        pre, _ = h.pre_grasp(gp, cyl, pc)
        err_grasp = self._let_go(h.judged_offset(gp, self._seen_tcp(t), pc, cyl))
        err = err_grasp + (pre - gp)
        far = np.linalg.norm(err) > 2 * hp.correction_threshold_m
        if far and h.corrections < hp.max_corrections:
            h.corrections += 1
            h.next_check = h.correct(t, err) + hp.correction_dwell_s
            return
        target = self._seen_tcp(t) + err_grasp
        end = h.move_through(t, [target], [hp.fitts_width_m],
                             max_speeds=[hp.final_approach_speed_m_s])
        h.aim = target
        h.corrections = 0
        h.next_check = end + hp.correction_dwell_s
        self.task.set_phase(t, "approach")

    def _bumped(self, t, cyl):
        """A bump seen before the press: the target moved or tilted, or the gripper is stuck.

        The operator stops after a visual reaction time, backs off and approaches
        again with a fresh look (no haptics: the bump is only seen). Returns True
        while the reaction is under way (the hand's plan is replaced).
        """
        task, h, hp = self.task, self.hand, self.profile.hand
        if task.bump_t is not None:
            if t < task.bump_t:
                return True
            task.bump_t = None
            task.bumps += 1
            self._back_off_and_reach(t, cyl)
            return True
        if task.bumps >= hp.max_bumps or getattr(task, "bump_ref", None) is None:
            return False
        moved = (float(np.linalg.norm((cyl.position - task.bump_ref)[:2]))
                 + cyl.half_height * cyl.tilt())
        # The hand knows where it put the controller: at the pre-grasp point and in the slow final
        # approach a gripper
        # seen far from there is held up by something (the drive lags fast movements, so not
        # before).
        v = float(np.linalg.norm(h.planned_position(t) - h.planned_position(t - 0.05))) / 0.05
        slow = task.phase in ("align", "approach") and v < 0.2
        # with assistance on, a gripper away from the hand is the robot's pull (self._respond)
        held_up = slow and self.response is None
        stuck = 0.0
        if held_up:
            stuck = float(np.linalg.norm(h.planned_position(t) - self._seen_tcp(t)))
        if moved > hp.bump_detect_m or stuck > 2.5 * hp.bump_detect_m:
            task.bump_t = t + hp.bump_reaction_s
            return True
        return False

    def _respond(self, t, cyl):
        """The response model's tick (assistance on): True when the hand pushes back now.

        The push is a corrective sub-movement against the pull; then the operator takes over:
        the interrupted step is judged and planned again from what it sees (the reach goes on
        to the alignment check, the transport is planned again, the checks correct as usual).
        """
        h, task, hp = self.hand, self.task, self.profile.hand
        hand = h.planned_position(t)
        v = float(np.linalg.norm(hand - h.planned_position(t - 0.05))) / 0.05
        if task.holding:
            disk = self.percept.by_name(task.disk)
            target = disk.position - h.load_offset if disk is not None else hand
        else:
            target = cyl.position
        push = self.response.step(t, self.tick_s, hand, self._seen_tcp(t), v, target, task.phase)
        if push is None:
            return False
        task.resists += 1
        h.next_check = h.correct(t, push) + hp.correction_dwell_s
        self.response.state.pushing_until = h.next_check
        if task.phase == "transport":
            task.replan_transport = True
        return True

    def _let_go(self, err):
        """The part of a seen gripper-target error the operator corrects itself: with assistance
        on, it leaves the share `trust` of the horizontal error to the robot
        (operator/response.py)."""
        if self.response is None:
            return err
        keep = 1.0 - self.response.let_go_share()
        return np.array([err[0] * keep, err[1] * keep, err[2]])

    def _back_off_and_reach(self, t, cyl):
        hp = self.profile.hand
        from .viewgeom import view_axes
        depth, _ = view_axes(cyl.position, self.percept.viewer_position)
        back = self._seen_tcp(t) + UP * hp.regrasp_back_m - depth * hp.regrasp_back_m
        self._plan_reach(t, cyl, via=back)

    def _approach_check(self, t, cyl):
        h, hp, task = self.hand, self.profile.hand, self.task
        if h.moving(t):
            h.next_check = h.segments[-1].t1 + hp.correction_dwell_s
            return
        # visual servoing of the last centimetres: each check after a small correction pools
        # the looks before it (the error is judged better the longer the operator looks)
        err = self._let_go(h.judged_offset(h.grasp_point(cyl), self._seen_tcp(t), self.percept,
                                           cyl,
                                           looks=1 + h.corrections))
        if np.linalg.norm(err) > hp.correction_threshold_m and h.corrections < hp.max_corrections:
            h.corrections += 1
            h.next_check = h.correct(t, err) + hp.correction_dwell_s
            return
        h.press(t, True)
        task.attempts += 1
        h.next_check = t + hp.trigger_press_s + hp.grasp_settle_s
        task.set_phase(t, "press")

    def _miss(self, t, cyl):
        h, hp, task = self.hand, self.profile.hand, self.task
        task.set_phase(t, "miss")
        h.press(t, False)
        if task.attempts >= hp.max_grasp_attempts:
            self._abort(t, "gave_up")
            return
        from .viewgeom import view_axes
        depth, _ = view_axes(cyl.position, self.percept.viewer_position)
        back = h.planned_position(t) + UP * hp.regrasp_back_m - depth * 0.5 * hp.regrasp_back_m
        # Re-grasp: back off with the fingers open, look again, approach again (a fresh judgement).
        self._plan_reach(t + hp.trigger_press_s, cyl, via=back)

    def _plan_transport(self, t, cyl):
        h, pc, hp, task = self.hand, self.percept, self.profile.hand, self.task
        disk = pc.by_name(task.disk)
        table_z = float(disk.position[2] - disk.half_height)
        judged = h.judged(disk.position, pc, None)
        off = h.load_offset
        hh = cyl.half_height
        over = np.array([judged[0] - off[0], judged[1] - off[1],
                         table_z + hp.transport_clearance_m + hh - off[2]])
        down = np.array([over[0], over[1], table_z + hp.place_release_height_m + hh - off[2]])
        # the load hangs below the gripper: lift it over the other cylinders, not just the fingers
        bow = h.clearance_bow(t, over, pc, exclude=cyl.name, hang=max(0.0, hh - off[2]),
                              reach=cyl.radius)
        end = h.move_through(t, [over, down], [2 * hp.fitts_width_m, hp.fitts_width_m], bow_up=bow)
        h._orient(t, IDENTITY, end - t)
        h.next_check = end + hp.correction_dwell_s
        task.set_phase(t, "transport")

    def _place_check(self, t, cyl):
        h, hp, task, pc = self.hand, self.profile.hand, self.task, self.percept
        if h.moving(t):
            h.next_check = h.segments[-1].t1 + hp.correction_dwell_s
            return
        disk = pc.by_name(task.disk)
        err = self._let_go(h.judged_offset(disk.position, cyl.position, pc))
        err[2] = 0.0
        if np.linalg.norm(err) > hp.place_tolerance_m and h.corrections < hp.max_corrections:
            h.corrections += 1
            h.next_check = h.correct(t, err) + hp.correction_dwell_s
            return
        h.press(t, False)
        task.released_t = t
        h.next_check = t + hp.trigger_press_s + 0.1
        task.set_phase(t, "release")

    # ---- outputs
    # ------------------------------------------------------------------------------------
    def _eye_out(self, t):
        pc, e = self.percept, self.eyes
        d, move = e.direction(t, pc)
        closed = t < e.blink_until
        por = e.point_of_regard(t, pc, d)
        name = e.target
        if name == GRIPPER:
            eff = pc.effector()
            name = eff.name if eff is not None else "gripper"
        elif name == SCENE:
            name = ""
        return EyeCommand(direction=d, point_of_regard=np.asarray(por, float),
                          movement=MOVEMENT_BLINK if closed else move, eyes_open=not closed,
                          fixated=name)

    def _hand_out(self, t):
        h = self.hand
        trig = float(h.trigger(t))
        return HandCommand(position=h.position(t), quat=h.quat(t), trigger=trig,
                           trigger_pressed=trig >= TRIGGER_CLICK)
