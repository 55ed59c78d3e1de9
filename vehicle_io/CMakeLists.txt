# colcon build --packages-select vehicle_io: installs the launch file and pod.yaml into share/vehicle_io
# (the launch file finds pod.yaml beside its own directory, in the source tree and installed alike).
cmake_minimum_required(VERSION 3.8)
project(vehicle_io NONE)
find_package(ament_cmake REQUIRED)
install(DIRECTORY launch msg DESTINATION share/${PROJECT_NAME})
install(FILES pod.yaml DESTINATION share/${PROJECT_NAME})
ament_package()
