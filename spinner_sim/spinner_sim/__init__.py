"""spinner_sim: the paper's wave-interaction model of capillary spinners (ROS-free core)."""
