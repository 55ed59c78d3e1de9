"""vehicle_io: the ChickenSpeedModulator, a ROS 2 node between nav2 and a vehicle's motor driver.

It decides with :class:`chicken_traffic.ChickenController` (no second copy of the game logic)
and talks ROS 2 over Cyclone DDS without a ROS install (or over rclpy inside one). Modules:
``messages`` (ROS 2 types as DDS IDL) and ``schemas`` (their ``.msg`` definitions), ``config``,
``tracking``, ``modulation`` (the one place a command is changed), ``envelope`` (the safety
envelope on the pod), ``core`` (state and decisions), ``outputs``, ``node``, the transports
``transport_cyclone`` and ``transport_rclpy``, ``recording`` (MCAP) and ``replay``; ``peer`` is a plain DDS participant for tests and benchmarks.
Nothing heavy is imported here.
"""
