"""Stage validation with ``pxr.UsdValidation``: core, UsdGeom, UsdSkel and the other
validators that ship with usd-core, plus the project's own (:mod:`usd_artbody.stage.validators`).

``validate(stage)`` runs every registered validator and returns the errors (and, when asked,
the warnings) as plain records; ``artbody check`` prints them.
"""

from __future__ import annotations

from dataclasses import dataclass

from pxr import Usd, UsdValidation


@dataclass(frozen=True)
class Issue:
    """One validation finding."""

    severity: str
    validator: str
    message: str
    sites: tuple[str, ...]

    def __str__(self) -> str:
        where = f" at {', '.join(self.sites)}" if self.sites else ""
        return f"{self.severity}: {self.validator}: {self.message}{where}"


def _all_validators() -> list:
    from usd_artbody.stage.validators import register

    register()
    return list(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())


def validate(stage: Usd.Stage, include_warnings: bool = False) -> list[Issue]:
    """Run every registered UsdValidation validator on *stage*; return errors (and warnings)."""
    ctx = UsdValidation.ValidationContext(_all_validators())
    out = []
    for err in ctx.Validate(stage):
        sev = err.GetType()
        if (
            sev == UsdValidation.ValidationErrorType.Error
            or sev == UsdValidation.ValidationErrorType.Fatal
        ):
            name = "error"
        elif sev == UsdValidation.ValidationErrorType.Warn:
            if not include_warnings:
                continue
            name = "warning"
        else:
            continue
        sites = tuple(
            str(s.GetPrim().GetPath())
            if s.IsPrim()
            else str(s.GetLayer().identifier if s.GetLayer() else "")
            for s in err.GetSites()
        )
        out.append(Issue(name, str(err.GetName()), err.GetMessage(), sites))
    return out
