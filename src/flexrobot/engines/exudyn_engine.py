"""Independent engine: the SPEC robot built in Exudyn (the open equivalent of the paper's ADAMS model).

Two uses:

* :func:`simulate_prescribed` -- "inverse dynamics by prescribed drives": the three actuated angles
  theta_i1(t) follow the rigid inverse kinematics of a trajectory (a rheonomic coordinate constraint
  per drive); the drive torques are the constraint reactions and the platform centre is whatever
  the (rigid or flexible) mechanism does.
* :class:`ExudynPlant` -- the torque-driven robot for co-simulation with a controller: drives free,
  a constant torque per drive over each control step (``advance``), joint encoders and the platform
  centre as measurements (``measure``).

Model (see ``docs/exudyn.md``): every body is an Exudyn rigid body on an Euler-parameter node, or
(flexible driven link) a chain of ``ObjectBeamGeometricallyExact`` elements on Euler-parameter
nodes; joints are ``ObjectJointGeneric`` (revolute: 5 locked axes, Hooke: 3 translations + 1
rotation); gravity acts on every body; the solver is Exudyn's implicit generalized-alpha (index 3).
The 3D geometrically exact beam ignores ``BeamSection.dampingMatrix``, so the stiffness-proportional
(Rayleigh beta) structural damping is added as damper-only ``ObjectConnectorRigidBodySpringDamper``
between neighbouring beam nodes (axial, torsion and bending rates of each element).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..dynamics import DriveTable
from ..errors import FlexrobotError, SimulationError
from ..kinematics import Kinematics
from ..results import Results
from ..sensors import Measurement

OUTPUT_PERIOD_S = 1e-3


def _exudyn():
    """Import Exudyn (and its item interface) or raise a clear FlexrobotError."""
    try:
        import exudyn as exu
        import exudyn.itemInterface as eii
        from exudyn.rigidBodyUtilities import AngularVelocity2EulerParameters_t, RotationMatrix2EulerParameters
    except Exception as err:  # ImportError, or a broken binary
        raise FlexrobotError(
            f"the Exudyn engine needs the Python package 'exudyn' (pip install exudyn==1.13.6); import failed: {err}"
        ) from None
    return exu, eii, AngularVelocity2EulerParameters_t, RotationMatrix2EulerParameters


def _inertia6(tensor: np.ndarray) -> list:
    """Exudyn's 6-vector [Jxx, Jyy, Jzz, Jyz, Jxz, Jxy] of a symmetric inertia tensor."""
    return [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[1, 2], tensor[0, 2], tensor[0, 1]]


def _rod_inertia(mass: float, transverse: float, axial: float, axis: np.ndarray) -> np.ndarray:
    """Inertia tensor about the centre of an axisymmetric body with unit ``axis`` (global frame)."""
    aa = np.outer(axis, axis)
    return transverse * (np.eye(3) - aa) + axial * aa


class _ExudynRobot:
    """One Exudyn model of the robot, built around the rigid IK configuration at ``p0``.

    Parameters
    ----------
    config : RobotConfig
    p0 : array (3,)
        Platform centre of the reference (undeformed) configuration.
    rigid : bool
        Rigid driven links (uniform solid cylinders) instead of beam elements.
    elements : int
        Beam elements per driven link (flexible model).
    drives : flexrobot.dynamics.DriveTable or None
        The prescribed drives ``drives(t) -> (theta_1, theta_1_dot, theta_1_ddot)`` (rad, rad/s, rad/s^2; the
        table our engine's prescribed-drive runs use); the constraints hold theta_1 - theta_1(reference).
        None: drives are held at the reference angles by the same constraints (torque mode; the
        constraints are released by :meth:`release_drives`).
    theta_dot0, p_dot0 : arrays or None
        Initial joint rates (3x3) and platform velocity for a rigid initial velocity field.
    kinematics : Kinematics, optional
        The rigid mechanism's kinematics of ``config``'s geometry; default: built from ``config``.
    """

    def __init__(self, config, p0, rigid, elements, drives=None, theta_dot0=None, p_dot0=None, kinematics=None):
        exu, eii, ep_t, rot2ep = _exudyn()
        self.exu, self.eii = exu, eii
        self.config = config
        self.rigid = bool(rigid)
        self.elements = None if rigid else int(elements)
        if not self.rigid and self.elements < 1:
            raise FlexrobotError(f"exudyn engine: elements = {elements!r}: need at least one beam element per driven link")
        self.kin = Kinematics(config) if kinematics is None else kinematics
        self.p0 = np.asarray(p0, dtype=float)
        self.theta0 = self.kin.inverse(self.p0)
        td = np.zeros((3, 3)) if theta_dot0 is None else np.asarray(theta_dot0, dtype=float)
        pd = np.zeros(3) if p_dot0 is None else np.asarray(p_dot0, dtype=float)
        self._drives = drives
        self._static_phase = False  # while True, prescribed offsets are frozen at t = 0

        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        gravity = list(config.gravity)
        self.ground = mbs.AddObject(eii.ObjectGround())
        n_ground = mbs.AddNode(eii.NodePointGround())
        self._m_ground_coord = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))

        def body(com, mass, inertia, v, w):
            node = mbs.AddNode(eii.NodeRigidBodyEP(
                referenceCoordinates=list(com) + [1.0, 0.0, 0.0, 0.0],
                initialVelocities=list(v) + list(ep_t(w, [1.0, 0.0, 0.0, 0.0])),
            ))
            b = mbs.AddObject(eii.ObjectRigidBody(mass=mass, inertia=_inertia6(inertia), nodeNumber=node))
            if mass > 0.0:
                mm = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=b))
                mbs.AddLoad(eii.LoadMassProportional(markerNumber=mm, loadVector=gravity))
            return node, b, np.asarray(com, dtype=float)

        def marker(b, com, point, frame):
            """Rigid marker on body ``b`` (reference orientation = identity) at global ``point`` with global ``frame``."""
            return mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b, localHT=exu.HT(rotation=frame, translation=np.asarray(point) - com)))

        def joint(m0, m1, axes):
            return mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m0, m1], constrainedAxes=axes))

        revolute = [1, 1, 1, 1, 1, 0]  # free rotation about the joint frame's z axis
        hooke = [1, 1, 1, 1, 0, 0]  # locks t_y0 . t_z1 = 0

        l1, l2, l3 = config.driving_link, config.intermediate_link, config.driven_link
        friction = config.friction
        beta_damp = config.damping.rayleigh_beta_s
        self.notes = []
        if not self.rigid and config.damping.rayleigh_alpha_1_s > 0.0:
            self.notes.append("rayleigh_alpha ignored (no mass-proportional damping of the elastic field in Exudyn's beam)")

        # platform: body frame = global, centre P; payload = point mass at the centre
        m_plat = config.platform.mass_kg + config.payload_mass_kg
        self.platform_node, platform, _ = body(self.p0, m_plat, config.platform.inertia_kg_m2, pd, np.zeros(3))

        self.drive_bodies, self.drive_constraints, self.drive_loads = [], [], []
        self.drive_axes, self.drive_nodes, self.drive_e1 = [], [], []
        self.tip_nodes, self.beam_nodes = [], []
        for i, chain in enumerate(self.kin.chains):
            th, thd = self.theta0[i], td[i]
            e1, e2, n0, dvec = chain.directions(th)
            a, c, dd, b_pt = chain.joint_points(th)
            t_ax, u_ax = chain.t, chain.u
            w1 = thd[0] * t_ax
            w2 = (thd[0] + thd[1]) * t_ax
            w3 = w2 + thd[2] * e2
            v_c = np.cross(w1, c - a)
            v_d = v_c + np.cross(w2, dd - c)
            frame_t = np.column_stack((u_ax, np.cross(t_ax, u_ax), t_ax))  # z = t_i
            frame_d = np.column_stack((n0, t_ax, e2))  # z = e2
            frame_b = np.column_stack((u_ax, t_ax, np.cross(u_ax, t_ax)))  # y = t_i (a5)

            # driving link: slender rod; axial inertia of a solid rod (irrelevant: it never spins about e1)
            d1 = l1.diameter_m
            com1 = a + 0.5 * l1.length_m * e1
            n1, b1, com1 = body(com1, l1.mass_kg,
                                _rod_inertia(l1.mass_kg, l1.mass_kg * l1.length_m**2 / 12.0, l1.mass_kg * d1**2 / 8.0, e1),
                                np.cross(w1, com1 - a), w1)
            joint(mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=self.ground, localHT=exu.HT(rotation=frame_t, translation=a))),
                  marker(b1, com1, a, frame_t), revolute)
            # drive: relative rotation ground -> driving link about t_i (zero at the reference angle)
            m_rel = mbs.AddMarker(eii.MarkerBodiesRelativeRotationCoordinate(
                bodyNumbers=[self.ground, b1], localPosition0=list(a), localPosition1=list(a - com1), axis0=list(t_ax)))
            if drives is not None:
                uf, uf_t = self._offset_functions(i)
                cc = mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[self._m_ground_coord, m_rel],
                                                                 offsetUserFunction=uf, offsetUserFunction_t=uf_t))
            else:
                cc = mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[self._m_ground_coord, m_rel]))
            m_torque = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b1, localPosition=[0.0, 0.0, 0.0]))
            self.drive_loads.append(mbs.AddLoad(eii.LoadTorqueVector(markerNumber=m_torque, loadVector=[0.0, 0.0, 0.0])))
            if friction.drive_viscous_Nm_s_rad > 0.0 or friction.drive_coulomb_Nm > 0.0:
                cv, cc_f, eps = friction.drive_viscous_Nm_s_rad, friction.drive_coulomb_Nm, friction.coulomb_smoothing_rad_s

                def drive_friction(mbs_, t, item, dq, dv, k, dmp, off, cv=cv, cc_f=cc_f, eps=eps):
                    return cv * dv + cc_f * math.tanh(dv / eps)

                mbs.AddObject(eii.ObjectConnectorCoordinateSpringDamper(
                    markerNumbers=[self._m_ground_coord, m_rel], springForceUserFunction=drive_friction))
            self.drive_bodies.append(b1)
            self.drive_nodes.append(n1)
            self.drive_constraints.append(cc)
            self.drive_axes.append(t_ax)
            self.drive_e1.append(e1)

            # intermediate link: slender rod from C along e2
            d2 = l2.diameter_m
            com2 = c + 0.5 * l2.length_m * e2
            _, b2, com2 = body(com2, l2.mass_kg,
                               _rod_inertia(l2.mass_kg, l2.mass_kg * l2.length_m**2 / 12.0, l2.mass_kg * d2**2 / 8.0, e2),
                               v_c + np.cross(w2, com2 - c), w2)
            m_c1, m_c2 = marker(b1, com1, c, frame_t), marker(b2, com2, c, frame_t)
            joint(m_c1, m_c2, revolute)
            m_d2 = marker(b2, com2, dd, frame_d)
            self._passive_damper(m_c1, m_c2, friction.passive_viscous_Nm_s_rad)

            # driven link
            if self.rigid:
                d3 = l3.diameter_m
                com3 = dd + 0.5 * l3.length_m * dvec
                inertia3 = _rod_inertia(l3.mass_kg, l3.mass_kg * (l3.length_m**2 / 12.0 + d3**2 / 16.0),
                                        l3.mass_kg * d3**2 / 8.0, dvec)
                _, b3, com3 = body(com3, l3.mass_kg, inertia3, v_d + np.cross(w3, com3 - dd), w3)
                m_d3 = marker(b3, com3, dd, frame_d)
                m_tip = marker(b3, com3, b_pt, frame_d)
                self.tip_nodes.append(None)
            else:
                nodes = self._beam(chain, th, dd, dvec, v_d, w3, rot2ep, ep_t, gravity, beta_damp)
                self.beam_nodes.append(nodes)
                m_d3 = mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=nodes[0]))  # node frame z = e2
                m_tip = mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=nodes[-1]))
                self.tip_nodes.append(nodes[-1])
            joint(m_d2, m_d3, revolute)
            self._passive_damper(m_d2, m_d3, friction.passive_viscous_Nm_s_rad)
            # Hooke joint: a5 = t_i fixed in the platform (y axis of J0), a4 = e2 fixed in the tip (z axis of J1)
            m_bp = marker(platform, self.p0, self.p0 + chain.platform_point, frame_b)
            joint(m_bp, m_tip, hooke)

        mbs.Assemble()
        self.ss = self._settings()

    # -- construction helpers ----------------------------------------------------------------------
    def _offset_functions(self, i):
        """Drive i's prescribed offset and its rate (Exudyn calls them at every evaluation): on the table's grid
        from lists of Python floats (a list lookup, not a numpy call), off it from the table's IK."""
        theta_ref = float(self.theta0[i, 0])
        drives = self._drives

        def offset(row, shift):
            """Exudyn's user function of the table's ``row`` (0: angle, 1: rate) of drive i, less ``shift``."""
            grid = (drives.table[:, row, i] - shift).tolist()

            def user_function(mbs, t, item, l_off):
                if self._static_phase:
                    return 0.0
                k = drives.grid_index(t)
                return grid[k] if k is not None else float(drives(t)[row, i]) - shift

            return user_function

        return offset(0, theta_ref), offset(1, 0.0)

    def _passive_damper(self, m0, m1, c):
        """Viscous friction of a passive revolute joint (rotation about the joint frame's z axis)."""
        if c > 0.0:
            self.mbs.AddObject(self.eii.ObjectConnectorRigidBodySpringDamper(
                markerNumbers=[m0, m1], stiffness=np.zeros((6, 6)), damping=np.diag([0, 0, 0, 0, 0, c])))

    def _beam(self, chain, th, dd, dvec, v_d, w3, rot2ep, ep_t, gravity, beta):
        """Driven link as ``elements`` geometrically exact 3D beam elements from D along d; returns the node list."""
        exu, eii, mbs = self.exu, self.eii, self.mbs
        link = self.config.driven_link
        n = self.elements
        le = link.length_m / n
        E, G = link.elastic_modulus_Pa, link.shear_modulus_Pa
        A, I, J = link.area_m2, link.second_moment_m4, link.polar_moment_m4
        nu = link.poisson_ratio
        k_shear = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)  # Cowper's factor of a solid circle
        sec = exu.BeamSection()
        sec.stiffnessMatrix = np.diag([E * A, k_shear * G * A, k_shear * G * A, G * J, E * I, E * I])
        sec.massPerLength = link.density_kg_m3 * A
        sec.inertia = link.density_kg_m3 * np.diag([J, I, I])
        frame = chain.driven_frame(th)  # columns [d, e2 x d, e2]: beam axis x = d, z = e2
        ep = list(rot2ep(frame))
        ep_dot = list(ep_t(w3, ep))
        nodes = []
        for k in range(n + 1):
            x = dd + k * le * dvec
            v = v_d + np.cross(w3, x - dd)
            nodes.append(mbs.AddNode(eii.NodeRigidBodyEP(referenceCoordinates=list(x) + ep,
                                                         initialVelocities=list(v) + ep_dot)))
        damping = beta / le * np.diag([E * A, 0.0, 0.0, G * J, E * I, E * I])
        for k in range(n):
            el = mbs.AddObject(eii.ObjectBeamGeometricallyExact(nodeNumbers=[nodes[k], nodes[k + 1]], length=le,
                                                                sectionData=sec))
            mm = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=el))
            mbs.AddLoad(eii.LoadMassProportional(markerNumber=mm, loadVector=gravity))
            if beta > 0.0:
                mbs.AddObject(eii.ObjectConnectorRigidBodySpringDamper(
                    markerNumbers=[mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=nodes[k])),
                                   mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=nodes[k + 1]))],
                    stiffness=np.zeros((6, 6)), damping=damping))
        return nodes

    def _settings(self):
        ss = self.exu.SimulationSettings()
        ss.solution.file.write = False
        ss.solution.sensors.active = False
        ss.timeIntegration.verboseMode = 0
        ss.staticSolver.verboseMode = 0
        ss.staticSolver.numberOfLoadSteps = 1
        ss.staticSolver.newton.relativeTolerance = 1e-8
        ss.staticSolver.newton.absoluteTolerance = 1e-6
        ss.timeIntegration.generalizedAlpha.spectralRadius = 0.8
        ss.timeIntegration.newton.useModifiedNewton = True
        ss.timeIntegration.newton.relativeTolerance = 1e-8
        ss.timeIntegration.newton.absoluteTolerance = 1e-5
        ss.timeIntegration.adaptiveStep = True
        ss.linearSolver.solverType = self.exu.LinearSolverType.EigenSparse
        return ss

    # -- solving ---------------------------------------------------------------------------------
    def solve_static(self):
        """Static equilibrium with the drives held at their t = 0 angles; becomes the initial state.

        The force residual cannot go below ~1e-7 N (round-off against the beams' axial stiffness), so the
        absolute tolerance is loosened in steps (1e-6, 1e-5, 1e-4 N) if Newton stalls.
        """
        newton = self.ss.staticSolver.newton
        self._static_phase = True
        error = None
        cfg = self.exu.config
        printing = cfg.printToConsole
        try:
            for k, atol in enumerate((1e-6, 1e-5, 1e-4)):
                newton.absoluteTolerance = atol
                cfg.printToConsole = printing and k == 2  # Exudyn prints a failure banner; show only the last one
                try:
                    if self.mbs.SolveStatic(self.ss, updateInitialValues=True):
                        self.static_tolerance_N = atol
                        return
                except Exception as err:  # Exudyn raises SolverError when Newton fails
                    error = err
        finally:
            cfg.printToConsole = printing
            self._static_phase = False
        raise SimulationError(f"exudyn: static equilibrium did not converge: {error}")

    def set_initial_velocities(self, v):
        self.mbs.systemData.SetODE2Coordinates_t(v, configuration=self.exu.ConfigurationType.Initial)

    # -- outputs ---------------------------------------------------------------------------------
    def drive_torques(self, static=False) -> np.ndarray:
        """Motor torques (N m) about +t_i from the drive constraints' multipliers.

        Exudyn's static and dynamic solvers store the multipliers with opposite signs (checked against
        the virtual-work torques in the tests): tau = -lambda after a dynamic step, +lambda after SolveStatic.
        """
        out = self.exu.OutputVariableType.Force
        sign = 1.0 if static else -1.0
        return np.array([sign * float(self.mbs.GetObjectOutput(c, out)) for c in self.drive_constraints])

    def platform_position(self) -> np.ndarray:
        return np.array(self.mbs.GetNodeOutput(self.platform_node, self.exu.OutputVariableType.Position))

    def platform_velocity(self) -> np.ndarray:
        return np.array(self.mbs.GetNodeOutput(self.platform_node, self.exu.OutputVariableType.Velocity))

    def drive_angles(self):
        """theta_i1 (rad) and their rates from the driving links' node rotations."""
        ovt = self.exu.OutputVariableType
        theta, rate = np.empty(3), np.empty(3)
        for i, (node, t_ax, e1) in enumerate(zip(self.drive_nodes, self.drive_axes, self.drive_e1)):
            rot = np.array(self.mbs.GetNodeOutput(node, ovt.RotationMatrix)).reshape(3, 3)
            e1_now = rot @ e1
            theta[i] = self.theta0[i, 0] + math.atan2(float(np.cross(e1, e1_now) @ t_ax), float(e1 @ e1_now))
            rate[i] = float(np.array(self.mbs.GetNodeOutput(node, ovt.AngularVelocity)) @ t_ax)
        return theta, rate

    def set_torques(self, tau):
        for load, t_ax, tq in zip(self.drive_loads, self.drive_axes, tau):
            self.mbs.SetLoadParameter(load, "loadVector", list(float(tq) * t_ax))

    def release_drives(self):
        for c in self.drive_constraints:
            self.mbs.SetObjectParameter(c, "activeConnector", False)


def simulate_prescribed(config, trajectory, t_end_s, rigid=False, elements=None, step_s=1e-3, load=None) -> Results:
    """Inverse dynamics by prescribed drives in Exudyn: drive torques and the actual platform centre.

    Parameters
    ----------
    config : RobotConfig
        The robot.
    trajectory : Trajectory
        Desired platform centre; the drives follow its rigid inverse kinematics.
    t_end_s : float
        End time (s); outputs every 1 ms from 0 to ``t_end_s``.
    rigid : bool
        Rigid driven links (True) or geometrically exact beams (False).
    elements : int, optional
        Beam elements per driven link (default ``config.fem.elements``); ignored if ``rigid``.
    step_s : float
        Time step of the generalized-alpha integrator (s).
    load : float, optional
        Payload factor (default: the config's).

    Returns
    -------
    Results
        ``tau_Nm`` (n, 3) drive torques about +t_i, ``p_m`` actual and ``pd_m`` desired platform centre.
        The flexible model starts from the static equilibrium at the first point (sag present at t = 0).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.trajectories import smooth_circle
    >>> res = simulate_prescribed(default_config(), smooth_circle(), 0.003, elements=1)
    >>> res.t_s, res.tau_Nm[0].round(1)   # s; N m: holding the robot at rest
    (array([0.   , 0.001, 0.002, 0.003]), array([-14.1, -11.3, -11.3]))
    """
    if load is not None:
        config = config.with_load(load)
    if not (t_end_s > 0.0 and step_s > 0.0):
        raise FlexrobotError(f"exudyn engine: t_end_s = {t_end_s!r} and step_s = {step_s!r} must be > 0")
    if elements is None:
        elements = config.fem.elements
    wall0 = time.perf_counter()
    kin = Kinematics(config)
    n_out = int(math.floor(t_end_s / OUTPUT_PERIOD_S + 1e-9)) + 1
    t_out = OUTPUT_PERIOD_S * np.arange(n_out)
    drives = DriveTable(kin, trajectory, step_s, t_end_s)  # checks the whole trajectory at every step first
    p0, pdot0, pddot0 = trajectory.state(0.0)
    model = _ExudynRobot(config, p0, rigid, elements, drives=drives,
                         theta_dot0=kin.joint_trajectory(p0, pdot0, pddot0)[1], p_dot0=pdot0, kinematics=kin)
    mbs, exu = model.mbs, model.exu
    # static equilibrium at the first point (drives held), keeping the rigid initial velocity field
    v0 = np.array(mbs.systemData.GetODE2Coordinates_t(configuration=exu.ConfigurationType.Initial))
    model.solve_static()
    model.set_initial_velocities(v0)
    tau_static = model.drive_torques(static=True)
    p_static = model.platform_position()

    rec_t, rec_tau, rec_p = [], [], []

    def post_step(mbs_, t):
        rec_t.append(float(t))
        rec_tau.append(model.drive_torques())
        rec_p.append(model.platform_position())
        return True

    mbs.SetPostStepUserFunction(post_step)  # also called once at t = 0, after the initial accelerations
    n_steps = max(1, int(math.ceil(t_end_s / step_s - 1e-9)))
    ss = model.ss
    ss.timeIntegration.startTime = 0.0
    ss.timeIntegration.endTime = n_steps * step_s
    ss.timeIntegration.numberOfSteps = n_steps
    ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
    try:
        mbs.SolveDynamic(ss)
    except Exception as err:
        partial = _results(rec_t, rec_tau, rec_p, t_out, trajectory, {}) if rec_t else None
        t_fail = rec_t[-1] if rec_t else 0.0
        raise SimulationError(f"exudyn: time integration failed near t = {t_fail:.4g} s: {err}", partial) from None
    solver = mbs.sys["dynamicSolver"]
    info = {
        "engine": "exudyn",
        "config": config.name,
        "load_factor": config.payload.load_factor,
        "rigid": bool(rigid),
        "elements": None if rigid else int(elements),
        "step_s": float(step_s),
        "steps": len(rec_t) - 1,  # completed time steps (the post-step function also runs once at t = 0)
        "newton_iterations": int(solver.it.newtonStepsCount),
        "wall_s": time.perf_counter() - wall0,
        "trajectory": getattr(trajectory, "name", "trajectory"),
        "static_platform_m": [float(x) for x in p_static],
        "static_torque_Nm": [float(x) for x in tau_static],
    }
    if model.notes:
        info["notes"] = list(model.notes)
    return _results(rec_t, rec_tau, rec_p, t_out, trajectory, info)


def _results(rec_t, rec_tau, rec_p, t_out, trajectory, info) -> Results:
    rt = np.asarray(rec_t)
    tau = np.asarray(rec_tau)
    p = np.asarray(rec_p)
    keep = t_out <= rt[-1] + 1e-9
    t_out = t_out[keep]
    tau_o = np.column_stack([np.interp(t_out, rt, tau[:, k]) for k in range(3)])
    p_o = np.column_stack([np.interp(t_out, rt, p[:, k]) for k in range(3)])
    pd = np.asarray(trajectory.states(t_out)[0], dtype=float).reshape(-1, 3)
    return Results(t_s=t_out, tau_Nm=tau_o, p_m=p_o, pd_m=pd, info=info)


class ExudynPlant:
    """Torque-driven robot in Exudyn for co-simulation with a controller (the Plant interface).

    Implements :class:`flexrobot.simulation.Plant`, like :class:`flexrobot.dynamics.RobotPlant`: ``reset(p0)``,
    ``advance(t_end_s, tau)``, ``measure()``, ``outputs()``, ``t``.

    Parameters
    ----------
    config : RobotConfig
        The true robot (payload, friction, damping included).
    elements : int, optional
        Beam elements per driven link (default ``config.fem.elements``).
    rigid : bool
        Rigid driven links instead of beams.
    step_s : float
        Integrator step (s); each :meth:`advance` is divided into steps of at most this size.
    p0 : array (3,), optional
        If given, :meth:`reset` is called with it.
    kinematics : Kinematics, optional
        The rigid mechanism's kinematics of ``config``'s geometry (a run passes its own, built once); default:
        built from ``config``.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> plant = ExudynPlant(default_config(), elements=1, p0=np.array([0.1, 0.0, -0.7]))
    >>> plant.advance(0.002, plant.holding_torques)
    >>> plant.t, plant.measure().platform_m.round(3) + 0.0
    (0.002, array([ 0.1,  0. , -0.7]))
    """

    def __init__(self, config, elements=None, rigid=False, step_s=1e-3, p0=None, kinematics=None):
        _exudyn()
        self.config = config
        self.kinematics = Kinematics(config) if kinematics is None else kinematics
        self.rigid = bool(rigid)
        self.elements = config.fem.elements if elements is None else int(elements)
        self.step_s = float(step_s)
        self.model = None
        self.t_s = 0.0
        self.holding_torque_Nm = None
        self._solver = None
        if p0 is not None:
            self.reset(p0)

    @property
    def t(self) -> float:
        """Current time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> ExudynPlant(default_config(), elements=1, p0=np.array([0.1, 0.0, -0.7])).t
        0.0
        """
        return self.t_s

    @property
    def holding_torques(self) -> np.ndarray:
        """Static holding torques (N m) at the last :meth:`reset` point.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> ExudynPlant(default_config(), rigid=True).holding_torques is None   # not reset yet
        True
        """
        return None if self.holding_torque_Nm is None else self.holding_torque_Nm.copy()

    def reset(self, p0_m):
        """Rebuild the robot at platform centre ``p0_m``: static equilibrium with the drives held, at rest, t = 0.

        Parameters
        ----------
        p0_m : array_like (3,)
            Platform centre (m).

        Returns
        -------
        ndarray (3,)
            The static holding torques (N m) about +t_i (also ``self.holding_torques``).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> ExudynPlant(default_config(), rigid=True).reset(np.array([0.1, 0.0, -0.7])).round(1)
        array([-14.1, -11.3, -11.3])
        """
        self.model = _ExudynRobot(self.config, p0_m, self.rigid, self.elements, kinematics=self.kinematics)
        self.model.solve_static()
        self.holding_torque_Nm = self.model.drive_torques(static=True)
        self.model.release_drives()
        self.model.set_torques(self.holding_torque_Nm)
        self.t_s = 0.0
        exu = self.model.exu
        ss = self.model.ss
        ss.timeIntegration.startTime = 0.0
        ss.timeIntegration.endTime = 0.0
        ss.timeIntegration.numberOfSteps = 1
        self._solver = exu.MainSolverImplicitSecondOrder()
        self._solver.InitializeSolver(self.model.mbs, ss)
        return self.holding_torque_Nm.copy()

    def advance(self, t_end_s, tau_Nm):
        """Integrate from the current time to ``t_end_s`` with drive torques about +t_i.

        ``tau_Nm`` is (3,) held constant, or a function of time evaluated at the end of each step
        (as :class:`~flexrobot.dynamics.RobotPlant` does).

        Parameters
        ----------
        t_end_s : float
            Time to integrate to (s).
        tau_Nm : array_like (3,) or callable
            Drive torques (N m), or ``tau_Nm(t_s)``.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> plant = ExudynPlant(default_config(), rigid=True, p0=np.array([0.1, 0.0, -0.7]))
        >>> plant.advance(0.002, np.zeros(3))   # no torque: the robot starts to fall
        >>> bool(plant.measure().platform_dot_m_s[2] < 0.0)
        True
        """
        if self.model is None:
            raise FlexrobotError("ExudynPlant: call reset(p0) before advance()")
        dt = float(t_end_s) - self.t_s
        if dt <= 1e-12:
            return
        if callable(tau_Nm):
            n = max(1, int(math.ceil(dt / self.step_s - 1e-9)))
            t0 = self.t_s
            for k in range(1, n + 1):
                t1 = float(t_end_s) if k == n else t0 + k * dt / n
                self._integrate(t1, tau_Nm(t1), 1)
            return
        self._integrate(float(t_end_s), tau_Nm, max(1, int(math.ceil(dt / self.step_s - 1e-9))))

    def _integrate(self, t_end_s, tau_Nm, n_steps):
        tau = np.asarray(tau_Nm, dtype=float).reshape(3)
        if not np.all(np.isfinite(tau)):
            raise FlexrobotError(f"ExudynPlant: torques must be finite, got {tau}")
        model, exu, mbs, ss = self.model, self.model.exu, self.model.mbs, self.model.ss
        model.set_torques(tau)
        ss.timeIntegration.startTime = self.t_s
        ss.timeIntegration.endTime = t_end_s
        ss.timeIntegration.numberOfSteps = n_steps
        try:
            self._solver.InitializeSolverInitialConditions(mbs, ss)
            ok = self._solver.SolveSteps(mbs, ss)
        except Exception as err:
            raise SimulationError(f"ExudynPlant: time integration failed between t = {self.t_s:.4g} and {t_end_s:.4g} s: {err}") from None
        if not ok:
            raise SimulationError(f"ExudynPlant: time integration failed between t = {self.t_s:.4g} and {t_end_s:.4g} s")
        state = mbs.systemData.GetSystemState()
        mbs.systemData.SetSystemState(systemStateList=state, configuration=exu.ConfigurationType.Initial)
        mbs.systemData.SetODE2Coordinates_tt(coordinates=mbs.systemData.GetODE2Coordinates_tt(),
                                             configuration=exu.ConfigurationType.Initial)
        self.t_s = t_end_s

    def measure(self) -> Measurement:
        """Current time, drive angles and rates (encoders), and the platform centre and its velocity (true values).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> m = ExudynPlant(default_config(), rigid=True, p0=np.array([0.1, 0.0, -0.7])).measure()
        >>> m.t_s, m.theta1_rad.round(4)
        (0.0, array([0.0758, 0.3599, 0.3599]))
        """
        if self.model is None:
            raise FlexrobotError("ExudynPlant: call reset(p0) before measure()")
        theta, rate = self.model.drive_angles()
        return Measurement(t_s=self.t_s, theta1_rad=theta, theta1_dot_rad_s=rate,
                           platform_m=self.model.platform_position(), platform_dot_m_s=self.model.platform_velocity())

    def outputs(self) -> dict:
        """Nothing beyond the measurement (the exact beam's strain energy is not read out).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> ExudynPlant(default_config(), rigid=True, p0=np.array([0.1, 0.0, -0.7])).outputs()
        {}
        """
        return {}

    def snapshot(self):
        """None: the Exudyn robot's coordinates are not ours, so its runs are not drawn.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> print(ExudynPlant(default_config(), rigid=True).snapshot())
        None
        """
        return None

    def description(self):
        """None (see :meth:`snapshot`).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> print(ExudynPlant(default_config(), rigid=True).description())
        None
        """
        return None


def spinup_exudyn(final_rate_rad_s: float, ramp_s: float, t_end_s: float, n_elements: int = 10,
                  step_s: float = 5e-3):
    """The spin-up beam (:mod:`flexrobot.spinup`) with Exudyn's planar geometrically exact beam.

    ``ObjectBeamGeometricallyExact2D`` elements (Simo-Reissner: exact kinematics, so the stiffening comes
    out of the large rotation itself, not from an added term) on ``NodeRigidBody2D`` nodes; the root node is
    held at the hub axis and its rotation follows :func:`flexrobot.spinup.hub_angle` (a coordinate
    constraint with a time-dependent offset). Shear stiffness: 5/6 G A (negligible for this slender beam).

    Parameters
    ----------
    final_rate_rad_s : float
        Hub rate at the end of the ramp (rad/s).
    ramp_s : float
        Duration of the spin-up ramp (s).
    t_end_s : float
        Simulated time (s).
    n_elements : int
        Beam elements (-).
    step_s : float
        Integrator step (s).

    Returns
    -------
    t_s, tip_axial_m, tip_transverse_m : ndarray
        The tip's displacement in the frame turning with the hub (sampled every step).

    Examples
    --------
    >>> t_s, axial_m, transverse_m = spinup_exudyn(6.0, 15.0, 0.02, n_elements=2)
    >>> t_s[:3], bool(abs(transverse_m).max() < 1e-6)   # s; hardly started
    (array([0.   , 0.005, 0.01 ]), True)
    """
    from ..spinup import KRB_BEAM, hub_angle

    exu, eii = _exudyn()[:2]
    b = KRB_BEAM
    ea, ei = b["elastic_modulus_Pa"] * b["area_m2"], b["elastic_modulus_Pa"] * b["second_moment_m4"]
    ga = 5.0 / 6.0 * b["elastic_modulus_Pa"] / 2.6 * b["area_m2"]
    length, le = b["length_m"], b["length_m"] / n_elements
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    nodes = [mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[k * le, 0.0, 0.0])) for k in range(n_elements + 1)]
    for k in range(n_elements):
        mbs.AddObject(eii.ObjectBeamGeometricallyExact2D(
            nodeNumbers=[nodes[k], nodes[k + 1]], length=le, massPerLength=b["density_kg_m3"] * b["area_m2"],
            crossSectionInertia=b["density_kg_m3"] * b["second_moment_m4"], bendingStiffness=ei,
            axialStiffness=ea, shearStiffness=ga))
    ground = mbs.AddNode(eii.NodePointGround())
    m_ground = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    for c in range(2):
        mbs.AddObject(eii.ObjectConnectorCoordinate(
            markerNumbers=[m_ground, mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=c))]))

    def hub(mbs_, t, item, offset):
        return float(hub_angle(t, final_rate_rad_s, ramp_s)[0])

    mbs.AddObject(eii.ObjectConnectorCoordinate(
        markerNumbers=[m_ground, mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=2))],
        offsetUserFunction=hub))
    sensor = mbs.AddSensor(eii.SensorNode(nodeNumber=nodes[-1], storeInternal=True, writeToFile=False,
                                          outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = step_s
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.numberOfSteps = int(round(t_end_s / step_s))
    ss.timeIntegration.endTime = t_end_s
    ss.timeIntegration.generalizedAlpha.spectralRadius = 0.9
    ss.timeIntegration.adaptiveStep = False
    ss.timeIntegration.newton.useModifiedNewton = False
    ss.timeIntegration.newton.relativeTolerance = 1e-9
    ss.timeIntegration.newton.absoluteTolerance = 1e-6
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    ok = mbs.SolveDynamic(ss) if hasattr(mbs, "SolveDynamic") else exu.SolveDynamic(mbs, ss)
    if not ok:
        raise SimulationError("spinup_exudyn: time integration failed")
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    t = data[:, 0]
    theta = hub_angle(t, final_rate_rad_s, ramp_s)[0]
    x, y = data[:, 1], data[:, 2]
    axial = np.cos(theta) * x + np.sin(theta) * y - length
    transverse = -np.sin(theta) * x + np.cos(theta) * y
    return t, axial, transverse


__all__ = ["simulate_prescribed", "ExudynPlant", "spinup_exudyn"]
