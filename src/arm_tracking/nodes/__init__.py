"""Thin ROS 2 nodes. Each module reads like a table of contents of its job: parameters, topics,
timers and threads, calling the pure logic in the rest of the package for everything else.
"""
