"""The classifier's label sets, in the order of its outputs (no torch, for data and workers)."""

from __future__ import annotations

from scancloud.scene import ObjectMaterial, ShapeClass

SHAPES: tuple[ShapeClass, ...] = (
    ShapeClass.NONE,
    ShapeClass.SPHERE,
    ShapeClass.PIPE,
    ShapeClass.T,
    ShapeClass.L,
    ShapeClass.X,
    ShapeClass.BOX,
)
"""Shape classes in the order of the shape head's outputs."""
MATERIALS: tuple[ObjectMaterial, ...] = (
    ObjectMaterial.PEC,
    ObjectMaterial.PVC,
    ObjectMaterial.WATER,
    ObjectMaterial.CONCRETE,
    ObjectMaterial.AIR,
)
"""Materials in the order of the material head's outputs."""
