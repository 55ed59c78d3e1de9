# yolov8_msgs (the OpenPodcar2 fork of yolov8_ros); the fork added velocity and trajectory to upstream's fields
int32 class_id
string class_name
float64 score
string id
BoundingBox2D bbox
BoundingBox3D bbox3d
geometry_msgs/Twist velocity
geometry_msgs/Pose trajectory
Mask mask
KeyPoint2DArray keypoints
KeyPoint3DArray keypoints3d
