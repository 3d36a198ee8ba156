"""The ``export-physics`` command: the body as a UsdPhysics articulation in its own file
(read-only on the body's stage: nothing to undo)."""

from __future__ import annotations

from usd_artbody.commands.registry import Param, Result, command
from usd_artbody.physics import COLLISION_CHOICES, PhysicsOptions, export_physics


@command(
    "export-physics",
    "write the body as a UsdPhysics articulation (rigid bodies, colliders, limited joints)",
    [
        Param(
            "output",
            "path",
            "the physics stage to write (.usda/.usdc)",
            required=True,
            short="-o",
            metavar="OUT.usda",
        ),
        Param(
            "density",
            "float",
            "density of the bound meshes, kg/m³ (default: water, 1000)",
            default=1000.0,
        ),
        Param(
            "collision",
            "choice",
            "collider approximation of the bound meshes, or off",
            default="convexHull",
            choices=COLLISION_CHOICES,
        ),
        Param(
            "stacked_joints",
            "bool",
            "one revolute/prismatic joint per DOF (for MuJoCo, which welds D6/ball joints)",
        ),
        Param("drives", "bool", "PhysicsDriveAPI targets following the keyed motion"),
    ],
    group="Export",
    edits=False,
)
def export_physics_command(ctx, output, density, collision, stacked_joints, drives) -> Result:
    report = export_physics(
        ctx.stage,
        output,
        PhysicsOptions(
            density=density,
            collision=collision,
            stacked_joints=stacked_joints,
            drives=drives,
            body_path=None if ctx.body_path is None else str(ctx.body_path),
        ),
    )
    notes = f"; {len(report.warnings)} warning(s)" if report.warnings else ""
    return Result(
        f"exported {len(report.bodies)} rigid bodies, {len(report.joints)} joints, "
        f"{report.total_mass:.3g} kg{notes} to {output}",
        report.to_dict(),
    )
