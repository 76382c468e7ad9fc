"""File formats at the boundary: YAML with line numbers, plan/frames JSON, BVH, glTF, X3D."""
