"""Pure control: the assistance laws, estimators, the cable drive, the motor guard, the safety
gates and the nodes' decisions (no ROS)."""
