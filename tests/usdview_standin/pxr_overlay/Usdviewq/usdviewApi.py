"""Stand-in for usdview's ``usdviewApi.py`` and the parts of its data model plugins see."""

from __future__ import annotations

from typing import Any

from pxr import Sdf, Usd

ALL_INSTANCES = -1


class Selection:
    """usdview's prim selection (``dataModel.selection``); the focus prim is the last set."""

    def __init__(self) -> None:
        self._prims: list[Usd.Prim] = []

    def getFocusPrim(self) -> Usd.Prim | None:
        return self._prims[-1] if self._prims else None

    def getPrims(self) -> list[Usd.Prim]:
        return list(self._prims)

    def getPrimPaths(self) -> list[Sdf.Path]:
        return [p.GetPath() for p in self._prims]

    def setPrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self._prims = [prim]

    def addPrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        if prim not in self._prims:
            self._prims.append(prim)

    def removePrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self._prims = [p for p in self._prims if p != prim]

    def clearPrims(self) -> None:
        self._prims = []


class DataModel:
    """usdview's root data model: the stage, the current frame, the selection."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.stage = stage
        self.selection = Selection()
        self.currentFrame = (
            Usd.TimeCode(stage.GetStartTimeCode())
            if stage.HasAuthoredTimeCodeRange()
            else Usd.TimeCode.Default()
        )


class UsdviewApi:
    """What a command plugin's callback gets (usdview's ``UsdviewApi``)."""

    def __init__(self, dataModel: DataModel, mainWindow: Any = None, configDir: str = "") -> None:
        self._dataModel = dataModel
        self._mainWindow = mainWindow
        self._configDir = configDir
        self.status: list[str] = []  # what PrintStatus showed, for tests
        self.gui_updates = 0

    @property
    def dataModel(self) -> DataModel:
        return self._dataModel

    @property
    def stage(self) -> Usd.Stage:
        return self._dataModel.stage

    @property
    def frame(self) -> Usd.TimeCode:
        return self._dataModel.currentFrame

    @property
    def prim(self) -> Usd.Prim | None:
        return self._dataModel.selection.getFocusPrim()

    @property
    def selectedPoint(self):
        return None

    @property
    def selectedPrims(self) -> list[Usd.Prim]:
        return self._dataModel.selection.getPrims()

    @property
    def selectedPaths(self) -> list[Sdf.Path]:
        return self._dataModel.selection.getPrimPaths()

    @property
    def selectedInstances(self) -> dict:
        return {}

    @property
    def spec(self):
        return None

    @property
    def layer(self):
        return None

    @property
    def cameraPrim(self):
        return None

    @property
    def currentGfCamera(self):
        return None

    @property
    def viewportSize(self) -> tuple[int, int]:
        return (0, 0)

    @property
    def configDir(self) -> str:
        return self._configDir

    @property
    def stageIdentifier(self) -> str:
        return self.stage.GetRootLayer().identifier

    @property
    def qMainWindow(self) -> Any:
        return self._mainWindow

    @property
    def viewerMode(self) -> bool:
        return False

    @property
    def property(self):
        return None

    def ComputeModelsFromSelection(self) -> list[Usd.Prim]:
        return [p for p in self.selectedPrims if p.IsModel()]

    def ComputeSelectedPrimsOfType(self, schemaType) -> list[Usd.Prim]:
        return [p for p in self.selectedPrims if p.IsA(schemaType)]

    def UpdateGUI(self) -> None:
        self.gui_updates += 1

    def PrintStatus(self, msg: str) -> None:
        self.status.append(msg)

    def GetSettings(self) -> dict:
        return {}

    def ClearPrimSelection(self) -> None:
        self._dataModel.selection.clearPrims()

    def AddPrimToSelection(self, prim: Usd.Prim) -> None:
        self._dataModel.selection.addPrim(prim)

    def GrabWindowShot(self):
        return None

    def GrabViewportShot(self):
        return None

    def UpdateViewport(self) -> None:
        pass
