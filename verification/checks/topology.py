"""Topological invariants from the combinatorics of F, against the manifest / family values."""

from __future__ import annotations

from .base import Check, Context, facts, Result


class _TopologyCheck(Check):
    attribute: str  # field of corpus.Topology holding the expected value

    def run(self, ctx: Context, case, impl, params) -> Result:
        # The corpus table's literal value for a known mesh; for any other mesh (or with
        # --no-corpus-table) the suite's own count from F (corpus.topology_of).
        measured = ctx.op(impl, self.operators[0])
        expected = getattr(facts(case), self.attribute)
        return self.make(case.name, impl.name, params, measured=measured, expected=expected,
                         tolerance=0, comparison="equal",
                         details={"expected_source": getattr(
                             case, "facts_source", getattr(case, "expected_source", ""))})


class EulerCharacteristic(_TopologyCheck):
    id = "topology.euler_characteristic"
    title = "Euler characteristic"
    equation = "χ = |V| − |E| + |F| (referenced vertices)"
    operators = ("euler_characteristic",)
    attribute = "chi"


class Genus(_TopologyCheck):
    id = "topology.genus"
    title = "Genus"
    equation = "g = Σ_c (2 − χ_c − b_c)/2"
    operators = ("genus",)
    attribute = "genus"


class BoundaryLoops(_TopologyCheck):
    id = "topology.boundary_loops"
    title = "Boundary loops"
    equation = "b = number of cycles of edges with one incident face"
    operators = ("n_boundary_loops",)
    attribute = "boundary_loops"


class Components(_TopologyCheck):
    id = "topology.components"
    title = "Connected components"
    equation = "c = number of vertex-connected components"
    operators = ("n_components",)
    attribute = "components"


CHECKS = [EulerCharacteristic(), Genus(), BoundaryLoops(), Components()]
