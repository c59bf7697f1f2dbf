"""The doc comments of the config types, as ``cram config`` comments the fields.

Generated from ``crates/cram-core/src`` by ``python tests/test_config_file.py``; do not
edit: change the Rust doc comments and regenerate (a test checks the two agree)."""

from __future__ import annotations

from typing import Any

# Type -> field -> (its type, its doc).
STRUCTS: dict[str, dict[str, tuple[str, str]]] = {'ActuatorConfig': {'torque_limit': ('Vec',
                                     'Largest |u| per joint, N·m: one value for every joint or one per '
                                     'joint; empty for unlimited. The commanded torque is clipped to it '
                                     'before it reaches the plant.'),
                    'rate_limit': ('Vec',
                                   'Largest |du/dt| per joint, N·m/s: one value or one per joint; empty for '
                                   'unlimited. Applied before the torque limit, against the torque applied '
                                   'in the previous period.')},
 'Bounds': {'max_joint_error': ('f64', 'Largest |θ − θ_d| of any joint, rad.'),
            'max_rate': ('f64', 'Largest |θ̇| or |φ̇| of any joint, rad/s.'),
            'max_torque': ('f64', 'Largest |u| of any joint, N·m.')},
 'CatchingTaskConfig': {'start': ('f64',
                                  'Tip position at rest at `t = 0`, `(x, y)` in m; the path runs along +y at '
                                  'this x.'),
                        'speed': ('f64',
                                  "Tip speed along +y after the ramp, m/s (the object's speed, 15 cm/s)."),
                        'ramp_time': ('f64', 'Duration of the quintic speed ramp from rest to `speed`, s.'),
                        'stop_y': ('f64',
                                   'Tip height `y` at which the stop is commanded, m (absolute, not relative '
                                   'to `start`).'),
                        'stop_time': ('f64', 'Duration of the joint-space stop, s.'),
                        'hold_time': ('f64',
                                      'Duration of the final hold at rest (residual vibration shows here), '
                                      's.'),
                        'lengths': ('f64',
                                    'Link lengths `(l1, l2)` of the arm whose inverse kinematics define θ_d, '
                                    'm.'),
                        'elbow_up': ('bool',
                                     'Elbow branch of the inverse kinematics: `true` takes θ2 > 0 (the '
                                     "paper's start θ(0) ≈ (−0.9273, 1.8546) rad), `false` takes θ2 < 0.")},
 'ElasticArmConfig': {'link_masses': ('SVector', 'Mass of each uniform rod, kg.'),
                      'tip_masses': ('SVector', 'Point mass at the end of each link, kg.'),
                      'lengths': ('SVector', 'Length of each link, m.'),
                      'gravity': ('f64',
                                  "Gravitational acceleration along −y, m/s²; 0 for the paper's horizontal "
                                  'plane.'),
                      'motor_inertias': ('SVector',
                                         'Motor inertias after gear reduction, the diagonal of J, kg·m².'),
                      'stiffness': ('SVector', 'Joint stiffnesses, the diagonal of K, N·m/rad.'),
                      'damping': ('SVector', 'Joint damping, the diagonal of D, N·m·s/rad.'),
                      'spatial': ('SpatialChainConfig',
                                  'A spatial link model (joint axes, origins and full inertias in 3-D, as '
                                  'from a URDF) that replaces the planar rods: when set, `link_masses`, '
                                  '`tip_masses`, `lengths` and `gravity` are not used.')},
 'ExperimentConfig': {'name': ('String', 'Label used in plots and tables.'),
                      'trials': ('usize', 'Number of learning trials.'),
                      'realizations': ('usize',
                                       'Independent realizations to run, 1 to 1000: realization k repeats '
                                       'the experiment with `trial.realization.index = k`, a perturbation of '
                                       'the initial states far below any sensor, so the results of a chaotic '
                                       'scheme come as a median and a band (1: one run).'),
                      'arm': ('ArmConfig', 'The plant.'),
                      'trajectory': ('TrajectoryConfig', 'The desired trajectory of every trial.'),
                      'controller': ('ControllerConfig', 'The controller.'),
                      'trial': ('TrialConfig', 'Control period, RK4 substeps and divergence bounds.')},
 'HighGainConfig': {'bandwidth': ('f64',
                                  "The observer's poles are all at −bandwidth, rad/s (bandwidth × period at "
                                  'most 0.5, for the Euler step to stay accurate).'),
                    'predict': ('bool',
                                "Predict the estimate over the sensors' delay, so it stands for the present "
                                'period.')},
 'JointPdConfig': {'kp': ('SVector', 'Proportional gain per joint, N·m/rad.'),
                   'kd': ('SVector', 'Derivative gain per joint, N·m·s/rad.')},
 'KalmanConfig': {'process_noise': ('f64',
                                    'Spectral density q of the white jerk that drives the model, rad²/s⁵: '
                                    "larger follows faster motion, smaller smooths more (the filter's "
                                    'bandwidth is about (q/R)^(1/6) rad/s, R the measurement variance).'),
                  'measurement_noise': ('f64',
                                        'Standard deviation of an angle measurement, rad; 0 takes it from '
                                        'the sensor model (noise² + step²/12 of each signal).'),
                  'predict': ('bool',
                              "Predict the estimate over the sensors' delay, so it stands for the present "
                              'period.')},
 'LevantConfig': {'lipschitz': ('f64',
                                'Bound L on |d³θ/dt³| of the signal (the differentiator is exact for any '
                                'signal within it), rad/s³.'),
                  'predict': ('bool',
                              "Predict the estimate over the sensors' delay, so it stands for the present "
                              'period.')},
 'ModelBasedConfig': {'lambda': ('SVector', 'Λ (diagonal) of `z1 = Λe1 + e2`.'),
                      'g1': ('SVector', 'G1 (diagonal), feedback on z1 in x3*.'),
                      'g2': ('SVector', 'G2 (diagonal), feedback on z2 in x4*.'),
                      'g3': ('SVector', 'G3 (diagonal), feedback on z3 in u.'),
                      'derivative_step': ('f64', 'Time step δ of the central differences along the flow, s.'),
                      'model': ('ElasticArmConfig',
                                'The arm the controller believes it drives; absent: exactly the plant. A '
                                'model that differs from the plant (or a payload the model does not know) '
                                'shows what model error costs the baseline.')},
 'ModelObserverConfig': {'bandwidth': ('f64',
                                       'Natural frequency ω of the correction, rad/s (ω × period at most '
                                       '0.5): the estimate error of a right model decays like a critically '
                                       'damped pair at −ω.')},
 'Modifications': {'optimal_factor': ('bool', 'Optimal control factor `s_i` of (84) on the network terms.'),
                   'online_learning': ('bool',
                                       "On-line, direct learning: the `η‖z_i‖Γ'_iᵀr_i` term of the weight "
                                       'update (88).'),
                   'robust_term': ('bool',
                                   'Modelling-error robust term `‖r_i‖z_i/(‖z_i‖ + ε)` in the (virtual) '
                                   'controls (85)–(87).'),
                   'alpha_leakage': ('bool',
                                     'Leakage toward `α_i` (the mean of the active weights) instead of '
                                     'toward zero in (88).'),
                   'gain_limited_robust': ('bool',
                                           "Ours, not the paper's: the robust terms' gain `‖r_i‖/(‖z_i‖ + "
                                           'ε)` is capped at `robust_gain_limit[i]` by widening the boundary '
                                           'layer, `‖r_i‖z_i/(‖z_i‖ + ε + ‖r_i‖/k_i)`, so the term stays '
                                           'inside the stability bound of a zero-order hold at the control '
                                           'period.'),
                   'robust_free_torque_error': ('bool',
                                                'Ours: `r3` compares the network with the torque the '
                                                'controller applied minus its own robust part, so the robust '
                                                'term no longer feeds its own gain (which winds it up).'),
                   'filtered_differences': ('bool',
                                            'Ours: the backward differences `ẋ2` and `ẋ3*` pass through a '
                                            'first-order low-pass of time constant `difference_filter`, so a '
                                            'jump in a virtual control is not amplified by 1/h.'),
                   'filtered_robust_gain': ('bool',
                                            'Ours: the robust gains `‖r_i‖` pass through a first-order '
                                            'low-pass of time constant `robust_filter` before they multiply '
                                            '`z_i`.'),
                   'smooth_factor': ('bool',
                                     'Ours: the optimal factor ramps over the cosine between `z_i` and '
                                     '`Γ_iŵ_i` (`−factor_width < cos ≤ 0`) instead of over `z_iᵀΓ_iŵ_i` with '
                                     'a tiny γ_i, so it turns the network term on and off gradually, '
                                     'whatever the scale of `z_i`.'),
                   'applied_torque_error': ('bool',
                                            'Ours, anti-windup: `r3` compares the network with the torque '
                                            'the actuator applied (as the trial loop reports it) rather than '
                                            'the one commanded, so a saturated command does not teach Γ3 a '
                                            'torque the plant never received.'),
                   'limited_robust_torque': ('bool',
                                             "Ours: the torque's robust term only uses the headroom the rest "
                                             "of the torque leaves under the actuator's torque limit L: with "
                                             '`u = u_n − robust`, `−(L − u_n)⁺ ≤ robust ≤ (L + u_n)⁺` per '
                                             'joint, so it never drives the command into saturation (no '
                                             'effect without a limit).')},
 'MotorPdConfig': {'kp': ('SVector', 'Proportional gain per joint, N·m/rad.'),
                   'kd': ('SVector', 'Derivative gain per joint, N·m·s/rad.')},
 'NetworkConfig': {'cell_theta': ('f64', 'Cell size along each θ_d input, rad (Table III: 0.4–3.0).'),
                   'cell_rate': ('f64', 'Cell size along each θ̇_d input, rad/s (Table III: 0.15–0.2).'),
                   'cell_accel': ('f64', 'Cell size along each θ̈_d input, rad/s² (Table III: 0.4–1.0).'),
                   'layers': ('usize', 'Number of CMAC layers L (the paper: 25).'),
                   'offsets': ('OffsetScheme', 'How the layers are displaced.'),
                   'basis': ('BasisKind', 'CRAM (spline × RBF) or the plain CMAC spline basis.'),
                   'sigma': ('f64', 'RBF width σ_s over the state input.'),
                   'max_cells': ('usize', 'Most cells the memory may store before an evaluation fails.'),
                   'reserve_cells': ('usize',
                                     'Cells preallocated so that learning allocates nothing until that many '
                                     'exist.')},
 'NeuroadaptiveConfig': {'modifications': ('Modifications',
                                           'Which performance modifications are on (Table II).'),
                         'lambda': ('SVector', 'Λ (diagonal) of `z1 = Λe1 + e2`.'),
                         'g1': ('SVector', 'G1 (diagonal), feedback on z1 in the virtual control x3* (85).'),
                         'g2': ('SVector', 'G2 (diagonal), feedback on z2 in the virtual control x4* (86).'),
                         'g3': ('SVector', 'G3 (diagonal), feedback on z3 in the torque u (87).'),
                         'beta': ('f64', 'β, the adaptation gain of (88).'),
                         'nu': ('f64', 'ν, the leakage (e-modification) gain of (88).'),
                         'eta': ('f64', 'η, the on-line learning gain of (88).'),
                         'gamma': ('f64', 'γ_i of the optimal factor (84), one per network.'),
                         'epsilon': ('f64', 'ε of the robust terms `‖r‖z/(‖z‖ + ε)`.'),
                         'networks': ('NetworkConfig', 'Layout of the networks Γ1, Γ2, Γ3.'),
                         'robust_gain_limit': ('f64',
                                               '`k_i`, the largest gain `‖r_i‖/(‖z_i‖ + ε + ‖r_i‖/k_i)` of '
                                               'each robust term, per stage (rad per unit z1, rad/s per rad, '
                                               'N·m per rad/s); used with `gain_limited_robust`.'),
                         'difference_filter': ('f64',
                                               'Time constant of the low-pass on the backward differences '
                                               '`ẋ2`, `ẋ3*`, s; used with `filtered_differences`.'),
                         'robust_filter': ('f64',
                                           'Time constant of the low-pass on the robust gains `‖r_i‖`, s; '
                                           'used with `filtered_robust_gain`.'),
                         'factor_width': ('f64',
                                          "Width of the smooth optimal factor's ramp in the cosine between "
                                          '`z_i` and `Γ_iŵ_i` (0 < width ≤ 1); used with `smooth_factor`.'),
                         'fit': ('Fit',
                                 'Whether the gains and cell sizes above are used as written (`as_written`, '
                                 "the default of a config file) or, written for the paper's catching task, "
                                 'fitted to the trajectory the controller is built for (`trajectory`, scheme '
                                 "F's preset): see [`Fit`].")},
 'PayloadConfig': {'mass': ('f64', 'Added tip mass, kg (0: no payload).'),
                   'at': ('PayloadTime', 'When it is added: `"stop"` or `{ time = 5.0 }`.')},
 'PointToPointConfig': {'start': ('SVector', 'Joint angles at the start, rad.'),
                        'goal': ('SVector', 'Joint angles at the end of the move, rad.'),
                        'move_time': ('f64',
                                      "Duration of the move, s (the trajectory's [`Trajectory::duration`] "
                                      'adds `hold_time`).'),
                        'hold_time': ('f64', 'Duration of the hold at `goal` after the move, s.'),
                        'blend': ('Blend', 'Shape of the move.')},
 'Quantization': {'theta': ('f64', 'Step of the link-angle encoders, rad.'),
                  'phi': ('f64', 'Step of the motor-angle encoders, rad (elastic arm only).')},
 'RealizationConfig': {'index': ('u64',
                                 'Which realization: 0 starts every trial from the exact initial state (a '
                                 "single run's bits); k ≥ 1 adds a perturbation drawn from its own stream of "
                                 '`seed`, and draws its sensor noise from streams of its own.'),
                       'seed': ('u64',
                                'Seed of the perturbations: trial `j` of realization `k` draws from a stream '
                                'of `(seed, k, j)`, so a realization is reproducible and independent of the '
                                'others.'),
                       'size': ('f64',
                                'Standard deviation of the perturbation added to every component of the '
                                "initial state (rad, rad/s; at most 1e-6), far below any encoder's "
                                'resolution.')},
 'RigidArmConfig': {'link_masses': ('SVector', 'Mass of each uniform rod, kg.'),
                    'tip_masses': ('SVector', 'Point mass at the end of each link, kg.'),
                    'lengths': ('SVector', 'Length of each link, m.'),
                    'gravity': ('f64',
                                "Gravitational acceleration along −y, m/s²; 0 for the paper's horizontal "
                                'plane.'),
                    'motor_inertias': ('SVector',
                                       'Motor inertias after gear reduction, added to the diagonal of M, '
                                       'kg·m².'),
                    'spatial': ('SpatialChainConfig',
                                'A spatial link model (joint axes, origins and full inertias in 3-D, as from '
                                'a URDF) that replaces the planar rods: when set, `link_masses`, '
                                '`tip_masses`, `lengths` and `gravity` are not used.')},
 'RigidNeuroadaptiveConfig': {'lambda': ('SVector', 'Λ (diagonal) of `z = Λe1 + e2`.'),
                              'g': ('SVector', 'G (diagonal), the feedback on z.'),
                              'beta': ('f64', 'β, the adaptation gain.'),
                              'nu': ('f64',
                                     'ν, the e-modification leakage gain of (25); 0 turns leakage off.'),
                              'eta': ('f64', 'η, the on-line learning gain of (40).'),
                              'gamma': ('f64', 'γ of the optimal factor (33).'),
                              'epsilon': ('f64',
                                          'ε of the saturation-type and modelling-error robust terms.'),
                              'optimal_factor': ('bool',
                                                 'Smooth optimal factor `s` of (33)–(34) on the network '
                                                 'term.'),
                              'online_learning': ('bool', 'On-line, direct learning (40).'),
                              'alpha_leakage': ('bool',
                                                'Leak toward the mean of the active weights instead of '
                                                'toward zero.'),
                              'robust': ('RobustTerm', 'The robust term in the control.'),
                              'dead_band': ('f64',
                                            'Dead band (13): with `Some(d_max)`, no weight update while `‖z‖ '
                                            '≤ d_max/λ_min(G)`.'),
                              'network': ('NetworkConfig', 'Layout of the network Γ.')},
 'SampledTrajectoryConfig': {'sample_period': ('f64',
                                               'Spacing of the samples, s; sample `k` is at `t = '
                                               'k·sample_period` (TOML also reads the older name `dt`).'),
                             'theta': ('Vec', 'Desired joint angles at each sample, rad.'),
                             'theta_dot': ('Vec', 'Desired joint rates at each sample, rad/s.'),
                             'theta_ddot': ('Vec', 'Desired joint accelerations at each sample, rad/s².'),
                             'hold_start': ('f64',
                                            'Start of the final rest phase, s, if the trajectory has one '
                                            '(for the residual-vibration metric); within `[0, (len − '
                                            '1)·sample_period]`.')},
 'SensorConfig': {'seed': ('u64',
                           'Seed of the noise. Trial `k` of a learner draws from its own stream of this seed '
                           '(and of `realization.index` when it is not 0), so the same seed gives the same '
                           'bits, also when a run is resumed from a checkpoint.'),
                  'noise': ('SignalNoise', 'Noise per signal.'),
                  'quantization': ('Quantization', 'Encoder quantisation, applied after the noise.'),
                  'delay': ('usize',
                            'Control periods between a measurement and the control period that uses it (at '
                            'most [`MAX_DELAY`]); the first periods of a trial see the initial state.')},
 'SignalNoise': {'theta': ('f64', 'On the link angles θ, rad.'),
                 'theta_dot': ('f64', 'On the link rates θ̇, rad/s.'),
                 'phi': ('f64', 'On the motor angles φ, rad (elastic arm only).'),
                 'phi_dot': ('f64', 'On the motor rates φ̇, rad/s (elastic arm only).')},
 'SpatialChainConfig': {'origin_xyz': ('SMatrix',
                                       "Position of each joint's frame in the previous joint's frame (the "
                                       'base frame for the first joint) at zero joint angle, m: URDF '
                                       '`<origin xyz>`.'),
                        'origin_rpy': ('SMatrix',
                                       "Orientation of each joint's frame in the previous one at zero joint "
                                       'angle, as fixed-axis roll, pitch, yaw, rad: URDF `<origin rpy>`.'),
                        'axes': ('SMatrix',
                                 'Axis of each joint in its own frame (normalised when built): URDF `<axis '
                                 'xyz>`.'),
                        'masses': ('SVector', 'Mass of each link, kg.'),
                        'coms': ('SMatrix', "Centre of mass of each link in its joint's frame, m."),
                        'inertias': ('SMatrix',
                                     "Inertia tensor of each link about its centre of mass, in its joint's "
                                     'frame, as `(ixx, ixy, ixz, iyy, iyz, izz)`, kg·m².'),
                        'tip': ('Vector3',
                                "The tip (tool) point in the last joint's frame, m: where tip errors are "
                                'measured.'),
                        'gravity': ('Vector3',
                                    'Gravitational acceleration in the base frame, m/s² (e.g. `(0, 0, '
                                    '−9.81)`).')},
 'TrialConfig': {'period': ('f64',
                            'Control period h, s: the controller runs once per period and its torque is '
                            'held.'),
                 'substeps': ('usize',
                              'RK4 steps of the plant per control period, 1 to 65536 (so a period stays '
                              'short).'),
                 'bounds': ('Bounds', 'Divergence bounds.'),
                 'actuator': ('ActuatorConfig', 'Torque and torque-rate limits of the motors.'),
                 'sensors': ('SensorConfig', 'Noise, quantisation and delay of the measurements.'),
                 'estimator': ('EstimatorConfig',
                               'The estimator between sensors and controller (none: the controller sees the '
                               'measurements; otherwise position-only sensing, rates estimated from the '
                               'angles).'),
                 'payload': ('PayloadConfig', 'A tip mass added during the trial.'),
                 'realization': ('RealizationConfig',
                                 'Which realization this run is (a seeded perturbation of the initial states '
                                 'far below any sensor; realization 0 is exact).')}}

# Tagged enum -> kind -> (its doc, the payload: a type, a table of fields, or None).
TAGGED: dict[str, dict[str, tuple[str, Any]]] = {'ArmConfig': {'elastic': ('The elastic-joint arm (Section 3).', 'ElasticArmConfig'),
               'rigid': ('The rigid arm (Section 2).', 'RigidArmConfig')},
 'ControllerConfig': {'neuroadaptive': ('Neuroadaptive backstepping (85)–(88) on the elastic arm; schemes '
                                        'A–E are presets.',
                                        'NeuroadaptiveConfig'),
                      'model_based': ('Model-based backstepping on the elastic arm, with the plant itself as '
                                      'the model.',
                                      'ModelBasedConfig'),
                      'motor_pd': ('PD on the motor angles of the elastic arm.', 'MotorPdConfig'),
                      'rigid_neuroadaptive': ('Neuroadaptive control of the rigid arm (Section 2).',
                                              'RigidNeuroadaptiveConfig'),
                      'joint_pd': ('PD on the joint angles of the rigid arm.', 'JointPdConfig')},
 'EstimatorConfig': {'none': ('None: the controller sees the measurements as the sensors give them, rates '
                              'included.',
                              None),
                     'kalman': ('Position-only sensing, a Kalman filter per angle on the '
                                'constant-acceleration model.',
                                'KalmanConfig'),
                     'levant': ("Position-only sensing, Levant's robust exact differentiator per angle.",
                                'LevantConfig'),
                     'high_gain': ('Position-only sensing, a high-gain observer per angle.',
                                   'HighGainConfig'),
                     'model': ("Position-only sensing, an observer on the arm's model driven by the applied "
                               'torque.',
                               'ModelObserverConfig')},
 'RobustTerm': {'none': ('None: (8), (24), (39).', None),
                'min_max': ('Min-max control `d_max z/‖z‖` (14).',
                            {'d_max': ('f64', 'Bound on the modelling error, N·m.')}),
                'saturation': ('Saturation-type control `d_max z/(‖z‖ + ε)` (18).',
                               {'d_max': ('f64', 'Bound on the modelling error, N·m.')}),
                'smooth': ('Smooth robust control `d_max² z/(d_max‖z‖ + ε)` (23).',
                           {'d_max': ('f64', 'Bound on the modelling error, N·m.')}),
                'modelling_error': ('Modelling-error robust term `‖r‖z/(‖z‖ + ε)` (46), `r` from on-line '
                                    'learning (44).',
                                    None)},
 'TrajectoryConfig': {'catching': ("The paper's catching task (`docs/experiment.md`).", 'CatchingTaskConfig'),
                      'point_to_point': ('A joint-space rest-to-rest move and hold.', 'PointToPointConfig'),
                      'sampled': ('A user-supplied sampled trajectory, arrays inline.',
                                  'SampledTrajectoryConfig')}}

# Enum of plain values -> the values.
CHOICES: dict[str, list[str]] = {'BasisKind': ['cram', 'cmac', 'binary'],
 'Blend': ['quintic', 'septic'],
 'Fit': ['as_written', 'trajectory'],
 'OffsetScheme': ['uniform', 'asymmetric']}
