"""Wheel-loader plants for ruledsl: shared components, machine descriptions, and two plants.

``plants.lumped`` (a lumped model integrated with scipy) and ``plants.planar`` (a 2-D pymunk model
that digs a granular pile) both offer the contract in ``plants.contract``.  They are registered in
the entry-point group ``ruledsl.plants`` as ``lumped`` and ``planar``.
"""
