"""Message converters of the ROS layer, one module per message family.

Each message type is built one way, by `build.constructor` (the generated constructors'
messages, without their default sub-messages); the nodes and the in-process generator
call the same functions, so both publish the same messages.

- `std`: builtin_interfaces/Time, std_msgs/Header, geometry_msgs Point, Vector3,
  Quaternion, Pose, PoseStamped, rosgraph_msgs/Clock, and back to numbers.
- `gaze`: GazeSample, AoiLikelihoods, OperatorEye -> the device model's input.
- `scene`: SceneState -> the AoI analysis' SceneDesc.
- `arbitration`: GripperCommand, ArbitrationState, Joy trigger, IntentEstimate ->
  EstimateInfo, SceneState -> SceneInfo.
- `operator`: OperatorEye, OperatorHand, the controller's PoseStamped and Joy.
- `intent`: IntentEstimate.
- `cdr`: CDR serialisation of the bag schema's types (the world node's and the generator's).

The world's SceneState, TrialEvent and Image are built in teleop_sim_node.world.messages
(from the world's state), with the same constructors.
"""
