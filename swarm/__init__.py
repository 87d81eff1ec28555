"""swarm — virtual-linkage dual event-triggered formation control, as a Zenoh runtime.

The core library: the formation graph, virtual-linkage kinematics, the artificial
potential field, the dual event trigger, the control laws, the pendulum adaptation,
the robot controller, the Kalman filter, scenarios, wire schemas and key space.
"""

__version__ = "0.1.0"
