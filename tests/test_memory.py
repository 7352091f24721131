"""What a diagram leaves behind once it is dropped: on Drake releases that
free Python systems (the newest, 1.58), nothing of ours; on 1.51 pydrake
itself keeps every Python system, and the bound is for the figure
docs/components.md gives (Memory: 1.26 MB per default diagram)."""

import gc
import subprocess
import sys
import textwrap
import weakref

import pytest

from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

from pa10drake.scenario import DynamicArm, JointLimits, LoadScenario
from pa10drake.station import MakeRmrcDiagram


def _pydrake_frees_python_systems() -> bool:
    class Trivial(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("y", 1, self._calc)

        def _calc(self, context, output):
            output.SetAtIndex(0, 0.0)

    system = Trivial()
    alive = weakref.ref(system)
    del system
    gc.collect()
    return alive() is None


FREES = _pydrake_frees_python_systems()

GROWTH = textwrap.dedent("""
    import gc, sys
    from pydrake.systems.analysis import Simulator
    from pa10drake.station import MakeRmrcDiagram

    def resident_kb():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 1024

    def build_and_run():
        Simulator(MakeRmrcDiagram()).AdvanceTo(0.01)

    count = int(sys.argv[1])
    for _ in range(20):  # the first builds fill caches that stay
        build_and_run()
    gc.collect()
    before = resident_kb()
    for _ in range(count):
        build_and_run()
    gc.collect()
    print((resident_kb() - before) / count)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"),
                    reason="reads /proc/self/statm")
def test_resident_memory_per_default_diagram():
    # A fresh process, so nothing else the suite did moves the figure.
    # Drake 1.51 keeps every Python system, so there the whole default
    # diagram stays (with its SceneGraph and collision guard: 1.26 MB).
    count, bound_kb = (1000, 50.0) if FREES else (100, 2000.0)
    result = subprocess.run(
        [sys.executable, "-c", GROWTH, str(count)],
        capture_output=True, text=True, check=True)
    per_diagram_kb = float(result.stdout.split()[-1])
    print(f"\n  {per_diagram_kb:.1f} kB resident per default diagram built "
          f"and simulated, over {count}")
    assert per_diagram_kb <= bound_kb


SCENARIOS = {
    "simulation": "diagrams/simulation.yaml",
    "dynamic arm, jinv with joint limits": "diagrams/simulation.yaml",
    "elbow swivel": "diagrams/elbow_swing.yaml",
    # Every system sharing the dynamic arm's plant, which is itself in the
    # diagram: pa10fk, the elbow task and the display.
    "dynamic arm, elbow swivel, display": "diagrams/elbow_swing.yaml",
}


@pytest.mark.skipif(not FREES, reason="this pydrake keeps every Python "
                    "system alive (Drake 1.51)")
@pytest.mark.parametrize("case", SCENARIOS)
def test_every_subsystem_is_freed_with_its_diagram(case):
    scenario = LoadScenario(SCENARIOS[case])
    if case.startswith("dynamic"):
        scenario.arm = DynamicArm()
        scenario.jinv.joint_limits = JointLimits()
    meshcat = Meshcat() if case.endswith("display") else None
    diagram = MakeRmrcDiagram(scenario, meshcat)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.01)
    alive = {system.get_name(): weakref.ref(system)
             for system in diagram.GetSystems()}
    assert len(alive) >= 10
    del diagram, simulator
    gc.collect()
    kept = [name for name, ref in alive.items() if ref() is not None]
    assert not kept, f"still alive after the diagram was dropped: {kept}"
