"""The body as a physics articulation: UsdPhysics export (rigid bodies with mass properties
from their bound meshes, colliders, typed and limited joints) that simulators load."""

from usd_artbody.physics.export import (
    COLLISION_CHOICES,
    PhysicsExportError,
    PhysicsOptions,
    PhysicsReport,
    export_physics,
)

__all__ = [
    "COLLISION_CHOICES",
    "PhysicsExportError",
    "PhysicsOptions",
    "PhysicsReport",
    "export_physics",
]
