"""isdref: reference validation of inerter-spring-damper (ISD) vehicle suspensions.

Reproduces and checks Wang et al., "Topology Optimization Design and Dynamic
Performance Analysis of ISD Suspension Based on Power-Driven-Damper Control
Strategy", World Electric Vehicle Journal 2024, 15(1), 8.

Modules: :mod:`networks` (elements, series/parallel, T(s), S0-S4),
:mod:`quartercar` (eq. 1), :mod:`road` (eq. 14), :mod:`linear` (python-control
reference), :mod:`paper` (the paper's data), :mod:`report`, :mod:`cli`.
"""

__version__ = "0.1.0"
