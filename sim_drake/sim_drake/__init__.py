"""Headless Drake simulation of N Husarion ROSbots behind the real GP2 ROS 2 topics.

The pure-Drake parts (``rosbot``, ``controller``, ``plant``, ``odometry``, ``diagram``) import no
ROS module and can be tested alone; ``node`` is the thin rclpy layer on top.
"""
