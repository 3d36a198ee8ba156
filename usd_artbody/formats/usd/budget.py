"""A composition budget: a USD input may compose at most so many prims and layers.

A few kilobytes of USD can ask for millions of prims: a layer whose ten children each reference
a layer whose ten children each reference ... (a *reference bomb*) composes ``10**depth``
prims, and ``Usd.Stage.Open`` spends gigabytes and minutes doing so. :func:`check_budget` counts,
from the layers the folder walk already opened (:func:`usd_artbody.formats.usd.assets.
check_layers`) and before anything composes, how many prims the stage would have: per layer
stack the union of prim specs, each reference, payload, inherit and specialize arc adding the
subtree of its target (counted once per target and memoised, so the count is linear in the
specs however large the total), a variant set its largest variant. The figure is an upper
bound (opinions that land on the same prim are counted apart) and the check stops as soon as it
passes the budget, so a bomb is refused in milliseconds. After composing,
:func:`check_composed` counts the real prims (``Usd.PrimRange``, instance proxies included)
as a second line of defence.

The budget is process-wide (:func:`composition_budget` sets it for a block; the CLI's
``--max-prims N`` and ``--max-layers N`` lift it): :data:`DEFAULT_MAX_PRIMS` prims and
:data:`DEFAULT_MAX_LAYERS` layers by default, far above any articulated body (a human with
its meshes is a few hundred prims) and below what costs more than about a second to compose.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass

from pxr import Sdf, Usd

from usd_artbody.errors import InputError

DEFAULT_MAX_PRIMS = 100_000
"""Prims a USD input may compose by default (about 0.2 GB and 1.5 s to compose)."""

DEFAULT_MAX_LAYERS = 1_000
"""Layers (files, sublayers, referenced layers) a USD input may bring in by default."""

MAX_NAMESPACE_DEPTH = 400
"""The deepest prim nesting counted (deeper input is refused, not walked)."""


class CompositionBudgetError(InputError):
    """A USD input would compose more prims or layers than the budget allows."""


@dataclass(frozen=True)
class CompositionBudget:
    """How much a USD input may compose.

    Attributes
    ----------
    max_prims
        Prims of the composed stage (instance proxies included).
    max_layers
        Layers the stage brings in, the root layer included.
    """

    max_prims: int = DEFAULT_MAX_PRIMS
    max_layers: int = DEFAULT_MAX_LAYERS


_current = CompositionBudget()


def current_budget() -> CompositionBudget:
    """The budget USD inputs are opened under now."""
    return _current


@contextlib.contextmanager
def composition_budget(
    max_prims: int | None = None, max_layers: int | None = None
) -> Iterator[CompositionBudget]:
    """Open USD inputs under a budget inside the block (None keeps the current figure)."""
    global _current
    before = _current
    _current = CompositionBudget(
        before.max_prims if max_prims is None else int(max_prims),
        before.max_layers if max_layers is None else int(max_layers),
    )
    try:
        yield _current
    finally:
        _current = before


def _refusal(what: str, count: str, limit: int, option: str) -> str:
    return (
        f"the stage would compose {count} {what}, over the budget of {limit:,} "
        f"(a reference bomb?); refused without {option} N"
    )


def check_budget(
    root: Sdf.Layer, layers: list[Sdf.Layer], budget: CompositionBudget | None = None
) -> int:
    """Refuse *root* if composing it would pass *budget*; return the prims it would compose.

    *layers* are the layers the folder walk opened (root first), held open by the caller so
    that arcs between them can be followed with ``Sdf.Layer.Find``.

    Raises
    ------
    CompositionBudgetError
        Naming the root layer, the count (``more than N`` when counting stopped early) and
        the option that lifts the budget.
    """
    budget = budget or _current
    source = root.realPath or root.identifier
    if len(layers) > budget.max_layers:
        raise CompositionBudgetError(
            _refusal("layers", f"{len(layers):,}", budget.max_layers, "--max-layers"), source
        )
    counter = _Counter(budget.max_prims, source)
    return counter.subtree(root, Sdf.Path.absoluteRootPath, 0) - 1


class _Counter:
    """Memoised prim counts per (layer stack, prim path)."""

    def __init__(self, limit: int, source: str) -> None:
        self.limit = limit
        self.source = source
        self.memo: dict[tuple[str, Sdf.Path], int] = {}
        self.stacks: dict[str, list[Sdf.Layer]] = {}

    def stack(self, layer: Sdf.Layer) -> list[Sdf.Layer]:
        """*layer* and its sublayers, recursively (each once)."""
        key = layer.identifier
        if key not in self.stacks:
            out: list[Sdf.Layer] = []
            seen: set[str] = set()
            todo = [layer]
            while todo:
                one = todo.pop()
                if one.identifier in seen:
                    continue
                seen.add(one.identifier)
                out.append(one)
                for sub in one.subLayerPaths:
                    found = Sdf.Layer.Find(Sdf.ComputeAssetPathRelativeToLayer(one, sub))
                    if found is not None:
                        todo.append(found)
            self.stacks[key] = out
        return self.stacks[key]

    def subtree(self, layer: Sdf.Layer, path: Sdf.Path, depth: int) -> int:
        """Prims composed at and below *path* of *layer*'s stack (0 when nothing is there)."""
        key = (layer.identifier, path)
        if key in self.memo:
            return self.memo[key]
        if depth > MAX_NAMESPACE_DEPTH:
            raise CompositionBudgetError(
                f"prims nested more than {MAX_NAMESPACE_DEPTH} levels deep (at {path})",
                self.source,
            )
        self.memo[key] = 1  # an arc cycle counts once (composition reports the cycle)
        specs = [s for s in (one.GetPrimAtPath(path) for one in self.stack(layer)) if s]
        if not specs and path != Sdf.Path.absoluteRootPath:
            self.memo[key] = 0
            return 0
        total = 1
        children: dict[str, None] = {}
        for spec in specs:
            children.update(dict.fromkeys(spec.nameChildren.keys()))
            total += self._arcs(layer, spec, depth)
            for variant_set in spec.variantSets.values():
                total += max(
                    (
                        self._variant(layer, v.primSpec, depth)
                        for v in variant_set.variants.values()
                    ),
                    default=0,
                )
            self._check(total)
        for name in children:
            total += self.subtree(layer, path.AppendChild(name), depth + 1)
            self._check(total)
        self.memo[key] = total
        return total

    def _variant(self, layer: Sdf.Layer, spec: Sdf.PrimSpec, depth: int) -> int:
        """Prims a variant adds: its children and its arcs."""
        total = self._arcs(layer, spec, depth)
        for child in spec.nameChildren.values():
            total += self.subtree(layer, child.path, depth + 1)
            self._check(total)
        return total

    def _arcs(self, layer: Sdf.Layer, spec: Sdf.PrimSpec, depth: int) -> int:
        """Prims the composition arcs of *spec* bring below it (their targets' subtrees)."""
        total = 0
        for refs in (spec.referenceList, spec.payloadList):
            for item in refs.GetAddedOrExplicitItems():
                target = layer
                if item.assetPath:
                    found = Sdf.Layer.Find(
                        Sdf.ComputeAssetPathRelativeToLayer(spec.layer, item.assetPath)
                    )
                    if found is None:
                        continue
                    target = found
                prim_path = item.primPath
                if prim_path.isEmpty:
                    if not target.defaultPrim:
                        continue
                    prim_path = Sdf.Path.absoluteRootPath.AppendChild(target.defaultPrim)
                total += max(self.subtree(target, prim_path, depth + 1) - 1, 0)
                self._check(total)
        for paths in (spec.inheritPathList, spec.specializesList):
            for prim_path in paths.GetAddedOrExplicitItems():
                total += max(self.subtree(layer, prim_path, depth + 1) - 1, 0)
                self._check(total)
        return total

    def _check(self, count: int) -> None:
        if count > self.limit:
            raise CompositionBudgetError(
                _refusal("prims", f"more than {self.limit:,}", self.limit, "--max-prims"),
                self.source,
            )


def check_composed(stage: Usd.Stage, budget: CompositionBudget | None = None) -> int:
    """Count the composed stage's prims (instance proxies included); refuse past *budget*."""
    budget = budget or _current
    count = 0
    for _prim in Usd.PrimRange.Stage(stage, Usd.TraverseInstanceProxies()):
        count += 1
        if count > budget.max_prims:
            raise CompositionBudgetError(
                _refusal(
                    "prims", f"more than {budget.max_prims:,}", budget.max_prims, "--max-prims"
                ),
                stage.GetRootLayer().realPath or stage.GetRootLayer().identifier,
            )
    return count
