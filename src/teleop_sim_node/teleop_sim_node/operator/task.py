"""The operator's own understanding of the current trial (its beliefs, not ground truth).

Phases (what the operator thinks it is doing), in order:
  onset -> reach -> align -> approach -> press -> lift -> check -> transport -> place
  -> release -> after
with `miss` looping back to the approach (a re-grasp) and `abort` when it
sees the task fail (a toppled cylinder, too many misses, a dropped load).
The eyes and the hand both read it; the eyes write the times they first land on
the pick target and on the place target, which is how the gaze leads the hand.
"""
from dataclasses import dataclass, field
from typing import Optional

PICK_PHASES = ("onset", "reach", "align", "approach", "press", "miss")
PLACE_PHASES = ("lift", "check", "transport", "place", "release")


@dataclass
class Task:
    trial_id: int
    t_cue: float
    pick: str                       # name of the cylinder matching the disk's colour
    disk: str                       # name of the visible place target
    phase: str = "onset"
    t_phase: float = 0.0
    attempts: int = 0               # trigger presses so far
    bumps: int = 0                  # bumps seen and reacted to (stop, back off, re-approach)
    # wrong pulls of the assistance pushed back (operator/response.py)
    resists: int = 0
    replan_transport: bool = False  # a push-back interrupted the transport: plan it again
    # the target's position when the current approach was planned
    bump_ref: Optional[object] = None
    bump_t: Optional[float] = None           # when the hand reacts to a bump just seen
    gaze_on_pick_t: Optional[float] = None   # eyes first landed on the pick target
    gaze_on_disk_t: Optional[float] = None   # eyes landed on the disk after the grasp check
    held_t: Optional[float] = None           # hand saw the object rise with the gripper
    check_done_t: Optional[float] = None     # eyes may leave the picked object
    released_t: Optional[float] = None
    outcome: str = ""               # "", "placed", "toppled", "gave_up", "dropped", "ended"
    log: list = field(default_factory=list)   # (t, phase) history, for tests and diagnostics

    def set_phase(self, t, phase):
        self.phase = phase
        self.t_phase = t
        self.log.append((t, phase))

    @property
    def holding(self):
        return self.phase in ("check", "transport", "place")
