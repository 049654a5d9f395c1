"""ROS glue: QoS profiles, message conversions, the shared node main()."""
