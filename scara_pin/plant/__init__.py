"""The simulated plant: the rigid body, and the effects the controller's model leaves out."""

from .effects import ActuatorLag, ComputationDelay, Encoder, JointFriction, project_box_velocity, shrink
from .plant import PLANT_PRESETS, REALISTIC_SCARA, Plant, PlantSpec, plant_preset, realistic_rule
from .rigid_body import Integrator, RigidBodyPlant

__all__ = [
    "PLANT_PRESETS",
    "REALISTIC_SCARA",
    "ActuatorLag",
    "ComputationDelay",
    "Encoder",
    "Integrator",
    "JointFriction",
    "Plant",
    "PlantSpec",
    "RigidBodyPlant",
    "plant_preset",
    "project_box_velocity",
    "realistic_rule",
    "shrink",
]
