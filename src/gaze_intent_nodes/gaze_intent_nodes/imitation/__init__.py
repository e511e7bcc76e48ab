"""Seed 000 (issue 18): gaze prediction from the operator's view and gaze-cropped imitation.

ROS-free (numpy, torch, OpenCV; bags read with rosbags through bag.schema):

- metrics.py  saliency metrics of the seed's Table I (AUC-Judd, CC, NSS, SIM, KL) on maps
- mdn.py      the gaze MDN (conv -> spatial softmax -> 2 FC -> 2-component bivariate Gaussian
              mixture over image coordinates), its likelihood and density maps, and the
              regression-MLP baseline with the same trunk
- camera.py   the viewer camera (gaze direction <-> pixel, CameraInfo intrinsics) and the JPEG codec,
              shared with the world's renderer (teleop_sim_node.world.view)
- modelfile.py  npz + JSON model files (no pickle) for the torch networks
- data.py     (image, gaze, gripper, command) samples streamed from bags with /operator/view
- policy.py   the gaze-cropped BC policy (two crops around the MDN's gazes + proprioception ->
              TCP velocity and grasp) and the same network on the whole downscaled image

Drivers (they move to the experiments package with the layout move):
- train_mdn.py     the MDN and the regression baseline on op1 / op2, Table I on op3 / op4
- train_policy.py  behaviour cloning of both policies on the successful training trials
- closed_loop.py   the policies alone in PyBullet: training scene, added distractor, removed object
"""
