"""Simulated worlds: Maze2d (gymnasium-robotics PointMaze) and, later, PushT."""
