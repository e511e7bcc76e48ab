"""The trial protocol of Fuchs & Belardinelli 2021 §3.2 as a state machine, and schedules
(ROS-free).

    rest (rest_s, 5 s in the paper) -> fixation (wait until the TCP is back at the
    rest pose) -> start (the cue: the disk in the pick target's colour appears) ->
    reach -> grasp (trigger press that holds the target) -> transport -> release
    -> settle -> end (success or a failure reason) -> done -> next trial

`TrialProtocol(world)` is driven by the world's state and sim time only:
`events = protocol.update()` after each `world.step(dt)` returns `TrialEventData`
(the fields of gaze_intent_msgs/TrialEvent). The protocol acts on the world
through the injected `GripperWorld` (reset the cylinders, new colours, show the
disk); it never moves an object during a trial.

Definitions (where the paper is silent the choice is stated):
- Ground truth: `pick_<i>` from TRIAL_START to GRASP, `place_<j>` from GRASP to
  TRIAL_END (paper: phases separated by the grasp button press). The GRASP and
  GRASP_ATTEMPT events are stamped with the time of the press; they are emitted
  once the fingers have closed (at most `grasp_check_s` later).
- A press is an attempt; `grasp_attempts` counts every press in the trial. A
  press that holds nothing within `grasp_check_s` (or is released first) is
  EVENT_GRASP_ATTEMPT; more than `max_grasp_attempts` failed presses end the
  trial (FAILURE_TOO_MANY_ATTEMPTS). Holding another cylinder: FAILURE_WRONG_OBJECT.
- Success (paper: released "within 10 cm of the placing disk"): after the release,
  `settle_s` later, the target stands upright (tilt < upright_tilt_deg) on the table
  with its axis within success_radius_m of the disk centre.
- Toppled: any cylinder not held tilts more than toppled_tilt_deg; fell off: a
  cylinder's centre below the table top or outside the table outline; dropped:
  the trigger is still pressed but nothing has been held for `drop_grace_s`.
"""
import enum
from dataclasses import dataclass, replace
from typing import List, Optional, Sequence

import numpy as np

from .scene import load_scene

# Values of gaze_intent_msgs/TrialEvent, repeated so the core needs no ROS.
EVENT_REST, EVENT_FIXATION, EVENT_TRIAL_START, EVENT_GRASP = 0, 1, 2, 3
EVENT_GRASP_ATTEMPT, EVENT_RELEASE, EVENT_TRIAL_END, EVENT_RESET = 4, 5, 6, 7
FAILURE_NONE, FAILURE_TOPPLED, FAILURE_DROPPED, FAILURE_FELL_OFF_TABLE = 0, 1, 2, 3
FAILURE_NO_GRASP_TIMEOUT, FAILURE_PLACE_TIMEOUT, FAILURE_MISPLACED = 4, 5, 6
FAILURE_WRONG_OBJECT, FAILURE_ABORTED, FAILURE_TOO_MANY_ATTEMPTS = 7, 8, 9
# Values of SceneState.display
DISPLAY_REST, DISPLAY_FIXATION, DISPLAY_CUE, DISPLAY_DONE = 0, 1, 2, 3

EVENT_NAMES = {EVENT_REST: "REST", EVENT_FIXATION: "FIXATION", EVENT_TRIAL_START: "TRIAL_START",
               EVENT_GRASP: "GRASP", EVENT_GRASP_ATTEMPT: "GRASP_ATTEMPT",
               EVENT_RELEASE: "RELEASE",
               EVENT_TRIAL_END: "TRIAL_END", EVENT_RESET: "RESET"}


class Phase(enum.Enum):
    IDLE = "idle"            # no trial: waiting for a request or the schedule
    REST = "rest"
    FIXATION = "fixation"
    REACH = "reach"          # cue shown, pick phase
    TRANSPORT = "transport"  # target held, place phase
    SETTLE = "settle"        # released, waiting for the cylinder to come to rest
    DONE = "done"            # outcome shown


DISPLAY_OF_PHASE = {Phase.IDLE: DISPLAY_REST, Phase.REST: DISPLAY_REST,
                    Phase.FIXATION: DISPLAY_FIXATION,
                    Phase.REACH: DISPLAY_CUE, Phase.TRANSPORT: DISPLAY_CUE,
                    Phase.SETTLE: DISPLAY_CUE,
                    Phase.DONE: DISPLAY_DONE}


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run. Negative targets and seed 0 are drawn from the protocol's generator."""

    scene: str = ""          # scene file stem or path; "" keeps the current scene
    pick: int = -1
    place: int = -1
    seed: int = 0
    skip_rest: bool = False  # start at once: no rest and no fixation phase


@dataclass
class TrialEventData:
    """The fields of gaze_intent_msgs/TrialEvent; `t` is the stamp (sim time)."""

    t: float
    trial_id: int
    event: int
    scene_name: str
    configuration: str
    pick_target: int
    place_target: int
    intention: str = ""
    grasp_attempts: int = 0
    success: bool = False
    failure_reason: int = FAILURE_NONE
    failure_detail: str = ""
    seed: int = 0

    @property
    def name(self):
        return EVENT_NAMES[self.event]


@dataclass(frozen=True)
class ProtocolConfig:
    rest_s: float = 5.0          # paper §3.2: "a resting time of 5 s"
    done_s: float = 1.0          # outcome display before the next rest
    settle_s: float = 0.5        # after the release, before the outcome is judged
    # a press must hold something within this (the fingers close in ~0.15 s)
    grasp_check_s: float = 0.6
    drop_grace_s: float = 0.3
    fixation_hold_s: float = 0.2  # the TCP must stay at the rest pose this long


class Schedule:
    """A list of TrialSpec run one after the other by the protocol."""

    def __init__(self, trials: Sequence[TrialSpec] = ()):
        self.trials = list(trials)
        self._next = 0

    @classmethod
    def random(cls, n, scenes, seed, scene_dir=None):
        """`n` trials over `scenes` (stems or paths), scene, pick, place and seed drawn from one
        generator."""
        if not scenes:
            raise ValueError("Schedule.random: the scene list is empty")
        rng = np.random.default_rng(seed)
        loaded = [load_scene(s, scene_dir) for s in scenes]
        trials = []
        for _ in range(int(n)):
            k = int(rng.integers(len(scenes)))
            trials.append(TrialSpec(scene=scenes[k], pick=int(rng.integers(loaded[k].n_pick)),
                                    place=int(rng.integers(loaded[k].n_place)),
                                    seed=int(rng.integers(1, 2 ** 63))))
        return cls(trials)

    @classmethod
    def cycled(cls, n, scenes, seed, scene_dir=None):
        """`n` trials alternating over `scenes`; within a scene the targets cycle through every
        (pick, place) pair, shuffled anew each cycle, so every configuration and pair is
        balanced."""
        if not scenes:
            raise ValueError("Schedule.cycled: the scene list is empty")
        rng = np.random.default_rng(seed)
        loaded = [load_scene(s, scene_dir) for s in scenes]
        queues = [[] for _ in scenes]
        trials = []
        for k in range(int(n)):
            i = k % len(scenes)
            if not queues[i]:
                pairs = [(a, b) for a in range(loaded[i].n_pick) for b in range(loaded[i].n_place)]
                queues[i] = [pairs[j] for j in rng.permutation(len(pairs))]
            pick, place = queues[i].pop()
            trials.append(TrialSpec(scene=scenes[i], pick=pick, place=place,
                                    seed=int(rng.integers(1, 2 ** 62))))
        return cls(trials)

    def __len__(self):
        return len(self.trials)

    @property
    def remaining(self):
        return len(self.trials) - self._next

    def pop(self):
        if self._next >= len(self.trials):
            return None
        self._next += 1
        return self.trials[self._next - 1]


class ProtocolBusy(RuntimeError):
    """A trial is running; start_trial refuses (reset first)."""


class TrialProtocol:
    def __init__(self, world, schedule: Optional[Schedule] = None,
                 config: ProtocolConfig = ProtocolConfig(),
                 seed=0, scene_dir=None):
        self.world = world
        self.schedule = schedule or Schedule()
        self.config = config
        self.rng = np.random.default_rng(seed)
        self.scene_dir = scene_dir
        self.phase = Phase.IDLE
        self.trial_id = 0
        self.spec = None             # the resolved TrialSpec of the current/last trial
        self.attempts = 0
        self.outcome = None          # the last TRIAL_END event
        self.skipped = []            # schedule entries that failed validation
        self._events: List[TrialEventData] = []
        self._t_phase = world.time
        self._grasp_prev = False
        self._press_t = None
        self._fix_since = None
        self._lost_since = None

    # ----------------------------------------------------------------- views
    @property
    def display(self):
        return DISPLAY_OF_PHASE[self.phase]

    @property
    def active(self):
        return self.phase not in (Phase.IDLE, Phase.DONE)

    @property
    def intention(self):
        """Ground truth of the current phase: "pick_i", "place_j" or ""."""
        if self.phase == Phase.REACH:
            return "pick_%d" % self.spec.pick
        if self.phase in (Phase.TRANSPORT, Phase.SETTLE):
            return "place_%d" % self.spec.place
        return ""

    @property
    def finished(self):
        """True when idle with nothing left on the schedule."""
        return self.phase == Phase.IDLE and self.schedule.remaining == 0

    # ------------------------------------------------------------ requests
    def resolve(self, spec: TrialSpec):
        """Validate a request and draw what it leaves open; raises ValueError/SceneError, changes
        nothing."""
        scene = self.world.scene if not spec.scene else load_scene(spec.scene, self.scene_dir)
        for name, idx, n in (("pick_target", spec.pick, scene.n_pick),
                             ("place_target", spec.place, scene.n_place)):
            if idx >= n:
                raise ValueError("%s %d out of range: scene '%s' has %d (use -1 for random)"
                                 % (name, idx, scene.name, n))
        pick = spec.pick if spec.pick >= 0 else int(self.rng.integers(scene.n_pick))
        place = spec.place if spec.place >= 0 else int(self.rng.integers(scene.n_place))
        seed = spec.seed if spec.seed > 0 else int(self.rng.integers(1, 2 ** 63))
        return scene, replace(spec, pick=pick, place=place, seed=seed)

    def start_trial(self, spec: TrialSpec):
        """Begin a trial now (from IDLE or DONE); returns the resolved spec. Raises
        ProtocolBusy/ValueError."""
        if self.active:
            raise ProtocolBusy("trial %d is running (phase %s); reset the world first"
                               % (self.trial_id, self.phase.value))
        scene, spec = self.resolve(spec)
        self._begin(scene, spec)
        return spec

    def abort(self, detail="aborted"):
        """End a running trial with FAILURE_ABORTED (e.g. at shutdown); returns the events."""
        if self.active:
            self._end(False, FAILURE_ABORTED, detail)
        out, self._events = self._events, []
        return out

    def reset(self, scene_name=""):
        """Abort any trial, optionally switch scene, put everything back. Raises SceneError before
        changing anything."""
        scene = load_scene(scene_name, self.scene_dir) if scene_name else None
        if self.active:
            self._end(False, FAILURE_ABORTED, "aborted by a world reset")
        if scene is not None:
            self.world.load_scene(scene)
        self.world.reset_objects()
        self.world.reset_gripper()
        self.world.show_place_target(-1)
        self._set_phase(Phase.IDLE)
        self._emit(EVENT_RESET)

    def update(self, state=None):
        """Advance the protocol to the world's current time; returns the new TrialEventData.

        Pass the `world.state()` you already took for this step to save a second read.
        """
        st = self.world.state() if state is None else state
        t = st.time
        dt_phase = t - self._t_phase
        c, lim = self.config, self.world.scene.limits
        pressed = st.grasp_command and not self._grasp_prev
        released = self._grasp_prev and not st.grasp_command
        self._grasp_prev = st.grasp_command

        if self.phase == Phase.IDLE:
            nxt = self.schedule.pop()
            if nxt is not None:
                try:
                    scene, spec = self.resolve(nxt)
                except ValueError as exc:  # a bad entry is skipped, not fatal to the session
                    self.skipped.append("schedule entry %r: %s" % (nxt, exc))
                else:
                    self._begin(scene, spec)
        elif self.phase == Phase.REST and dt_phase >= c.rest_s:
            self._set_phase(Phase.FIXATION)
            self._emit(EVENT_FIXATION)
        elif self.phase == Phase.FIXATION:
            at_rest = (np.linalg.norm(st.tcp_position - st.scene.rest_position)
                       <= lim.rest_tolerance_m
                       and not st.grasp_command)
            self._fix_since = (self._fix_since if self._fix_since is not None
                               else t) if at_rest else None
            if self._fix_since is not None and t - self._fix_since >= c.fixation_hold_s:
                self._cue()
        elif self.phase in (Phase.REACH, Phase.TRANSPORT, Phase.SETTLE):
            self._track_trial(st, t, dt_phase, pressed, released)
        elif self.phase == Phase.DONE and dt_phase >= c.done_s:
            self._set_phase(Phase.IDLE)
        out, self._events = self._events, []
        return out

    # ------------------------------------------------------------ internals
    def _track_trial(self, st, t, dt_phase, pressed, released):
        c, lim, sc = self.config, st.scene.limits, st.scene
        # Checked first: a toppled or fallen cylinder ends the trial whatever the gripper does.
        if self._check_scene_failures(st):
            return
        if self.phase == Phase.REACH:
            if pressed:
                self.attempts += 1
                self._press_t = t
            if self._press_t is not None:
                if st.held >= 0:
                    press_t, self._press_t = self._press_t, None
                    if st.held != self.spec.pick:
                        self._end(False, FAILURE_WRONG_OBJECT,
                                  "grasped cylinder %d instead of %d" % (st.held, self.spec.pick))
                        return
                    self._set_phase(Phase.TRANSPORT, t0=press_t)
                    self._emit(EVENT_GRASP, t=press_t, intention="place_%d" % self.spec.place)
                    return
                if not st.grasp_command or t - self._press_t >= c.grasp_check_s:
                    press_t, self._press_t = self._press_t, None
                    self._emit(EVENT_GRASP_ATTEMPT, t=press_t)
                    if self.attempts >= lim.max_grasp_attempts:
                        self._end(False, FAILURE_TOO_MANY_ATTEMPTS,
                                  "%d grasp attempts without a hold" % self.attempts)
                        return
            if dt_phase >= lim.pick_timeout_s:
                self._end(False, FAILURE_NO_GRASP_TIMEOUT,
                          "no grasp within %.1f s" % lim.pick_timeout_s)
        elif self.phase == Phase.TRANSPORT:
            if released:
                self._emit(EVENT_RELEASE)
                self._set_phase(Phase.SETTLE)
                return
            if st.held == self.spec.pick:
                self._lost_since = None
            elif self._lost_since is None:
                self._lost_since = t
            if self._lost_since is not None and t - self._lost_since >= c.drop_grace_s:
                self._end(False, FAILURE_DROPPED,
                          "cylinder %d slipped out of the gripper" % self.spec.pick)
            elif dt_phase >= lim.place_timeout_s:
                self._end(False, FAILURE_PLACE_TIMEOUT,
                          "no release within %.1f s" % lim.place_timeout_s)
        elif self.phase == Phase.SETTLE and dt_phase >= c.settle_s:
            i, j = self.spec.pick, self.spec.place
            tilt = np.degrees(st.cylinder_tilts[i])
            pos = st.cylinder_positions[i]
            dist = float(np.linalg.norm(pos[:2] - sc.place_positions[j]))
            if st.held == i:
                self._end(False, FAILURE_MISPLACED,
                          "cylinder %d still in the gripper after the release" % i)
            elif tilt > lim.upright_tilt_deg:
                self._end(False, FAILURE_TOPPLED,
                          "cylinder %d not upright after the release (tilt %.0f deg)" % (i, tilt))
            elif dist > lim.success_radius_m:
                self._end(False, FAILURE_MISPLACED,
                          "cylinder %d released %.3f m from disk %d (limit %.2f m)"
                          % (i, dist, j, lim.success_radius_m))
            else:
                self._end(True, FAILURE_NONE, "placed %.3f m from disk %d" % (dist, j))

    def _check_scene_failures(self, st):
        sc, lim = st.scene, st.scene.limits
        half = np.asarray(sc.table_size[:2]) / 2.0
        for k, pos in enumerate(st.cylinder_positions):
            if pos[2] < 0.0 or np.any(np.abs(pos[:2]) > half):
                self._end(False, FAILURE_FELL_OFF_TABLE, "cylinder %d fell off the table" % k)
                return True
        for k, tilt in enumerate(st.cylinder_tilts):
            if k != st.held and np.degrees(tilt) > lim.toppled_tilt_deg:
                self._end(False, FAILURE_TOPPLED,
                          "cylinder %d toppled (tilt %.0f deg)" % (k, np.degrees(tilt)))
                return True
        return False

    def _begin(self, scene, spec):
        w = self.world
        if scene is not w.scene and scene.path != w.scene.path:
            w.load_scene(scene)
        self.trial_id += 1
        self.spec = spec
        self.attempts = 0
        self._press_t = self._lost_since = self._fix_since = None
        rng = np.random.default_rng(spec.seed)
        palette = w.scene.colors
        colors = palette[rng.permutation(len(palette))[:w.scene.n_pick]]
        w.reset_objects()
        w.set_colors(colors)
        w.show_place_target(-1, colors[spec.pick])
        if spec.skip_rest:
            self._cue()
        else:
            self._set_phase(Phase.REST)
            self._emit(EVENT_REST)

    def _cue(self):
        self.world.show_place_target(self.spec.place, self.world.colors[self.spec.pick])
        self._set_phase(Phase.REACH)
        self._emit(EVENT_TRIAL_START, intention="pick_%d" % self.spec.pick)

    def _end(self, success, reason, detail):
        self._press_t = None
        self._emit(EVENT_TRIAL_END, success=success, failure_reason=reason, failure_detail=detail)
        self.outcome = self._events[-1]
        self._set_phase(Phase.DONE)

    def _set_phase(self, phase, t0=None):
        self.phase = phase
        self._t_phase = self.world.time if t0 is None else t0

    def _emit(self, event, t=None, **fields):
        spec = self.spec or TrialSpec()
        sc = self.world.scene
        self._events.append(TrialEventData(
            t=self.world.time if t is None else t, trial_id=self.trial_id, event=event,
            scene_name=sc.name,
            configuration=sc.configuration, pick_target=spec.pick, place_target=spec.place,
            grasp_attempts=self.attempts, seed=spec.seed, **fields))
