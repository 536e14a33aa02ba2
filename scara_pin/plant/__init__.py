"""The simulated plant: what the controller's torques act on (the rigid body today)."""

from .rigid_body import Integrator, RigidBodyPlant

__all__ = ["Integrator", "RigidBodyPlant"]
