# yolov8_msgs (the OpenPodcar2 fork of yolov8_ros): every detection of one image
std_msgs/Header header
Detection[] detections
