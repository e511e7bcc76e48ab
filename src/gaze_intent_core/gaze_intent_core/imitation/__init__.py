"""Seed 000 (issue 18): gaze prediction from the operator's view and gaze-cropped imitation.

ROS-free (numpy, torch, OpenCV); the drivers that read bags, train and run the world are
gaze_intent_experiments.imitation:

- metrics.py  saliency metrics of the seed's Table I (AUC-Judd, CC, NSS, SIM, KL) on maps
- mdn.py      the gaze MDN (conv -> spatial softmax -> 2 FC -> 2-component bivariate Gaussian
              mixture over image coordinates), its likelihood and density maps, and the
              regression-MLP baseline with the same trunk
- camera.py   the viewer camera (gaze direction <-> pixel, CameraInfo intrinsics) and the
              JPEG codec, shared with the world's renderer (teleop_sim_node.world.view)
- modelfile.py  npz + JSON model files (no pickle) for the torch networks
- policy.py   the gaze-cropped BC policy (two crops around the MDN's gazes + proprioception ->
              TCP velocity and grasp) and the same network on the whole downscaled image
"""
