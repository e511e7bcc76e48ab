"""Learned intent estimators in torch (issue 17), ROS-free: the thesis' LSTM heat map (seed 001,
`inputs`, `heatmap`, `heatmap_train`, `heatmap_estimator`) and the message-level estimator
interface the node plugs
(`api`)."""
