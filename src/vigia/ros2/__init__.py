"""vigia on a live ROS 2 robot (the ``vigia[ros2]`` extra: rclpy from the package index).

:mod:`vigia.ros2.node` is the supervisor's node (``vigia supervise --ros``): a clock, an
:class:`~vigia.supervisor.Adapter` for a robot running Nav2 and a sink that publishes the
decisions; :mod:`vigia.ros2.robot` is the bench's robot behind the same interfaces (``vigia bench
serve --ros``); :mod:`vigia.ros2.config` the ``[ros]`` settings; :mod:`vigia.ros2.env` brings
rclpy up. Importing this package imports no rclpy; docs/ros.md.
"""
