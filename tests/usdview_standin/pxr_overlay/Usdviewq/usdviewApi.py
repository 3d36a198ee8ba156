"""Stand-in for usdview's ``usdviewApi.py`` and the parts of its data model plugins see.

Followed from OpenUSD's ``pxr/usdImaging/usdviewq/`` (24.x-25.x):

- the selection is ``selectionDataModel.SelectionDataModel``: an ordered set of paths whose
  **first** path is the focus prim (``getFocusPrimPath`` is ``getPrimPaths()[0]``); it is never
  empty (when a change leaves it empty the pseudo-root ``/`` is added back, and it starts as
  ``['/']``); ``addPrim`` of a selected path keeps its place; ``setPrim`` is ``clearPrims`` then
  ``addPrim`` inside ``batchPrimChanges`` (so it gives ``[prim]``, where ``clearPrims`` then
  ``addPrim`` unbatched gives ``['/', prim]``); reading the selection inside a batch raises
  RuntimeError; ``getPrims`` gives ``stage.GetPrimAtPath`` of each path (invalid prims for
  paths no longer on the stage until ``removeUnpopulatedPrims`` runs);
- the data model listens to ``Usd.Notice.ObjectsChanged`` on its stage and, on a prim resync,
  prunes the selection (``removeUnpopulatedPrims``), as usdview's app controller does;
- ``currentFrame`` is never ``Usd.TimeCode.Default()``: ``appController._UpdateTimeSamples``
  sets it to the first frame of the stage's authored time range (clamped into the range) and to
  ``Usd.TimeCode(0.0)`` on a stage without one. The range is read when the stage opens, not
  after edits.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from pxr import Sdf, Tf, Usd

ALL_INSTANCES = -1


class Blocker:
    """A context manager that blocks a body of code; *exitCallback* runs when the last nested
    block exits (usdview's ``selectionDataModel.Blocker``)."""

    def __init__(self, exitCallback: Callable[[], None] = lambda: None) -> None:
        self._count = 0
        self._exitCallback = exitCallback

    def __enter__(self) -> None:
        self._count += 1

    def __exit__(self, *args: Any) -> None:
        self._count -= 1
        if not self.blocked():
            self._exitCallback()

    def blocked(self) -> bool:
        return self._count > 0


class Selection:
    """usdview's ``SelectionDataModel`` (prims only): ``dataModel.selection``."""

    def __init__(self, rootDataModel: DataModel) -> None:
        self._rootDataModel = rootDataModel
        self.batchPrimChanges = Blocker(exitCallback=self._primSelectionChanged)
        # path -> ALL_INSTANCES or a set of instance ids, in selection order
        self._selection: OrderedDict[Sdf.Path, Any] = OrderedDict()
        self._selection[Sdf.Path.absoluteRootPath] = ALL_INSTANCES
        self.changes = 0  # signalPrimSelectionChanged emissions, for tests

    # -- internal -------------------------------------------------------------------------------
    def _primSelectionChanged(self, emitSelChangedSignal: bool = True) -> None:
        if self.batchPrimChanges.blocked():
            return
        if not self._selection:  # never empty: the pseudo-root comes back
            self._selection[Sdf.Path.absoluteRootPath] = ALL_INSTANCES
        if emitSelChangedSignal:
            self.changes += 1

    def _requireNotBatchingPrims(self) -> None:
        if self.batchPrimChanges.blocked():
            raise RuntimeError("Cannot get prim selection state while batching changes.")

    @staticmethod
    def _ensureValidPrimPath(path: Any) -> Sdf.Path:
        sdfPath = Sdf.Path(str(path))
        if not sdfPath.IsAbsoluteRootOrPrimPath():
            raise ValueError(f"Path must be a prim path, got: {sdfPath!r}")
        return sdfPath

    # -- prim path operations -------------------------------------------------------------------
    def clearPrims(self) -> None:
        self._selection.clear()
        self._primSelectionChanged()

    def addPrimPath(self, path: Any, instance: int = ALL_INSTANCES) -> None:
        path = self._ensureValidPrimPath(path)
        if instance == ALL_INSTANCES:
            self._selection[path] = ALL_INSTANCES  # an existing key keeps its place
        else:
            current = self._selection.get(path)
            if not isinstance(current, set):
                current = self._selection[path] = set()
            current.add(instance)
        self._primSelectionChanged()

    def removePrimPath(self, path: Any, instance: int = ALL_INSTANCES) -> None:
        path = self._ensureValidPrimPath(path)
        if path in self._selection:
            current = self._selection[path]
            if instance == ALL_INSTANCES or current == ALL_INSTANCES:
                del self._selection[path]
            else:
                current.discard(instance)
                if not current:
                    del self._selection[path]
        self._primSelectionChanged()

    def togglePrimPath(self, path: Any, instance: int = ALL_INSTANCES) -> None:
        path = self._ensureValidPrimPath(path)
        if path in self._selection and instance == ALL_INSTANCES:
            del self._selection[path]
            self._primSelectionChanged()
        else:
            self.addPrimPath(path, instance)

    def setPrimPath(self, path: Any, instance: int = ALL_INSTANCES) -> None:
        with self.batchPrimChanges:
            self.clearPrims()
            self.addPrimPath(path, instance)

    def switchToPrimPath(self, path: Any, instance: int = ALL_INSTANCES) -> None:
        self.setPrimPath(path, instance)

    def getFocusPrimPath(self) -> Sdf.Path:
        self._requireNotBatchingPrims()
        return next(iter(self._selection))

    def getPrimPaths(self) -> list[Sdf.Path]:
        self._requireNotBatchingPrims()
        return list(self._selection)

    def getPrimPathInstances(self) -> OrderedDict[Sdf.Path, Any]:
        self._requireNotBatchingPrims()
        return OrderedDict(
            (p, set(i) if isinstance(i, set) else i) for p, i in self._selection.items()
        )

    # -- prim operations (by the prims' paths) --------------------------------------------------
    def addPrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self.addPrimPath(prim.GetPath(), instance)

    def removePrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self.removePrimPath(prim.GetPath(), instance)

    def togglePrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self.togglePrimPath(prim.GetPath(), instance)

    def setPrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self.setPrimPath(prim.GetPath(), instance)

    def switchToPrim(self, prim: Usd.Prim, instance: int = ALL_INSTANCES) -> None:
        self.switchToPrimPath(prim.GetPath(), instance)

    def getFocusPrim(self) -> Usd.Prim:
        return self._rootDataModel.stage.GetPrimAtPath(self.getFocusPrimPath())

    def getPrims(self) -> list[Usd.Prim]:
        stage = self._rootDataModel.stage
        return [stage.GetPrimAtPath(p) for p in self.getPrimPaths()]

    def getPrimInstances(self) -> OrderedDict[Usd.Prim, Any]:
        stage = self._rootDataModel.stage
        return OrderedDict(
            (stage.GetPrimAtPath(p), i) for p, i in self.getPrimPathInstances().items()
        )

    def removeUnpopulatedPrims(self) -> None:
        """Drop the paths with no prim on the stage (no signal: a synchronisation)."""
        stage = self._rootDataModel.stage
        for path in [p for p in self._selection if not stage.GetPrimAtPath(p)]:
            del self._selection[path]
        self._primSelectionChanged(emitSelChangedSignal=False)


def initial_frame(stage: Usd.Stage) -> Usd.TimeCode:
    """usdview's current frame when it opens *stage* (``_reloadFixedUI``, ``_UpdateTimeSamples``):
    the start of the authored time range, else ``Usd.TimeCode(0.0)`` -- never Default()."""
    if stage.HasAuthoredTimeCodeRange():
        start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
        if start <= end:
            return Usd.TimeCode(start)
    return Usd.TimeCode(0.0)


class DataModel:
    """usdview's root data model: the stage, the current frame, the selection."""

    def __init__(self, stage: Usd.Stage) -> None:
        self.stage = stage
        self.selection = Selection(self)
        self.currentFrame = initial_frame(stage)
        # The time range usdview plays, read once when the stage opens (None: no playback).
        self.timeRange: tuple[float, float] | None = None
        if stage.HasAuthoredTimeCodeRange() and stage.GetStartTimeCode() <= stage.GetEndTimeCode():
            self.timeRange = (stage.GetStartTimeCode(), stage.GetEndTimeCode())
        self._listener = Tf.Notice.Register(Usd.Notice.ObjectsChanged, self._onPrimsChanged, stage)

    def _onPrimsChanged(self, notice: Usd.Notice.ObjectsChanged, sender: Usd.Stage) -> None:
        if any(p.IsAbsoluteRootOrPrimPath() for p in notice.GetResyncedPaths()):
            self.selection.removeUnpopulatedPrims()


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
    def prim(self) -> Usd.Prim:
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
    def selectedInstances(self) -> OrderedDict[Usd.Prim, Any]:
        return self._dataModel.selection.getPrimInstances()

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
