# vision_msgs/msg/Detection3D (vision_msgs 4.x: `id` is the tracking id; no source_cloud)
std_msgs/Header header
ObjectHypothesisWithPose[] results
BoundingBox3D bbox
string id
