"""The Franka Emika Panda: datasheet limits and the Drake model description shared by the sim plant and
the controller's kinematics."""
