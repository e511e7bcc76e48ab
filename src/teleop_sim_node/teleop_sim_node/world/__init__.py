"""The gripper world core (ROS-free): scene files, PyBullet physics, the trial protocol.

- scene.py     load_scene(name or path) -> Scene; SceneError names file and key
- sim.py       GripperWorld: one DIRECT BulletClient, fixed steps, floating gripper, physical
  grasps
- protocol.py  TrialProtocol (rest -> fixation -> cue -> grasp -> release -> outcome), Schedule
- messages.py  scene_to_msg, gripper_pose_to_msg, trial_event_to_msg, clock_to_msg (message types
  only)
- scripted.py  ScriptedPickPlace, a waypoint driver for tests and benchmarks

Driving it without ROS (what the node and the fast data generator both do)::

    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld
    from teleop_sim_node.world.protocol import TrialProtocol, Schedule, ProtocolConfig

    world = GripperWorld(load_scene("lined_up"), time_step=0.01, substeps=3, seed=1)
    protocol = TrialProtocol(world, Schedule.random(100, ["lined_up", "triangle"], seed=1),
                             ProtocolConfig(rest_s=5.0), seed=1)
    while not protocol.finished:
        world.set_command(tcp_position, tcp_quaternion_xyzw, grasp)   # -> CommandCheck
        world.step(0.01)                                              # sim time += 0.01 s
        state = world.state()                                         # WorldState snapshot
        events = protocol.update(state)                               # [TrialEventData]
        if events:   # the protocol may have shown the disk or reset the objects: read again
            state = world.state()
        trial_msgs = [trial_event_to_msg(e) for e in events]
        scene_msg = scene_to_msg(state, protocol.display, protocol.trial_id)

Ground truth for the current step is `protocol.intention` ("pick_i", "place_j", "");
it goes only to /world/trial, never to the estimator.
"""
