"""Rigid transforms and frame conventions, the camera, the scene and its frames."""
