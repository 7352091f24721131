"""Cache entries whose callbacks do not keep their system alive."""

import weakref

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer


def WeakValueProducer(allocate, calc_method) -> ValueProducer:
    """A ValueProducer for ``DeclareCacheEntry`` that holds the system's
    ``calc_method`` (a bound method) by weak reference.

    The C++ cache entry owns its ValueProducer's Python callables; a bound
    method among them refers back to the system, a cycle that Python's
    collector cannot see through, so the system (and, in pa10fk, its plant)
    would never be freed. The newest Drake (1.58, not 1.51) frees a Python
    system once nothing refers to it; this keeps that possible. ``allocate``
    must not refer to the system either, and the system must not keep the
    CacheEntry that DeclareCacheEntry returns (it keeps the system alive):
    keep its ``cache_index()``. The system outlives every Context that
    evaluates the entry, so the weak reference is alive whenever called.
    """
    method = weakref.WeakMethod(calc_method)
    return ValueProducer(
        allocate=allocate,
        calc=lambda context, value: method()(context, value))


def PlantContextAllocator(plant, wrap):
    """An ``allocate`` for a cache entry holding ``wrap(plant Context)``
    that refers to ``plant`` weakly. A plant shared from a Pa10Model may be
    a subsystem of the same diagram (the dynamic arm steps it); a strong
    reference from a C++-owned callable would then keep the whole diagram
    alive. The system keeps its plant, so the plant outlives the entry."""
    plant_ref = weakref.ref(plant)
    return lambda: AbstractValue.Make(wrap(plant_ref().CreateDefaultContext()))


def DeclarePlantContextScratch(system, plant, description):
    """Declares on ``system`` a cache entry that only holds a plant Context
    of ``plant`` (allocated per system Context, never recomputed: the
    system sets its positions before each use) and returns its index;
    ``ScratchPlantContext(system, index, context)`` gets it. Neither the
    entry nor its callables refer to ``system`` or (strongly) to ``plant``
    (see WeakValueProducer and PlantContextAllocator)."""
    return system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(
            allocate=PlantContextAllocator(plant, lambda c: [c]),
            calc=lambda context, value: None),
        prerequisites_of_calc={system.nothing_ticket()}).cache_index()


def ScratchPlantContext(system, index, context):
    """The plant Context of DeclarePlantContextScratch's entry ``index``."""
    return system.get_cache_entry(index).Eval(context)[0]
