"""The world simulator: pybullet bodies, cameras, clock, positioning and ground truth."""
