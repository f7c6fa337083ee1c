"""The two simulators of one task: the Pymunk physics world and the kinematic model."""
