"""CasADi (SX) rigid-body model of a pinocchio ``Model``: the subset of
``pinocchio.casadi`` the planner needs (the PyPI ``pin`` wheel has none).

``SymbolicModel(model)`` exposes cached ``casadi.Function``s named and ordered like
pinocchio's algorithms: ``integrate``, ``difference``, ``frame_placement``,
``frame_velocity``, ``frame_acceleration``, ``frame_jacobian``, ``com``,
``centroidal_momentum``, ``centroidal_map``, ``centroidal_momentum_rate``, ``rnea``,
``rnea_with_wrenches``, ``mass_matrix``, ``nonlinear_effects``.
"""

from planner.symbolic.model import SymbolicModel

__all__ = ["SymbolicModel"]
