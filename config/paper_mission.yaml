# The paper's mission (Section 4.2) with the paper's vehicle (Table 1) and controller (Table 2).
# A ROS 2 parameter file: `ros2 run <pkg> <node> --ros-args --params-file config/paper_mission.yaml`
# gives each node its section plus the shared `/**` one. The offline runner reads the same file.
# Values the paper does not give are ours and say so.

/**:
  ros__parameters:
    use_sim_time: true
    sampling_time: 0.1          # s, guidance period T (Table 2)
    attitude_rate: 500.0        # Hz, attitude PD loop and published-state rate (ours: the lowest whole divisor of physics_rate whose 1000-mission band and TV(u) medians are within 3 points / 5 % of 1 kHz, scripts/inner_loop_study.py; T a whole number of its steps)
    gravity: 9.81               # m/s^2, magnitude g of g_G = [0, 0, -g] (eq. 1)
    lockstep: true              # true: every node waits for the input stamped with the step it serves (deterministic)
    peer_timeout: 3.0           # s of wall time an awaited input may be missing before the silent node is named

quad_sim_node:
  ros__parameters:
    mass: 1.0                               # kg, m (Table 1)
    inertia: [0.0171, 0.0171, 0.0286]       # kg m^2, diagonal of J (Table 1)
    arm_length: 0.2                         # m, frame radius l, "plus" layout (Table 1)
    motor_time_constant: 0.01               # s, first-order motor-drive lag (Table 1); 0 = no lag (ablation)
    max_rotor_speed: 10000.0                # rpm, omega_max (Table 1)
    thrust_coefficient: 3.13e-5             # N s^2, k_f: rotor thrust k_f omega^2 (Table 1)
    moment_coefficient: 7.5e-7              # N m s^2, k_t: rotor drag moment k_t omega^2 (Table 1)
    physics_rate: 1000.0                    # Hz, RK4 integration rate (ours)
    wind_force_min: [-0.2, -0.2, -0.15]     # N, lower truncation bound of F_G^d (Table 2, eq. 3)
    wind_force_max: [0.2, 0.2, 0.15]        # N, upper truncation bound of F_G^d (Table 2, eq. 3)
    wind_covariance: [0.01, 0.01, 0.005625] # N^2, diagonal of Q of the untruncated Gaussian (Section 4.1)
    wind_period: 0.1                        # s, wind resampling period, zero-order hold (ours: = T)
    wind_model: gaussian                    # -, gaussian: truncated Gaussian (Section 4.1); gust, slow: stress models inside the bounds (ours)
    seed: 0                                 # wind random seed (numpy PCG64)
    initial_position: [0.0, 0.0, 0.0]       # m, start at rest at point O (Section 4.2)
    initial_yaw: 0.0                        # rad
    ideal_attitude: false                   # -, true: body = attitude setpoint, thrust = command at once (Assumption 1; ablation, offline only)
    ground_contact: true                    # -, false: no ground at z = 0 (ablation)
    # What the guidance and the PD read (quad_sim/measurement.py, ours): all off = the true state.
    position_noise_std: [0.0, 0.0, 0.0]     # m, std per world axis of the white noise on /quad/pose's position
    velocity_noise_std: [0.0, 0.0, 0.0]     # m/s, std per world axis of the white noise on /quad/twist's velocity
    position_bias_std: [0.0, 0.0, 0.0]      # m, stationary std per axis of the Gauss-Markov position bias
    position_bias_time_constant: 60.0       # s, its correlation time
    velocity_bias_std: [0.0, 0.0, 0.0]      # m/s, stationary std per axis of the Gauss-Markov velocity bias
    velocity_bias_time_constant: 60.0       # s, its correlation time
    measurement_delay: 0                    # observation periods /quad/pose and /quad/twist lag (stamped when published)
    attitude_noise_std: [0.0, 0.0, 0.0]     # rad, std per body axis of the small rotation on /quad/odometry's attitude
    body_rate_noise_std: [0.0, 0.0, 0.0]    # rad/s, std per body axis of the white noise on /quad/odometry's body rates
    observation_rate: 10.0                  # Hz, /quad/pose and /quad/twist (ours: 1/T, what the guidance reads); /quad/odometry is at attitude_rate
    clock_rate: 10.0                        # Hz, /clock (ours: 1/T, every node on sim time wakes for it); each period a whole number of attitude steps
    realtime_factor: 1.0                    # sim s per wall s, pace of the real-time mode (lockstep false)
    max_duration: 120.0                     # s of sim time; an unfinished mission then fails (exit 1)
    stop_on_mission_complete: true          # stop and exit 0 when /mission/status says complete
    peer_grace_period: 30.0                 # s of wall time the run waits for a missing node before it gives up (exit 3)
    wait_for_nodes: [waypoint_manager_node, smc_guidance_node, attitude_pd_node]  # up before step 0
    wait_for_recorder: false                # true: start once /mcap_recorder/ready (run_mission.sh sets it)

waypoint_manager_node:
  ros__parameters:
    # m, flat list x1 y1 z1 x2 y2 z2 ...: w1..w5 of Section 4.2
    waypoints: [0.0, 0.0, 3.0,  3.0, 0.0, 3.0,  3.0, 3.0, 3.0,  6.0, 3.0, 3.0,  6.0, 3.0, 0.0]
    detection_radius: 0.5       # m, lambda of the detection sphere (Table 2, eq. 19)
    settle_speed: 0.1           # m/s, mission complete once inside the last sphere below this speed (ours)
    settle_time: 1.0            # s, ... for this long (ours)
    progress_file: ''           # -, file kept after every detection so a restarted node resumes ('' = none; run_mission.sh sets one)
    status_consumers: []        # -, nodes that must hear /waypoints/active and /mission/status before the first tick (ours: none, the guidance catches up from the history)

smc_guidance_node:
  ros__parameters:
    mass: 1.0                                   # kg, model mass m of eqs. 5, 11, 15-16 (Table 1)
    disturbance_force_min: [-0.2, -0.2, -0.15]  # N, F^d_min (Table 2, eq. 3)
    disturbance_force_max: [0.2, 0.2, 0.15]     # N, F^d_max (Table 2, eq. 3)
    convergence_steps: [60, 60, 60]             # samples of T, tau of eq. 21 (Table 2 lists 60)
    yaw_reference: 0.0                          # rad, heading of the attitude setpoint (Section 3.5)
    control_input_limit: [0.0, 0.0, 0.0]        # m/s^2, |u_i| bound per axis, 0 = no bound (Fig. 8; off)
    max_tilt: 0.0                               # rad, bound on the thrust vector's tilt, 0 = no bound (off)
    thrust_min: 0.0                             # N, lower bound on |F_bar| (0 = none)
    thrust_max: 0.0                             # N, upper bound on |F_bar|, 0 = no bound (off)
    controller: smc                             # smc: the paper's law; pid: the cascaded PID baseline below (ours)
    # Cascaded PID baseline (smc_guidance/cascaded_pid.py), used with controller: pid. PX4's defaults
    # (mc_pos_control) except pid_xy_p and the speed limits, tuned for this vehicle at T = 0.1 s.
    pid_xy_p: 0.5                               # 1/s, horizontal position gain (ours, tuned; PX4 MPC_XY_P 0.95)
    pid_z_p: 1.0                                # 1/s, vertical position gain (PX4 MPC_Z_P default)
    pid_xy_vel_p: 1.8                           # 1/s, horizontal velocity gain (PX4 MPC_XY_VEL_P_ACC default)
    pid_z_vel_p: 4.0                            # 1/s, vertical velocity gain (PX4 MPC_Z_VEL_P_ACC default)
    pid_xy_vel_i: 0.4                           # 1/s^2, horizontal velocity integral gain (PX4 MPC_XY_VEL_I_ACC default)
    pid_z_vel_i: 2.0                            # 1/s^2, vertical velocity integral gain (PX4 MPC_Z_VEL_I_ACC default)
    pid_xy_vel_d: 0.2                           # -, horizontal derivative gain on the velocity change per tick (PX4 MPC_XY_VEL_D_ACC default)
    pid_z_vel_d: 0.0                            # -, vertical derivative gain (PX4 MPC_Z_VEL_D_ACC default)
    pid_xy_vel_max: 0.42                        # m/s, horizontal speed bound (ours: the SMC's mission time; PX4 MPC_XY_VEL_MAX 12)
    pid_z_vel_max_up: 0.42                      # m/s, climb-rate bound (ours; PX4 MPC_Z_VEL_MAX_UP 3)
    pid_z_vel_max_dn: 0.42                      # m/s, descent-rate bound (ours; PX4 MPC_Z_VEL_MAX_DN 1.5)
    pid_xy_int_limit: 2.0                       # m/s^2, clamp of each horizontal integrator (ours)
    pid_z_int_limit: 9.81                       # m/s^2, clamp of the vertical integrator (PX4 PositionControl: g)
    setpoint_consumers: [attitude_pd_node]      # -, nodes that must hear the setpoints before the first tick is computed (ours: a restart waits for them)

attitude_pd_node:
  ros__parameters:
    kp: 40.0                        # N m/rad, proportional gain K_p (Section 4.1)
    kd: 2.0                         # N m s/rad, derivative gain K_d (Section 4.1)
    torque_limit: [1.0, 1.0, 0.1]   # N m, saturation of the PD torque per body axis (ours: within the hover envelope)
    setpoint_timeout: 0.5           # s of sim time without setpoints before the failsafe hold (real-time mode; as PX4 offboard)
    hover_thrust: 9.81              # N, thrust of the failsafe hold: m g (Table 1)
    setpoint_latency_warning: 0.03  # s of sim time, setpoint stamp to first use, above which the PD warns (real-time mode)
