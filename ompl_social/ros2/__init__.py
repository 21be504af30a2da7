"""ROS 2 integration: a node publishing groups, social costs and plans, and MCAP recording.

:mod:`~ompl_social.ros2.messages` (scene -> message dicts), :mod:`~ompl_social.ros2.mcap`
(recording, ``mcap`` + ``mcap-ros2-support``) and :mod:`~ompl_social.ros2.config` need no
ROS installation; :mod:`~ompl_social.ros2.node` needs rclpy and the message packages (the
``ros2`` extra). See docs/ros2.md.
"""
