"""Seed 000 (issue 18): gaze prediction from the operator's view and gaze-cropped imitation.

ROS-free (numpy, torch, OpenCV; bags read with rosbags through bag.schema):

- metrics.py  saliency metrics of the seed's Table I (AUC-Judd, CC, NSS, SIM, KL) on maps
- mdn.py      the gaze MDN (conv -> spatial softmax -> 2 FC -> 2-component bivariate Gaussian
              mixture over image coordinates), its likelihood and density maps, and the
              regression-MLP baseline with the same trunk
- modelfile.py  npz + JSON model files (no pickle) for the torch networks
- data.py     (image, gaze point on the image) pairs streamed from bags with /operator/view
- train_mdn.py  the driver: train on op1 / op2, Table I on op3 / op4
"""
