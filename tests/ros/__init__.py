"""Tests of the ROS 2 node (extra ``ros``): real rclpy, real DDS traffic on localhost."""
