"""station.diagram_lifetime: diagrams with Python systems are freed once released."""

import gc

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from station.diagram_lifetime import ReleaseDiagram


class _Constant(LeafSystem):
    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("y", 1, self._Calc)

    def _Calc(self, context, output):
        output.SetAtIndex(0, 1.0)


def _plants() -> int:
    gc.collect()
    return sum(isinstance(o, MultibodyPlant) for o in gc.get_objects())


def _nested_diagram():
    """A diagram holding a station-like diagram (a plant and a Python system)."""
    inner = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(inner, 0.0)
    plant.Finalize()
    inner.AddSystem(_Constant())
    outer = DiagramBuilder()
    outer.AddSystem(inner.Build())
    outer.AddSystem(_Constant())
    return outer.Build()


def test_a_released_diagram_with_python_systems_is_freed():
    before = _plants()
    diagram = _nested_diagram()
    context = diagram.CreateDefaultContext()
    assert (
        diagram.GetSystems()[1]
        .get_output_port(0)
        .Eval(diagram.GetSystems()[1].GetMyContextFromRoot(context))[0]
        == 1.0
    )
    del context
    assert ReleaseDiagram(diagram) >= 2
    del diagram
    assert _plants() == before


def test_without_release_the_cycle_keeps_it():
    # The pydrake behaviour ReleaseDiagram works around: when this fails, pydrake frees such
    # diagrams itself and ReleaseDiagram can go.
    before = _plants()
    diagram = _nested_diagram()
    del diagram
    assert _plants() == before + 1
