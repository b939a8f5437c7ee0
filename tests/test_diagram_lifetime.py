"""station.diagram_lifetime: diagrams with Python systems are freed once released."""

import gc
import weakref

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from station.diagram_lifetime import ReleaseDiagram


class _Constant(LeafSystem):
    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("y", 1, self._Calc)

    def _Calc(self, context, output):
        output.SetAtIndex(0, 1.0)


def _nested_diagram() -> tuple[Diagram, weakref.ref]:
    """A diagram holding a station-like diagram (a plant and a Python system), and a weak
    reference to its plant. The test follows its own plant only: a count of every live plant
    also moves when other tests' garbage goes."""
    inner = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(inner, 0.0)
    plant.Finalize()
    inner.AddSystem(_Constant())
    outer = DiagramBuilder()
    outer.AddSystem(inner.Build())
    outer.AddSystem(_Constant())
    return outer.Build(), weakref.ref(plant)


def _alive(plant: weakref.ref) -> bool:
    gc.collect()
    return plant() is not None


def test_a_released_diagram_with_python_systems_is_freed():
    diagram, plant = _nested_diagram()
    context = diagram.CreateDefaultContext()
    assert (
        diagram.GetSystems()[1]
        .get_output_port(0)
        .Eval(diagram.GetSystems()[1].GetMyContextFromRoot(context))[0]
        == 1.0
    )
    del context
    assert _alive(plant)
    assert ReleaseDiagram(diagram) >= 2
    del diagram
    assert not _alive(plant)


def test_without_release_the_cycle_keeps_it():
    # The pydrake behaviour ReleaseDiagram works around: when this fails, pydrake frees such
    # diagrams itself and ReleaseDiagram can go.
    diagram, plant = _nested_diagram()
    del diagram
    assert _alive(plant)
