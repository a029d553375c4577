"""Linear-elastic 3D frame FEA of partial structures under self-weight (the planner's stiffness check).

    model = StructuralModel.from_network(network)      # precompute once (mesh, element matrices, pattern)
    res = model.analyze(bar_ids)                       # FEAResult: feasible, max_displacement (m), node,
                                                       #   element (bar id), reason, point, floating
    model.within_tolerance(bar_ids, 0.005)             # cached per set of bars; counts in model.stats
    model.history(sequence)                            # FEAResult after every step of a build order
    shape = model.deformed(bar_ids)                    # DeformedStructure: displaced bars and joints (m)
    fit_up_history(model, network, sequence)           # per step: fit-up gap (m) at placement
    compensation(model, network, built, element)       # rigid pose (4x4) that closes the gap

Modules: ``element`` (12-DOF beam matrices and consistent loads), ``mesh`` (network -> nodes,
beams, supports), ``condense`` (exact precomputed elimination of low-degree nodes), ``solver``
(CHOLMOD / SuperLU on a fixed pattern), ``model`` (StructuralModel), ``deformed`` (where the FEA
puts the built bars), ``fitup`` (gap between the design and the sagged structure at placement).
"""

from .deformed import BarChain, DeformedBar, DeformedStructure, DisplacedChord, DisplacedContact
from .element import consistent_udl, global_stiffness, local_axes, local_stiffness
from .mesh import Mesh, build_mesh
from .fitup import Compensation, Compensations, FitUp, compensation, fit_up, fit_up_history, rigid_fit
from .model import FEAResult, Stats, StructuralModel
from .solver import available_backends

__all__ = ["BarChain", "Compensation", "Compensations", "DeformedBar", "DeformedStructure", "DisplacedChord", "DisplacedContact",
           "FEAResult", "FitUp", "Mesh", "Stats", "StructuralModel", "available_backends", "build_mesh", "compensation",
           "consistent_udl", "fit_up", "fit_up_history", "global_stiffness", "local_axes", "local_stiffness",
           "rigid_fit"]
