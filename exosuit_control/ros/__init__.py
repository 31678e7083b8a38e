"""ROS plumbing: the wire codec, message conversions, QoS, parameter tables and the nodes."""
