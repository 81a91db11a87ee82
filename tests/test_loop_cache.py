"""decoupled.engines.LoopCache: simulate() compiles a loop once per set of numbers."""

import dataclasses

import pytest

from decoupled.controllers import build_controller
from decoupled.engines import LOOP_CACHE, LoopCache, run_loop
from decoupled.errors import InputError
from decoupled.loop import JointLoop
from decoupled.scenarios import arm
from decoupled.simulation import default_simulator_config, simulate
from decoupled.systems.bang_bang import BangBangProfile

PAPER = arm("2r")
SHORT = BangBangProfile(0.0, 1.0, 0.3)


def numbers(result):
    return (result.ise, result.joule, result.max_torque, result.final_error, result.steps,
            result.derivative_evaluations)


@pytest.mark.parametrize("controller", ["lead", "mrac", "twisting"])
def test_a_cached_loop_gives_a_fresh_loops_numbers_bitwise(controller):
    kwargs = dict(controller=PAPER.controller(controller), plant_inertia=0.5,
                  design_inertia=0.4, profile=SHORT, friction=PAPER.friction)
    LOOP_CACHE.clear()
    fresh = simulate(**kwargs, record=True)
    misses = LOOP_CACHE.misses
    again = simulate(**kwargs, record=True)
    assert LOOP_CACHE.misses == misses and LOOP_CACHE.hits >= 1
    assert numbers(again) == numbers(fresh)
    assert (again.trace.control == fresh.trace.control).all()
    # Without recording: another compiled copy of the same loop, the same numbers.
    assert numbers(simulate(**kwargs)) == numbers(fresh)
    assert LOOP_CACHE.misses == misses


def test_other_numbers_are_another_loop():
    LOOP_CACHE.clear()
    base = dict(controller=PAPER.lqr, plant_inertia=0.5, profile=SHORT)
    one = simulate(**base)
    other = simulate(**dict(base, plant_inertia=0.6))
    changed_gain = simulate(**dict(base, controller=dataclasses.replace(PAPER.lqr, r=2e-4)))
    assert LOOP_CACHE.misses == 3 and len(LOOP_CACHE) == 3
    assert one.ise != other.ise and one.ise != changed_gain.ise
    assert numbers(simulate(**base)) == numbers(one)


def test_the_diagram_engine_builds_a_fresh_loop_each_time():
    LOOP_CACHE.clear()
    kwargs = dict(controller=PAPER.lqr, plant_inertia=0.5, profile=SHORT, engine="diagram")
    assert numbers(simulate(**kwargs)) == numbers(simulate(**kwargs))
    assert len(LOOP_CACHE) == 0


def test_least_recently_used_entries_go_first():
    cache = LoopCache(size=2)
    built = []

    def build(name):
        return lambda: built.append(name) or (name, f"loop {name}")

    cache.get("a", build("a"))
    cache.get("b", build("b"))
    cache.get("a", build("a"))          # a is now the most recent
    cache.get("c", build("c"))          # evicts b
    assert cache.get("a", build("a")).loop == "loop a"
    cache.get("b", build("b"))
    assert built == ["a", "b", "c", "b"] and len(cache) == 2


def test_unhashable_keys_are_built_and_not_kept():
    cache = LoopCache()
    entry = cache.get(("lqr", [1.0]), lambda: ("system", "loop"))
    assert entry.system == "system" and len(cache) == 0 and cache.misses == 1


def test_size_zero_keeps_nothing_and_negative_is_refused():
    cache = LoopCache(size=0)
    cache.get("a", lambda: ("s", "l"))
    assert len(cache) == 0
    with pytest.raises(InputError, match="cache size must be >= 0, got -1"):
        LoopCache(size=-1)


def test_a_compiled_loop_made_for_another_record_flag_is_refused():
    loop = JointLoop(build_controller(PAPER.lqr, 0.4), plant_inertia=0.4, profile=SHORT)
    entry = LoopCache().get("k", lambda: (None, loop))
    with pytest.raises(InputError, match="made with record=False, the run asks for "
                                         "record=True"):
        run_loop(loop, duration=SHORT.t_f, config=default_simulator_config(), record=True,
                 compiled=entry.compiled(False))
    # Both copies share one flattening.
    assert entry.compiled(True).flat is entry.compiled(False).flat
