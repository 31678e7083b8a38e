# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
The ``opensim_arm26`` plant back end: OpenSim 4.6 forward dynamics of arm26 behind the suit.

The paper's own environment: OpenSim's arm26 (humerus and forearm-hand, six Thelen 2003 muscles
with elastic tendons) with the shoulder locked at 0 and the elbow free within its range, stepped
at the loop rate with one ``Manager`` (``integrate(t_k)`` per step, controls held over the
step). What the model gets on top of the ``.osim`` file:

* **gravity** g = ``exosuit_sim.arm.GRAVITY`` (the file says 9.8066; the project's 9.81 is kept
  so that every back end sees the same g);
* **the payload**: a point-mass body welded in the hand at l_e + l_w (``PlantModel.arm``) from
  the elbow along the forearm's centre-of-mass line, mass ``payload_mass``. A payload change (a
  live parameter or the scheduled payload step) sets its mass and re-initialises the system, the
  state (angles, speeds, activations, fibre lengths) carried over;
* **the exosuit cable**: a ``PathActuator`` (control = the tension at the forearm strap, N)
  through two path points, the strap on the upper arm at (−b along the forearm's line, a
  anterior) and on the forearm at (+b, a anterior) from the elbow centre, both in the plane
  through the elbow centre normal to arm26's (oblique) elbow axis. Its length is then exactly
  2b + h(θ) of ``exosuit_sim.cable`` and its moment arm r(θ), up to θ = 2·(90° − atan(a/b)) =
  126.9° where Table 2's two strap points meet (beyond it the paper's 2b + h is negative; the
  path's real length grows again and its moment arm turns negative, and τ_a with it). The
  tension is the cable model's:
  F₂ = N·τ_m/R_m·e^(∓μφ) (capstan, − when reeling in, by the sample's motor speed), zero for
  τ_m ≤ 0, so τ_a = F₂·r(θ) is ``cable.assist_torque`` for the same τ_m;
* **the elbow's range of motion**: a ``CoordinateLimitForce`` beyond arm26's coordinate range
  (0–130°, or ``Arm26Options.elbow_range``): zero inside, a stiff damped stop outside;
* **the muscle-driven human**: each step the tracking law of ``exosuit_sim.human`` (told the true
  arm: ``equivalent_arm``) gives the elbow torque it wants; static optimisation at the current
  fibre states (OpenSim's own f_L, f_V, f_PE, pennation and moment arms at the state, the
  project's minimum-Σa² water-filling ``share_torque``) gives the activations that would make it;
  inverting Thelen's first-order activation dynamics over the step gives the excitations that
  reach them, which OpenSim integrates with the muscles' own states;
* **Umberger 2010 metabolic probe** (as ``exosuit_sim.opensim_reference`` configures it) for the
  muscles' true metabolic power.

Published (``PlantSample``): θ, θ̇ and θ̈ (OpenSim's state derivative at t_k⁻, the controls of
the step held), τ_h = Σ tendon force × moment arm of the six muscles about the elbow, τ_a =
cable tension × the path's moment arm, τ_m ≥ 0 as applied. Motor angle and speed follow the
cable's geometry. Ground truth beyond the sample: ``truth`` (``Arm26Truth``).

``Arm26Options(muscles=False)`` removes the muscles and applies the human's torque with a
``CoordinateActuator`` instead: the check that the co-simulation reproduces a rigid 1-DOF model
with arm26's own inertia and mass properties (``equivalent_arm``). The ablations of
docs/results.md: ``passive_fibre_force=False`` (no passive fibre force), and
``muscle_model='millard2012'`` with ``rigid_tendons`` (Millard 2012 muscles made from arm26's
Thelen ones, whose tendons, unlike Thelen's in OpenSim 4.6, can be made rigid).

Errors (``exosuit_sim.plant_backend``): no OpenSim, no model file → ``PlantBackendUnavailable``
from the constructor; an integrator failure or a non-finite state → ``PlantDynamicsFault`` from
``step``/``initial`` (call ``initial`` to start again).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import importlib
import math
from pathlib import Path
from typing import Any

from exosuit_sim.arm import ArmParams, ArmState, GRAVITY
from exosuit_sim.arm26_model import arm26_model_path, Arm26ModelNotFound
from exosuit_sim.cable import CableParams, moment_arm, motor_angle, motor_velocity
from exosuit_sim.human import human_torque
from exosuit_sim.load_sharing import share_torque
from exosuit_sim.metabolics import MetabolicParams, MUSCLE_NAMES
from exosuit_sim.plant import PlantModel, PlantSample
from exosuit_sim.plant_backend import PlantBackendUnavailable, PlantDynamicsFault

ELBOW = 'r_elbow_flex'
SHOULDER = 'r_shoulder_elev'
ELBOW_JOINT = 'r_elbow'
HUMERUS = 'r_humerus'
FOREARM = 'r_ulna_radius_hand'
CABLE = 'exosuit_cable'
HUMAN_ACTUATOR = 'human_elbow_torque'
INSTALL_OPENSIM = ('the opensim_arm26 plant needs OpenSim 4.6: `pip install opensim==4.6` '
                   '(requirements-test.txt installs it; scripts/bootstrap does)')


MUSCLE_MODELS = ('thelen2003', 'millard2012')
"""``Arm26Options.muscle_model``'s values."""
NO_PASSIVE_STRAIN = 1e6
"""``FmaxMuscleStrain`` for ``Arm26Options(passive_fibre_force=False)``: the passive curve
(exp(k·(l̃−1)/strain) − 1)/(exp(k) − 1) is then ≈ k·(l̃−1)/(strain·(e^k − 1)), < 1e-7 for
l̃ < 2 (k = 4)."""


@dataclass(frozen=True)
class Arm26Options:
    """How the arm26 co-simulation is built (not plant parameters: fixed per back end)."""

    muscles: bool = True
    """False: the six muscles removed, the human's torque applied by a coordinate actuator."""
    passive_fibre_force: bool = True
    """False: the Thelen 2003 muscles' passive fibre force switched off (an ablation): their
    ``FmaxMuscleStrain`` (the fibre strain at which the passive force reaches Fmax, 0.6 in
    arm26) set to ``NO_PASSIVE_STRAIN``, which leaves under 1e-6 of Fmax over the elbow's range.
    The tendons stay elastic, the active force-length and force-velocity curves unchanged."""
    muscle_model: str = 'thelen2003'
    """``'thelen2003'``: arm26's own muscles. ``'millard2012'`` (an ablation): each replaced by a
    ``Millard2012EquilibriumMuscle`` with its F_max, l_o, l_s, α_o, v_max, minimum activation
    and activation time constants, the strains at which its tendon and passive fibre curves
    reach F_max set to Thelen's (``FmaxTendonStrain``, ``FmaxMuscleStrain``) and no fibre
    damping (Thelen's muscle has none); its active force-length and force-velocity curves are
    Millard's own. Its activation dynamics are Thelen's first-order law (both use OpenSim's
    ``MuscleFirstOrderActivationDynamicModel``), so the human's excitations are made the same
    way. The muscle that lets the tendons be rigid (``rigid_tendons``)."""
    rigid_tendons: bool = False
    """True (``'millard2012'`` only): inextensible tendons (``ignore_tendon_compliance``: no
    fibre-length states; the fibre follows the joint). OpenSim 4.6's Thelen2003Muscle refuses
    the flag (``initSystem``: "ignore_tendon_compliance flag is not currently implemented")."""
    elbow_range: tuple[float, float] | None = None
    """(min, max) elbow angle (rad) beyond which the joint limit acts; None: arm26's range."""
    limit_stiffness: float = 10.0
    """Stop stiffness beyond the range, N·m per degree (``CoordinateLimitForce``'s unit)."""
    limit_damping: float = 0.05
    """Stop damping beyond the range, N·m·s per degree."""
    limit_transition: float = 1.0
    """Degrees over which the stop's stiffness rises from 0 to full."""
    accuracy: float = 1e-5
    """The integrator's relative accuracy (OpenSim's default Runge-Kutta-Merson)."""
    max_speed: float = 100.0
    """|θ̇| (rad/s) beyond which the state is a dynamics fault (a human elbow: < 20 rad/s)."""
    max_excursion: float = 0.5
    """How far past the range's stops θ may go (rad) before the state is a dynamics fault."""
    metabolic: MetabolicParams = field(default_factory=MetabolicParams)
    """Umberger 2010 probe settings (aerobic factor, slow-twitch ratios, basal rate)."""
    model_path: Path | None = None
    """arm26 ``.osim``; None: ``exosuit_sim.arm26_model.arm26_model_path()``."""

    def __post_init__(self) -> None:
        if self.muscle_model not in MUSCLE_MODELS:
            raise ValueError(f'muscle_model must be one of {MUSCLE_MODELS}, got '
                             f'{self.muscle_model!r}')
        if self.rigid_tendons and self.muscle_model != 'millard2012':
            raise ValueError("rigid_tendons needs muscle_model='millard2012': OpenSim 4.6's "
                             'Thelen2003Muscle does not implement ignore_tendon_compliance')
        if not self.passive_fibre_force and self.muscle_model != 'thelen2003':
            raise ValueError("passive_fibre_force=False is made with Thelen 2003's "
                             "FmaxMuscleStrain: it needs muscle_model='thelen2003'")


@dataclass(frozen=True)
class Arm26Truth:
    """What OpenSim knows at a sample beyond the ``PlantSample`` (muscle order: MUSCLE_NAMES)."""

    activations: tuple[float, ...]
    excitations: tuple[float, ...]
    """Held over the step that ended at the sample."""
    tendon_forces: tuple[float, ...]
    """N."""
    moment_arms: tuple[float, ...]
    """m, flexion positive."""
    metabolic_power: float
    """Umberger 2010 probe, all terms (W); NaN without muscles."""
    demanded_torque: float
    """The elbow torque the human's tracking law asked for over the step (N·m)."""
    reserve_torque: float
    """Part of it no activation could produce (N·m)."""
    cable_tension: float
    """Held over the step (N)."""
    limit_torque: float
    """The elbow's range-of-motion stop (N·m; 0 inside the range)."""
    dissipated_energy: float
    """Energy the stop's damping has taken since ``initial`` (J)."""
    kinetic_energy: float
    """J."""
    potential_energy: float
    """Gravity and joint limit (J)."""


def cable_tension(motor_torque: float, motor_speed: float, cable: CableParams) -> float:
    """
    Tension at the forearm strap F₂ (N) for a motor torque: N·τ_m/R_m·e^(∓μφ), 0 if τ_m ≤ 0.

    − when reeling in (θ̇_m ≥ 0), + when paying out, as ``exosuit_sim.cable.gain``; so
    F₂·r(θ) is ``assist_torque`` wherever the moment arm is positive.
    """
    if not motor_torque > 0.0:
        return 0.0
    base = cable.gear_ratio * motor_torque / cable.spool_radius
    return base / cable.friction_factor if motor_speed >= 0.0 else base * cable.friction_factor


def _import_opensim() -> Any:
    try:
        return importlib.import_module('exosuit_sim.opensim_reference')
    except ImportError as error:
        raise PlantBackendUnavailable(f'{INSTALL_OPENSIM} ({error})') from None


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


class OpenSimArm26:
    """The ``opensim_arm26`` back end (see the module docstring); one arm, one Manager."""

    def __init__(self, model: PlantModel, options: Arm26Options | None = None) -> None:
        self._ref = _import_opensim()
        self._osim = self._ref.opensim
        self.options = options if options is not None else Arm26Options()
        try:
            self._path = (self.options.model_path if self.options.model_path is not None
                          else arm26_model_path())
        except Arm26ModelNotFound as error:
            raise PlantBackendUnavailable(
                f'the opensim_arm26 plant has no arm26 model: {error}') from None
        if not Path(self._path).is_file():
            raise PlantBackendUnavailable(
                f'the opensim_arm26 plant has no arm26 model: {self._path} is not a file')
        self._model = model
        self._payload = model.arm.payload_mass
        self._build()
        self._last: PlantSample | None = None
        self.truth: Arm26Truth | None = None
        self._demand = 0.0
        self._reserve = 0.0
        self._tension = 0.0
        self._excitations = tuple(self._min_activation for _ in range(self._muscle_count))

    # -- building ------------------------------------------------------------------------------
    def _build(self) -> None:
        osim = self._osim
        osim.Logger.setLevelString('error')
        m = osim.Model(str(self._path))
        m.setGravity(osim.Vec3(0.0, -GRAVITY, 0.0))
        shoulder = m.updCoordinateSet().get(SHOULDER)
        shoulder.setDefaultValue(0.0)
        shoulder.setDefaultLocked(True)
        elbow = m.updCoordinateSet().get(ELBOW)
        low, high = (self.options.elbow_range if self.options.elbow_range is not None
                     else (elbow.getRangeMin(), elbow.getRangeMax()))
        self.elbow_range = (low, high)
        opts = self.options
        limit = osim.CoordinateLimitForce(
            ELBOW, math.degrees(high), opts.limit_stiffness, math.degrees(low),
            opts.limit_stiffness, opts.limit_damping, opts.limit_transition)
        limit.setName('elbow_range_of_motion')
        limit.setComputeDissipationEnergy(True)
        m.addForce(limit)
        self._limit = limit
        self._geometry(m)
        forearm = m.getBodySet().get(FOREARM)
        self._payload_body = osim.Body('payload', self._payload, osim.Vec3(0.0),
                                       osim.Inertia(0.0))
        m.addBody(self._payload_body)
        m.addJoint(osim.WeldJoint('payload_weld', forearm, osim.Vec3(*self.payload_point),
                                  osim.Vec3(0.0), self._payload_body, osim.Vec3(0.0),
                                  osim.Vec3(0.0)))
        cable = osim.PathActuator()
        cable.setName(CABLE)
        cable.setOptimalForce(1.0)
        cable.setMinControl(0.0)
        cable.setMaxControl(math.inf)
        cable.addNewPathPoint('upper_arm_strap', m.getBodySet().get(HUMERUS),
                              osim.Vec3(*self.upper_strap))
        cable.addNewPathPoint('forearm_strap', forearm, osim.Vec3(*self.forearm_strap))
        m.addForce(cable)
        forces = m.updForceSet()
        names = tuple(m.getMuscles().get(i).getName() for i in range(m.getMuscles().getSize()))
        if names != MUSCLE_NAMES:
            raise PlantBackendUnavailable(
                f'{self._path}: muscles {names}, expected arm26 {MUSCLE_NAMES}')
        thelen = [osim.Thelen2003Muscle.safeDownCast(m.getMuscles().get(n)) for n in names]
        if not self.options.passive_fibre_force:
            for t in thelen:
                t.set_FmaxMuscleStrain(NO_PASSIVE_STRAIN)
        self._min_activation = min(t.getMinimumActivation() for t in thelen)
        self._activation_tc = tuple(t.get_activation_time_constant() for t in thelen)
        self._deactivation_tc = tuple(t.get_deactivation_time_constant() for t in thelen)
        self._max_force = tuple(t.getMaxIsometricForce() for t in thelen)
        if self.options.muscle_model == 'millard2012':
            millard = [self._millard_copy(t) for t in thelen]
            for name in names:
                forces.remove(forces.getIndex(name))
            for muscle in millard:
                m.addForce(muscle)
        actuators: list[str] = []
        if self.options.muscles:
            actuators.extend(names)
            self._muscle_count = len(names)
        else:
            for name in names:
                forces.remove(forces.getIndex(name))
            human = osim.CoordinateActuator(ELBOW)
            human.setName(HUMAN_ACTUATOR)
            human.setOptimalForce(1.0)
            human.setMinControl(-math.inf)
            human.setMaxControl(math.inf)
            m.addForce(human)
            actuators.append(HUMAN_ACTUATOR)
            self._muscle_count = 0
        actuators.append(CABLE)
        controller = osim.PrescribedController()
        controller.setName('suit_and_human')
        for name in actuators:
            controller.addActuator(m.getActuators().get(name))
            controller.prescribeControlForActuator(name, osim.Constant(0.0))
        m.addController(controller)
        self._probe = None
        if self.options.muscles:
            self._probe = self._ref.OpenSimMetabolics._add_probe(
                m, 'umberger2010', self.options.metabolic, None, self._ref._UMBERGER_TERMS)
        self.osim_model = m
        self._actuator_names = tuple(actuators)
        self._init_system()

    def _millard_copy(self, thelen: Any) -> Any:
        """Return a Millard 2012 muscle made from a Thelen 2003 one (``Arm26Options``)."""
        millard = self._osim.Millard2012EquilibriumMuscle(
            thelen.getName(), thelen.getMaxIsometricForce(), thelen.getOptimalFiberLength(),
            thelen.getTendonSlackLength(), thelen.getPennationAngleAtOptimalFiberLength())
        millard.set_path(thelen.get_path())
        millard.setMaxContractionVelocity(thelen.getMaxContractionVelocity())
        millard.set_minimum_activation(thelen.getMinimumActivation())
        millard.set_activation_time_constant(thelen.get_activation_time_constant())
        millard.set_deactivation_time_constant(thelen.get_deactivation_time_constant())
        millard.upd_TendonForceLengthCurve().set_strain_at_one_norm_force(
            thelen.get_FmaxTendonStrain())
        millard.upd_FiberForceLengthCurve().set_strain_at_one_norm_force(
            thelen.get_FmaxMuscleStrain())
        millard.set_fiber_damping(0.0)
        millard.set_ignore_tendon_compliance(self.options.rigid_tendons)
        return millard

    def _init_system(self) -> None:
        m = self.osim_model
        self._state = m.initSystem()
        controller = self._osim.PrescribedController.safeDownCast(m.getControllerSet().get(0))
        functions = controller.get_ControlFunctions(0)
        self._controls = [self._osim.Constant.safeDownCast(functions.get(i))
                          for i in range(functions.getSize())]
        self._elbow = m.getCoordinateSet().get(ELBOW)
        muscles = m.getMuscles()
        self._muscles = [muscles.get(n) for n in MUSCLE_NAMES] if self._muscle_count else []
        self._cable = self._osim.PathActuator.safeDownCast(m.getForceSet().get(CABLE))
        # The FunctionSet's order is the order of prescription: check it once per system.
        for i, function in enumerate(self._controls):
            function.setValue(0.25 + i)
        m.realizeVelocity(self._state)
        actuators = m.getActuators()
        for i, name in enumerate(self._actuator_names):
            got = self._osim.ScalarActuator.safeDownCast(actuators.get(name)).getControl(
                self._state)
            if got != 0.25 + i:
                raise RuntimeError(f'control function {i} drives {name} with {got}')
        for function in self._controls:
            function.setValue(0.0)

    def _geometry(self, m: Any) -> None:
        """Elbow axis, strap points, payload point and arm26's own mass properties."""
        joint = self._osim.CustomJoint.safeDownCast(m.getJointSet().get(ELBOW_JOINT))
        axis_vec = joint.getSpatialTransform().getTransformAxis(0).getAxis()
        axis = _unit((axis_vec.get(0), axis_vec.get(1), axis_vec.get(2)))
        parent = self._osim.PhysicalOffsetFrame.safeDownCast(joint.getParentFrame())
        centre = tuple(parent.get_translation().get(i) for i in range(3))
        forearm = m.getBodySet().get(FOREARM)
        com_vec = forearm.getMassCenter()
        com = (com_vec.get(0), com_vec.get(1), com_vec.get(2))
        # Along the forearm's COM line, in the plane normal to the elbow axis (the cable's).
        line = _unit(_perp(com, axis))
        anterior = _cross(axis, line)  # where +θ moves the forearm's line
        cable = self._model.cable
        a, b = cable.strap_half_width, cable.strap_distance
        self._straps_meet = 2.0 * (math.pi / 2.0 - math.atan2(a, b)) - 1e-3
        self.forearm_strap = tuple(b * x + a * y for x, y in zip(line, anterior))
        self.upper_strap = tuple(c - b * x + a * y for c, x, y in zip(centre, line, anterior))
        lever = self._model.arm.forearm_length + self._model.arm.wrist_distance
        along = _unit(com)
        self.payload_point = tuple(lever * x for x in along)
        inertia = forearm.getInertia()
        moments, products = inertia.getMoments(), inertia.getProducts()
        ixx, iyy, izz = (moments.get(i) for i in range(3))
        ixy, ixz, iyz = (products.get(i) for i in range(3))
        kx, ky, kz = axis
        about_com = (ixx * kx * kx + iyy * ky * ky + izz * kz * kz
                     + 2.0 * (ixy * kx * ky + ixz * kx * kz + iyz * ky * kz))
        mass = forearm.getMass()
        com_perp = _norm(_perp(com, axis))
        payload_perp = _norm(_perp(self.payload_point, axis))
        gravity_perp = _norm(_perp((0.0, -1.0, 0.0), axis))  # the humerus hangs: frames align
        self._forearm_mass = mass
        self._forearm_inertia = about_com + mass * com_perp * com_perp
        self._com_lever = com_perp * gravity_perp
        self._payload_lever = payload_perp * gravity_perp
        self._payload_radius = payload_perp
        self.axis = axis

    def equivalent_arm(self, payload_mass: float | None = None) -> ArmParams:
        """
        arm26's own forearm as the 1-DOF model of ``exosuit_sim.arm``, with a point payload.

        Inertia about the (oblique) elbow axis, forearm and payload (payload_inertia off: the
        total is in ``inertia``); σ = the gravity moment per g·sin θ, the projections of the
        centre of mass and of gravity on the plane normal to the axis included. Use
        ``equivalent_arm(M)``, never ``.with_payload(M)`` (the inertia holds the payload's).
        """
        mass = self._payload if payload_mass is None else payload_mass
        wrist = self._model.arm.wrist_distance
        return ArmParams(
            forearm_mass=self._forearm_mass, forearm_length=self._payload_lever - wrist,
            com_distance=self._com_lever, wrist_distance=wrist,
            inertia=self._forearm_inertia + mass * self._payload_radius ** 2,
            damping=0.0, payload_mass=mass, payload_inertia=False)

    def cable_path(self, angle: float) -> tuple[float, float]:
        """Return the cable path's length (m) and elbow moment arm (m) in OpenSim at angle θ."""
        s = self._osim.State(self._state)
        self._elbow.setValue(s, angle, False)
        self.osim_model.realizePosition(s)
        return self._cable.getLength(s), self._cable.computeMomentArm(s, self._elbow)

    # -- the back end interface ---------------------------------------------------------------
    @property
    def model(self) -> PlantModel:
        return self._model

    def configure(self, model: PlantModel) -> None:
        """Take new parameters from the next step on (payload, human gains, reference, cable)."""
        if model.cable != self._model.cable or (
                model.arm.forearm_length + model.arm.wrist_distance
                != self._model.arm.forearm_length + self._model.arm.wrist_distance):
            self._model = model
            self._rebuild_keeping_state(model.arm.payload_mass, rebuild=True)
            return
        self._model = model

    def initial(self, time: float = 0.0, state: ArmState | None = None) -> PlantSample:
        """Start at ``state`` with rest activations (a_min) and the fibres in equilibrium."""
        state = state if state is not None else ArmState()
        if not _finite(state.angle, state.velocity, time):
            raise PlantDynamicsFault(f'initial state not finite: {state}, t={time}')
        payload = self._model.arm_at(time, 0.0).payload_mass
        if payload != self._payload:
            self._payload = payload
            self._payload_body.setMass(payload)
        self._init_system()
        s = self._state
        s.setTime(time)
        self._elbow.setValue(s, state.angle, False)
        self._elbow.setSpeedValue(s, state.velocity)
        for muscle in self._muscles:
            muscle.setActivation(s, self._min_activation)
        self._excitations = tuple(self._min_activation for _ in self._muscles)
        self._set_controls(self._excitations, 0.0, 0.0)
        try:
            if self._muscles:
                self.osim_model.equilibrateMuscles(s)
            self._manager = self._new_manager(s)
        except RuntimeError as error:
            raise PlantDynamicsFault(f'OpenSim could not start at {state}: {error}') from None
        self._demand = self._reserve = self._tension = 0.0
        sample = self._sample(time, 0.0, 0.0, None)
        self._last = sample
        return sample

    def step(self, sample: PlantSample, motor_torque: float, dt: float,
             time: float | None = None) -> PlantSample:
        last = self._last
        # The sample it returned last (its reference may have been replaced: a new reference).
        if last is None or (sample is not last and (sample.time, sample.angle, sample.velocity)
                            != (last.time, last.angle, last.velocity)):
            raise ValueError('OpenSimArm26.step needs the sample it returned last (it keeps the '
                             "muscles' state); call initial() first")
        model = self._model
        payload = model.arm_at(sample.time, dt).payload_mass
        if payload != self._payload:
            self._rebuild_keeping_state(payload)
        arm = self.equivalent_arm(payload)
        demand = human_torque(ArmState(sample.angle, sample.velocity), sample.reference, arm,
                              model.human)
        tension = cable_tension(motor_torque, sample.motor_velocity, model.cable)
        if self._muscles:
            excitations = self._excitations_for(demand, dt)
            self._set_controls(excitations, 0.0, tension)
            self._excitations = excitations
        else:
            self._reserve = 0.0
            self._set_controls((), demand, tension)
        self._demand, self._tension = demand, tension
        next_time = sample.time + dt if time is None else time
        try:
            self._state = self._manager.integrate(next_time)
        except RuntimeError as error:
            self._last = None
            raise PlantDynamicsFault(f'OpenSim integration to t={next_time} failed: '
                                     f'{error}') from None
        tau_m = max(motor_torque, 0.0) if motor_torque == motor_torque else 0.0
        out = self._sample(next_time, demand, tau_m, tension)
        self._last = out
        return out

    # -- internals ------------------------------------------------------------------------------
    def _new_manager(self, state: object) -> Any:
        manager = self._osim.Manager(self.osim_model)
        manager.setIntegratorAccuracy(self.options.accuracy)
        manager.initialize(state)
        return manager

    def _rebuild_keeping_state(self, payload: float, rebuild: bool = False) -> None:
        old = self._state
        values = self._osim.Vector(old.getY())
        time = old.getTime()
        self._payload = payload
        if rebuild:
            self._build()
        else:
            self._payload_body.setMass(payload)
            self._init_system()
        s = self._state
        s.setY(values)
        s.setTime(time)
        self._set_controls(self._excitations if self._muscles else (), 0.0, self._tension)
        self._manager = self._new_manager(s)
        self.osim_model.realizeAcceleration(s)  # the muscles' state is read before integrating

    def _set_controls(self, excitations: tuple[float, ...], human: float,
                      tension: float) -> None:
        controls = self._controls
        if self._muscle_count:
            for function, value in zip(controls, excitations):
                function.setValue(value)
        else:
            controls[0].setValue(human)
        controls[-1].setValue(tension)

    def _excitations_for(self, demand: float, dt: float) -> tuple[float, ...]:
        """Share ``demand`` at the state (static optimisation), invert activation dynamics."""
        s = self._state
        gains = []
        for muscle, arm, fmax in zip(self._muscles, self._arms, self._max_force):
            along = fmax * muscle.getCosPennationAngle(s) * arm
            gains.append(along * muscle.getActiveForceLengthMultiplier(s)
                         * muscle.getForceVelocityMultiplier(s))
        count = len(gains)
        passive = self.passive_moment()
        share = share_torque(gains, demand - passive, [self._min_activation] * count,
                             [1.0] * count)
        self._reserve = share.reserve_torque
        out = []
        for target, now, t_act, t_deact in zip(share.activations, self._activations,
                                               self._activation_tc, self._deactivation_tc):
            scale = 0.5 + 1.5 * now
            tau = t_act * scale if target > now else t_deact / scale
            excitation = now + tau * (target - now) / dt
            out.append(min(1.0, max(0.0, excitation)))
        return tuple(out)

    def passive_moment(self) -> float:
        """
        Return the muscles' passive fibre forces' moment about the elbow at the last sample (N·m).

        Σ Fmax·cos α·f_PE(l̃)·r over the six muscles (flexion positive): the part of τ_h that
        needs no activation; 0 without muscles or with ``passive_fibre_force`` off.
        """
        s = self._state
        passive = 0.0
        for muscle, arm, fmax in zip(self._muscles, self._arms, self._max_force):
            along = fmax * muscle.getCosPennationAngle(s) * arm
            passive += along * muscle.getPassiveForceMultiplier(s)
        return passive

    def _sample(self, time: float, demand: float, tau_m: float,
                tension: float | None) -> PlantSample:
        m, s = self.osim_model, self._state
        try:
            m.realizeAcceleration(s)
        except RuntimeError as error:
            self._last = None
            raise PlantDynamicsFault(f'OpenSim could not evaluate the state at t={time}: '
                                     f'{error}') from None
        angle = self._elbow.getValue(s)
        velocity = self._elbow.getSpeedValue(s)
        accel = self._elbow.getAccelerationValue(s)
        elbow = self._elbow
        arms = tuple(mu.computeMomentArm(s, elbow) for mu in self._muscles)
        forces = tuple(mu.getTendonForce(s) for mu in self._muscles)
        self._arms = arms
        self._activations = tuple(mu.getActivation(s) for mu in self._muscles)
        tau_h = (math.fsum(f * r for f, r in zip(forces, arms)) if self._muscles else demand)
        held = self._tension if tension is None else tension
        # The path's moment arm is the cable model's r(θ) to rounding (test_opensim_arm26) up to
        # where the straps meet, and OpenSim's computeMomentArm costs as much as a muscle's.
        tau_a = 0.0
        if held:
            tau_a = held * (moment_arm(angle, self._model.cable) if angle < self._straps_meet
                            else self._cable.computeMomentArm(s, elbow))
        if not _finite(angle, velocity, accel, tau_h, tau_a, *self._activations):
            self._last = None
            raise PlantDynamicsFault(
                f'OpenSim state not finite at t={time}: θ={angle}, θ̇={velocity}, θ̈={accel}')
        low, high = self.elbow_range
        reach = self.options.max_excursion
        if abs(velocity) > self.options.max_speed or not low - reach <= angle <= high + reach:
            # Far outside what the stops allow the integrator would crawl (or stall): refuse.
            self._last = None
            raise PlantDynamicsFault(
                f"OpenSim state left the arm's envelope at t={time}: θ={angle:.3f} rad "
                f'(range {low:.3f}..{high:.3f}), θ̇={velocity:.1f} rad/s')
        power = (float(self._probe.computeProbeInputs(s).get(0)) if self._probe is not None
                 else math.nan)
        self.truth = Arm26Truth(
            activations=self._activations, excitations=self._excitations,
            tendon_forces=forces, moment_arms=arms, metabolic_power=power,
            demanded_torque=demand, reserve_torque=self._reserve, cable_tension=held,
            limit_torque=self._limit.calcLimitForce(s),
            dissipated_energy=self._limit.getDissipatedEnergy(s),
            kinetic_energy=m.calcKineticEnergy(s), potential_energy=m.calcPotentialEnergy(s))
        cable = self._model.cable
        return PlantSample(
            time=time, angle=angle, velocity=velocity, acceleration=accel,
            motor_angle=motor_angle(angle, cable),
            motor_velocity=motor_velocity(angle, velocity, cable),
            human_torque=tau_h, assist_torque=tau_a, motor_torque=tau_m,
            reference=self._model.reference.sample(time))


def _dot(u: tuple[float, ...], v: tuple[float, ...]) -> float:
    return sum(x * y for x, y in zip(u, v))


def _norm(u: tuple[float, ...]) -> float:
    return math.sqrt(_dot(u, u))


def _unit(u: tuple[float, ...]) -> tuple[float, ...]:
    n = _norm(u)
    return tuple(x / n for x in u)


def _perp(u: tuple[float, ...], axis: tuple[float, ...]) -> tuple[float, ...]:
    along = _dot(u, axis)
    return tuple(x - along * k for x, k in zip(u, axis))


def _cross(u: tuple[float, ...], v: tuple[float, ...]) -> tuple[float, float, float]:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
