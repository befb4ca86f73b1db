"""Geometry: built-in and file meshes, normals (the lecture's rules), and every object merged into one world-space triangle list."""
