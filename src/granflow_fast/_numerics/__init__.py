"""Small compiled numerical helpers shared by the physics kernels (root finding)."""
