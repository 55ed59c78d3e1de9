# vision_msgs/msg/Detection3DArray (vision_msgs 4.x, ROS 2 Humble and later)
std_msgs/Header header
Detection3D[] detections
