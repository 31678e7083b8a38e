"""The graph's rclpy nodes, one per module, each with its own ``main()``."""
