"""Seed 000's drivers (issue 18): read image bags, train the gaze MDN and the policies, run the
policies in closed loop. The networks, metrics and model files are gaze_intent_core.imitation.

- data.py          (image, gaze, gripper, command) samples streamed from bags with /operator/view
- train_mdn.py     the MDN and the regression baseline on op1 / op2, Table I on op3 / op4
- train_policy.py  behaviour cloning of both policies on the successful training trials
- closed_loop.py   the policies alone in PyBullet: training scene, added distractor, removed object
- assist.py        mode learned in the in-process session loop (closed_loop --modes learned)
- choices.py       the command lines' comma-separated choices
"""
