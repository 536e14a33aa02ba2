"""Default gains: the paper's (23) for its SCARA, and documented rules for any other arm.

The rules use the arm's own dynamics sampled along the reference:

* ``m_i``: the largest diagonal entry ``H_ii(q)`` over the sampled configurations [kg m^2].
* ``h_i``: the largest ``(H(q)^-1)_ii`` over them, joint i's worst mobility [1/(kg m^2)].
* ``tau_ff_i``: the largest ``|H(q_d) a_d + C(q_d, v_d) v_d|`` along the reference, the torque
  beyond gravity that following it takes [N m or N].

Classical controllers (bandwidth ``omega`` = :data:`DEFAULT_BANDWIDTH`, critically damped):
``pd``/``pdg``: ``Kp = m omega^2``, ``Kd = 2 m omega``; ``pid`` adds ``Ki = 0.1 Kp omega``;
``ct``: ``Kp = omega^2``, ``Kd = 2 omega``. Where the arm's coupling makes ``T H(q)^-1 Kd`` exceed 1
(see below), ``Kp`` and ``Kd`` are scaled down together until it does not.

Sliding mode (``vs``), for arms other than the paper's. Inside the boundary layer the law is
a PD, ``u = -(u0/eps)(k1 e + k2 e') + G``: a velocity feedback of gain ``K = u0 k2 / eps`` and a
position feedback ``K k1 / k2``. Held for a period ``T``, one tick maps the velocity error by
``I - T H(q)^-1 K``: its eigenvalues flip sign once ``T H^-1 K`` passes 1 and grow past 2, and
the torque then chatters between ``+-u0`` (the paper's (23) reach 2.6 near ``q2 = 0``). So:

* ``k2 = 1`` and ``k1 = lambda = 0.05 / T`` (50 rad/s at 1 ms): on the surface the error decays
  by 5 % per tick, slow against the hold, and the layer's position stiffness is ``lambda K``.
* ``K_i`` proportional to ``1 / h_i`` (each joint's worst mobility), scaled so that the largest
  eigenvalue of ``T H(q)^-1 K`` over the sampled configurations is 1: the stiffest layer with
  no sign flip, a factor 2 from chattering.
* ``u0 = min(2 tau_ff + d max|G| + F + 0.05 effort, 0.9 effort - max|G|)``: twice the torque the
  motion needs plus the gravity the model mispredicts under a model error ``d``
  (:data:`MODEL_ERROR`, masses and inertias within +-30 %, or the scenario's ``model_error``),
  plus the friction allowance ``F``, inside the effort limit with the gravity compensation on top.
* ``eps = u0 k2 / K``.

The friction allowance (:func:`friction_allowance`, :func:`coupled_friction`): each joint's
breakaway :data:`FRICTION_BREAKAWAY_SHARE` (4.5 %) of its effort limit plus viscous drag of
:data:`FRICTION_VISCOUS_SHARE` (2 %) of it per rad/s at the reference's peak speed, what
``--plant realistic`` puts in; joint i covers its share of every joint's,
``max over samples of sum_j |(H^-1)_ij| F_j / (H^-1)_ii`` (the heavy joints' friction falls partly
on the light joints they carry). The effort limits are the working ones
(:meth:`scara_pin.Robot.working_limits`: placeholders such as 1e9 N m replaced by sensible values).

``vs-implicit``: the same ``u0``, but its layer is sized from a model of the sampled loop
(:func:`loop_design`, :func:`loop_radius`), not from the sign-flip bound. Its projection applies
the share ``rho = c T h u0 / (eps + c T h u0)`` of the one-tick (deadbeat) correction, ``c = k1 T + k2``,
so however thin ``eps`` its velocity gain stays below ``1 / (c T h)`` and its stiffness below
``k1 / (c T h)``: at the explicit rule's ``k1 = 0.05 / T`` that is ``0.05 H / T^2`` (2 N m/rad on the
SO-101's wrist roll, against 0.95 N m of friction), which is why thinner layers alone leave a light
joint off. The loop model (a rigid joint in ticks: the velocity the drive estimates, the law's
prediction through its delay, the torque's delay and first-order lag) gives, for the delay, lag and
velocity filter the rules are told (default: the realistic preset's, :data:`ASSUMED_DELAY_TICKS`,
:data:`ASSUMED_ACTUATOR_LAG`, :data:`ASSUMED_VELOCITY_CUTOFF`), the surface rate ``lambda T`` and the
share ``rho`` of the stiffest layer stable for plant inertias within :data:`LOOP_MARGIN` of the
model's lightest: on that loop ``k1 = 0.204 / T``, ``rho = 0.204``, a stiffness of ``0.035 H / T^2``
(twice the sign-flip rule's ``0.017``; without the lag and the filter the same model allows
``0.25 H / T^2``, without the delay too ``0.4``). Then ``eps = c T h u0 (1 / rho - 1)``. A scenario
tells the rules the loop its plant is (:meth:`scara_pin.scenario.Scenario.build_controller`: the
plant's delay, its largest torque lag, its velocity filter; the ideal plant: none of them). The
explicit laws keep the sign-flip rule: on the realistic loop it is not stable at the lightest
configuration (radius 1.035), their chattering, but the design that is (``lambda T = 0.17``,
``T K h = 0.15``) halves their stiffness through the coupling. Told the loop (measured on UR5, Panda,
Kinova, SO-101 and UR5e), it cut ``vs``'s realistic TV(u) 2.6-68x (UR5 7.0e4 to 1.5e3 N m) but not
``vs-eq``'s everywhere (Kinova 7.8e3 to 1.6e4), doubled both laws' lag on light joints (SO-101 wrist
roll 0.62 to 0.99 rad, UR5e wrist 3 0.21 to 0.40) and raised ``vs``'s ideal TV(u) 2-4x: ``vs`` is
left as it was; ``vs-eq`` takes it where its own loop is unstable (below).

``vs-implicit``'s friction integral (:mod:`scara_pin.controllers.implicit`):
no linear layer the loop allows beats the realistic preset's friction on a light joint, so on each
joint whose own allowance ``F`` over the layer's stiffness ``S`` exceeds :data:`TOLERANCE_FLOOR` the
law adds a relay integral of rate ``R = F /`` :data:`FRICTION_BUILD_TIME` bounded by ``B = F``, held
inside :data:`FRICTION_DEADBAND`. The paper's SCARA keeps its gains (23) and no integral.

Friction inside the layer (:func:`friction_limit`, :func:`friction_findings`): the layer is a spring
of :func:`layer_stiffness`; a joint whose friction ``F`` (breakaway and viscous drag at the peak
speed) exceeds the spring's force lags until ``e = F / S``. Where the loop limits ``S`` and the joint
is light against its effort limit (bare wrists: 1e5 rad/s^2 and more) that is large; on the held-out
arms it is the realistic run's error on such joints within a factor 2 (the layer alone). With the
friction integral, the estimate is its stick-slip (:class:`FrictionLimit`): on the held-out arms'
worst joints the runs show 0.47-1.8x it, all within 0.05 rad (README, light joints).

``vs-eq`` (model-based equivalent control) needs only to reject model error and friction: its
``u0 = min(d (tau_ff + max|G|) + F + 0.05 effort, 0.9 effort - max|G|)``, with the same ``K`` (so
a thinner layer where ``u0`` is smaller) where the loop it is told keeps the sign-flip layer stable
within :data:`LOOP_MARGIN` (the ideal loop: radius 0.95), else the loop's own design
(:func:`loop_design`; the realistic loop: ``lambda T = 0.17``, ``T K h = 0.15``). Its model term
cancels the dynamics, so the layer is the only feedback left: on the realistic loop the sign-flip
layer is unstable at the model's own inertia (radius 1.14), a plant heavier than its model (the
URDF's against a payload) damps it and an identified model does not. Measured
(``scripts/identify_control.py``, SCARA 2 kg, UR5 3 kg, Panda 1 kg): with the identified model the
largest error 2.1e-3 to 5.3e-4, 4.5e-3 to 7.2e-4, 6.8e-3 to 2.1e-3 rad, TV(u) 4-10x lower; with the
URDF's model 1.9e-3 to 4.1e-3, 5.0e-3 to 9.7e-3, 4.5e-3 to 7.5e-3 rad.

What the switching gain must cover (:func:`unpredicted_torque`): for ``vs``, whose model holds
only ``G``, the whole motion torque of a plant up to ``1 + d`` times heavier and the gravity
error, ``(1 + d) tau_ff + d max|G|``; for ``vs-eq``, ``d (tau_ff + max|G|)``; on a plant with
friction, its share of that plant's friction too. Where the effort room is smaller,
:func:`switching_coverage` says so before a run. With ``u0`` covering it, sigma stays in its
layer, and the position error stays within ``eps / k1`` (``|sigma| <= eps`` and
``sigma = k1 e + k2 e'`` give ``|e| <= eps / k1`` for a run that starts on the reference): the
error bound the tests hold the catalog arms to at plant masses x1.2 and x1.3.

The tracking tolerance the gains state (:func:`tracking_tolerance`, printed with each run, in the
result's metadata): that layer bound (for ``vs-implicit`` its wider implicit layer, for ``sta``
the ``vs-eq`` rule's), at least :data:`TOLERANCE_FLOOR`; a joint whose tolerance exceeds
:data:`TOLERANCE_SHARE` of its move is reported before the run. Inside the layer the law is a PD
of stiffness ``K k1`` with ``K`` at the sampled-loop bound, so a friction ``F`` holds a light
joint up to ``F / (K k1)`` off: about ``0.9 (effort / H) T^2`` under the realistic preset. Where
the effort limit is large against the joint's inertia (bare wrists: 1e5 rad/s^2 and more) that
is a large share of the move at a 1 ms period, and the warning says so; a faster control period
shrinks it as ``T^2``.
"""

from __future__ import annotations

from .coverage import (
    Coverage,
    boundary_layer_contraction,
    coupled_friction,
    friction_allowance,
    switching_coverage,
    unpredicted_torque,
)
from .envelope import (
    DEFAULT_BANDWIDTH,
    DYNAMICS_SAMPLES,
    FRICTION_BREAKAWAY_SHARE,
    FRICTION_COULOMB_SHARE,
    FRICTION_VISCOUS_SHARE,
    MODEL_ERROR,
    TOLERANCE_FLOOR,
    DynamicsEnvelope,
    dynamics_envelope,
    sampled_loop_gain,
)
from .loop import (
    ASSUMED_ACTUATOR_LAG,
    ASSUMED_DELAY_TICKS,
    ASSUMED_VELOCITY_CUTOFF,
    LOOP_MARGIN,
    LoopDesign,
    layer_stiffness,
    loop_design,
    loop_radius,
)
from .rules import (
    FRICTION_BUILD_TIME,
    FRICTION_DEADBAND,
    STA_RATE_WINDOW,
    check_gravity_room,
    default_gains,
    is_paper_scara,
    rule_gains,
    stick_slip_lurch,
)
from .tolerance import (
    TOLERANCE_SHARE,
    FrictionLimit,
    friction_findings,
    friction_limit,
    layer_bound,
    tracking_tolerance,
)

__all__ = [
    "ASSUMED_ACTUATOR_LAG",
    "ASSUMED_DELAY_TICKS",
    "ASSUMED_VELOCITY_CUTOFF",
    "DEFAULT_BANDWIDTH",
    "DYNAMICS_SAMPLES",
    "FRICTION_BREAKAWAY_SHARE",
    "FRICTION_BUILD_TIME",
    "FRICTION_COULOMB_SHARE",
    "FRICTION_DEADBAND",
    "FRICTION_VISCOUS_SHARE",
    "LOOP_MARGIN",
    "MODEL_ERROR",
    "STA_RATE_WINDOW",
    "TOLERANCE_FLOOR",
    "TOLERANCE_SHARE",
    "Coverage",
    "DynamicsEnvelope",
    "FrictionLimit",
    "LoopDesign",
    "boundary_layer_contraction",
    "check_gravity_room",
    "coupled_friction",
    "default_gains",
    "dynamics_envelope",
    "friction_allowance",
    "friction_findings",
    "friction_limit",
    "is_paper_scara",
    "layer_bound",
    "layer_stiffness",
    "loop_design",
    "loop_radius",
    "rule_gains",
    "sampled_loop_gain",
    "stick_slip_lurch",
    "switching_coverage",
    "tracking_tolerance",
    "unpredicted_torque",
]
