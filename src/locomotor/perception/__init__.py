"""Perception for sudden obstacles: a topological map of the depth point cloud.

- :mod:`locomotor.perception.gng`: the dynamic-density growing neural gas (the attention
  model of the neuromusculoskeletal quadruped paper, section III-A): nodes grow over the
  point cloud, denser inside an attended sphere.
- :mod:`locomotor.perception.affordance`: per-node normals (eq. 3), the non-homogeneous
  nodes, the attention centre, radius and density (eq. 4), an obstacle box and safe
  footholds (section III-B).

docs/perception.md gives the equations with our reading of them.
"""
