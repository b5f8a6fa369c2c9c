"""Simulated worlds: Maze2d (gymnasium-robotics PointMaze) and PushT (gym-pusht, a batched pymunk model)."""
