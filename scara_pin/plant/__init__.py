"""The simulated plant: the rigid body, and the effects the controller's model leaves out."""

from .effects import (
    ActuatorLag,
    ComputationDelay,
    Encoder,
    JointFriction,
    ViscousFlow,
    box_impulse,
    phi1,
    project_box_velocity,
    shrink,
    viscous_step,
)
from .plant import (
    FRICTION_KEYS,
    PLANT_PRESETS,
    PRESET_FIELDS,
    REALISTIC_SCARA,
    Plant,
    PlantSpec,
    check_plant_field,
    plant_preset,
    realistic_rule,
)
from .rigid_body import Integrator, RigidBodyPlant

__all__ = [
    "FRICTION_KEYS",
    "PLANT_PRESETS",
    "PRESET_FIELDS",
    "REALISTIC_SCARA",
    "ActuatorLag",
    "ComputationDelay",
    "Encoder",
    "Integrator",
    "JointFriction",
    "Plant",
    "PlantSpec",
    "RigidBodyPlant",
    "ViscousFlow",
    "box_impulse",
    "check_plant_field",
    "phi1",
    "plant_preset",
    "project_box_velocity",
    "realistic_rule",
    "shrink",
    "viscous_step",
]
