"""adhesion-edge: wheel-rail adhesion estimation from inertial sensors on a vehicle CAN bus.

Data flows one way, and the modules follow it:

    bus -> decode -> align (fixed step) -> condition -> estimate -> assess -> events -> publish

The numerical core (``model``, ``kalman``, ``conditioning``, ``assess``) knows nothing of CAN or
Zenoh; the I/O edges (``bus``, ``publish``, ``gps``) are thin.
"""

__version__ = "0.1.0"
