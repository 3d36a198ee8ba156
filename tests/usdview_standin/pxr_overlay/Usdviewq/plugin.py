"""Stand-in for usdview's ``pxr/usdImaging/usdviewq/plugin.py``: the plugin contract.

Written from usdview's plugin API as usdview uses it: ``PluginContainer`` (a Tf type, so
``plugInfo.json`` can name it as a base), ``PluginRegistry.registerCommandPlugin`` (a second
registration of a name raises ``DuplicateCommandPlugin``), ``CommandPlugin.run()`` calling
``callback(usdviewApi)`` with exactly one argument, ``PluginUIBuilder.findOrCreateMenu`` and
``PluginMenu.addItem/findOrCreateSubmenu/addSeparator``, and :func:`loadPlugins`, which does what
usdview does at start-up: ``Plug.Registry.GetAllDerivedTypes`` of the container type, plugins
sorted by name and ``Load()``-ed, containers instantiated sorted by type name (a type whose
``pythonClass`` is None skipped with a warning), every ``registerPlugins`` then every
``configureView``. Menus are plain objects standing for Qt's (no Qt here).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any

from pxr import Plug, Tf


class DuplicateCommandPlugin(Exception):
    """A command plugin name registered twice."""

    def __init__(self, name: str) -> None:
        super().__init__(f"A command plugin with the name '{name}' has already been registered.")
        self.name = name


class DeferredImport:
    """A module imported when one of its callables is first called (usdview's)."""

    def __init__(self, moduleName: str, packageName: str | None = None) -> None:
        self._moduleName = moduleName
        self._packageName = packageName
        self._module: Any = None

    def __getattr__(self, attr: str) -> Callable[..., Any]:
        def f(*args: Any, **kwargs: Any) -> Any:
            if self._module is None:
                try:
                    self._module = importlib.import_module(
                        self._moduleName, package=self._packageName
                    )
                except ImportError:
                    raise ImportError(
                        f"Failed deferred import: module '{self._moduleName}' not found."
                    ) from None
            try:
                moduleFunction = getattr(self._module, attr)
            except AttributeError:
                raise ImportError(
                    f"Failed deferred import: callable object  '{attr}' from module "
                    f"'{self._moduleName}' not found"
                ) from None
            return moduleFunction(*args, **kwargs)

        return f


class PluginContainer:
    """Base of plugin containers; usdview calls the two methods below."""

    def deferredImport(self, moduleName: str) -> DeferredImport:
        """A :class:`DeferredImport` of *moduleName* (relative to the container's module)."""
        return DeferredImport(moduleName, self.__module__)

    def registerPlugins(self, plugRegistry: PluginRegistry, plugCtx: Any) -> None:
        raise NotImplementedError

    def configureView(self, plugRegistry: PluginRegistry, plugUIBuilder: PluginUIBuilder) -> None:
        raise NotImplementedError


Tf.Type.Define(PluginContainer)


class CommandPlugin:
    """A command registered by a plugin."""

    def __init__(
        self,
        name: str,
        displayName: str,
        callback: Callable[[Any], None],
        description: str,
        usdviewApi: Any,
    ) -> None:
        self._name = name
        self._displayName = displayName
        self._callback = callback
        self._description = description
        self._usdviewApi = usdviewApi

    @property
    def name(self) -> str:
        return self._name

    @property
    def displayName(self) -> str:
        return self._displayName

    @property
    def description(self) -> str:
        return self._description

    def run(self) -> None:
        self._callback(self._usdviewApi)


class PluginRegistry:
    """The registry handed to ``registerPlugins`` and ``configureView``."""

    def __init__(self, usdviewApi: Any) -> None:
        self._usdviewApi = usdviewApi
        self._commandPlugins: dict[str, CommandPlugin] = {}

    def registerCommandPlugin(
        self, name: str, displayName: str, callback: Callable[[Any], None], description: str = ""
    ) -> CommandPlugin:
        if name in self._commandPlugins:
            raise DuplicateCommandPlugin(name)
        plugin = CommandPlugin(name, displayName, callback, description, self._usdviewApi)
        self._commandPlugins[name] = plugin
        return plugin

    def getCommandPlugin(self, name: str) -> CommandPlugin | None:
        return self._commandPlugins.get(name)


class QAction:
    """Stands for a Qt menu action."""

    def __init__(self, text: str, slot: Callable[[], None]) -> None:
        self._text, self._slot = text, slot
        self.toolTip = ""
        self.shortcut = None

    def text(self) -> str:
        return self._text

    def setToolTip(self, text: str) -> None:
        self.toolTip = text

    def setShortcut(self, shortcut: Any) -> None:
        self.shortcut = shortcut

    def trigger(self) -> None:
        self._slot()


class QMenu:
    """Stands for a Qt menu: an ordered list of actions, submenus and separators."""

    def __init__(self, title: str) -> None:
        self._title = title
        self.entries: list[tuple[str, Any]] = []  # ("action", QAction) | ("menu", QMenu) | ...

    def title(self) -> str:
        return self._title

    def addAction(self, text: str, slot: Callable[[], None]) -> QAction:
        action = QAction(text, slot)
        self.entries.append(("action", action))
        return action

    def addMenu(self, title: str) -> QMenu:
        menu = QMenu(title)
        self.entries.append(("menu", menu))
        return menu

    def addSeparator(self) -> None:
        self.entries.append(("separator", None))

    def setToolTipsVisible(self, visible: bool) -> None:
        pass


class QMenuBar(QMenu):
    pass


class MainWindow:
    """Stands for usdview's main window: a menu bar with File, Edit, Window."""

    def __init__(self) -> None:
        self._menuBar = QMenuBar("")
        for name in ("File", "Edit", "Window"):
            self._menuBar.addMenu(name)

    def menuBar(self) -> QMenuBar:
        return self._menuBar


class PluginMenu:
    """A menu plugins add items to."""

    def __init__(self, qMenu: QMenu) -> None:
        self._qMenu = qMenu
        self._submenus: dict[str, PluginMenu] = {}

    def addItem(self, commandPlugin: CommandPlugin, shortcut: Any = None) -> QAction:
        action = self._qMenu.addAction(commandPlugin.displayName, lambda: commandPlugin.run())
        action.setToolTip(commandPlugin.description)
        if shortcut is not None:
            action.setShortcut(shortcut)
        return action

    def findOrCreateSubmenu(self, menuName: str) -> PluginMenu:
        if menuName in self._submenus:
            return self._submenus[menuName]
        sub = self._qMenu.addMenu(menuName)
        sub.setToolTipsVisible(True)
        menu = PluginMenu(sub)
        self._submenus[menuName] = menu
        return menu

    def addSeparator(self) -> None:
        self._qMenu.addSeparator()


class PluginUIBuilder:
    """Hands plugins the main window's menus."""

    def __init__(self, mainWindow: MainWindow) -> None:
        self._mainWindow = mainWindow
        self._menus: dict[str, PluginMenu] = {}

    def findOrCreateMenu(self, menuName: str) -> PluginMenu:
        if menuName in self._menus:
            return self._menus[menuName]
        bar = self._mainWindow.menuBar()
        existing = [m for kind, m in bar.entries if kind == "menu" and m.title() == menuName]
        qMenu = existing[0] if existing else bar.addMenu(menuName)
        qMenu.setToolTipsVisible(True)
        menu = PluginMenu(qMenu)
        self._menus[menuName] = menu
        return menu


PluginContainerTfType = Tf.Type.FindByName("pxr.Usdviewq.plugin.PluginContainer")


def loadPlugins(usdviewApi: Any, mainWindow: MainWindow) -> PluginRegistry | None:
    """What usdview does at start-up (its ``loadPlugins``); None when no plugin loads."""
    containerTypes = Plug.Registry.GetAllDerivedTypes(PluginContainerTfType)
    plugins: dict[Any, list[Any]] = {}
    for containerType in containerTypes:
        plugin = Plug.Registry().GetPluginForType(containerType)
        plugins.setdefault(plugin, []).append(containerType)
    allContainers = []
    for plugin in sorted(plugins, key=lambda p: p.name):
        plugin.Load()
        for containerType in sorted(plugins[plugin], key=lambda t: t.typeName):
            if containerType.pythonClass is None:
                print(
                    f"WARNING: Missing plugin container '{containerType.typeName}' from plugin "
                    f"'{plugin.name}'. Make sure the container is a defined Tf.Type and the "
                    "container's import path matches the path in plugInfo.json.",
                    file=sys.stderr,
                )
                continue
            allContainers.append(containerType.pythonClass())
    if not allContainers:
        return None
    registry = PluginRegistry(usdviewApi)
    for container in allContainers:
        try:
            container.registerPlugins(registry, usdviewApi)
        except DuplicateCommandPlugin as e:
            print(f"WARNING: {e}", file=sys.stderr)
            print("Plugins will not be loaded.", file=sys.stderr)
            return None
    uiBuilder = PluginUIBuilder(mainWindow)
    for container in allContainers:
        container.configureView(registry, uiBuilder)
    return registry
