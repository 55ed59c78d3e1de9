# vision_msgs/msg/ObjectHypothesisWithPose (vision_msgs 4.x)
ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose
