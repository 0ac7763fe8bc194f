# Parameters of the planner node (node name toas_planner).
#
#   planner_node --ros-args --params-file config/toas_planner.yaml
#
# Empty paths mean "the file shipped in the package share directory".
toas_planner:
  ros__parameters:
    urdf_path: ""                 # default: urdf/toas_9dof.urdf
    tool_frame: tool0
    base_frame: base_link         # frame of ~/path
    joint_limits_file: ""         # default: config/joint_limits.yaml (named sets)
    default_limits: simulation    # used when a request leaves `limits` empty
    # End-effector limits [v_max m/s, a_max m/s^2, j_max m/s^3] per joint-limit
    # set come from config/planner.yaml; to override one set here, e.g.
    #   end_effector_limits:
    #     simulation: [0.2062, 1.0, 10.0]
    # TOAS may exceed v_max where the joints allow it (that is where its
    # speed-up comes from); true keeps v_max as a hard cap.
    cap_at_v_max: false
    woa:
      # Whale optimiser of every toas_paper segment search, and of a toas one
      # whose seed grids found no feasible seed (after a seed toas runs
      # config/woa.yaml's seeded_iterations, default 0: no WOA).
      agents: 0                   # 0 = config/woa.yaml default
      iterations: 0               # 0 = config/woa.yaml default
      seed: 0                     # for a request whose `seed` is 0 (0: as `toas plan`)
    sample_period: 0.005          # Ts (s): one trajectory point, one command
    # Tool orientation used when a request's quaternion is all zero
    # [x, y, z, w]: tool z-axis along +x (rotation of +90 deg about y).
    default_orientation: [0.0, 0.7071067811865476, 0.0, 0.7071067811865476]
    # Start configuration of the closed-loop IK (rad); empty = the robot's
    # home configuration (toas_planner.kinematics.robot.HOME_CONFIGURATION).
    home_configuration: []
    # One bag directory per execution below this directory ("" = no bags).
    bag_directory: bags
    # Time (s) /joint_states keep being recorded after the last command.
    settle_time: 0.5
    # Each 200 Hz command is stamped with the servo cycle it is due and sent
    # this long (s) before it: a send delayed by less than the lead (plus the
    # servo bridge's late_window) still reaches the drives in its cycle. The
    # drives' buffer, as with EtherCAT DC: a stop or speed change takes effect
    # from the first command not yet sent, i.e. this much later.
    command_lead: 0.1
    # Requests beyond these sizes are refused rather than allowed to
    # exhaust memory.
    max_control_points: 2000
    max_samples: 400000           # 2000 s of trajectory at 200 Hz
    # Planning runs in a worker process with this deadline (s) and address-
    # space limit (MB); past either the request fails (`timeout`, `resources`)
    # and the node keeps serving with a fresh worker.
    planning_timeout: 10.0
    planning_memory_limit_mb: 3000
    # Plan requests waiting for the worker beyond this many are refused at
    # once with `busy: queue full`; the others are answered in order.
    plan_queue_depth: 32
    # Sanity bounds of a requested path, checked before any numerics; each
    # rejection names the field.
    path_bounds:
      workspace_min: [-4.0, -4.0, -4.0]   # m, base frame: every control point
      workspace_max: [4.0, 4.0, 4.0]
      max_degree: 7
      min_knot_domain: 1.0e-6             # knots[-1] - knots[0]
      max_knot_domain: 1.0e+6
      max_abs_knot: 1.0e+6
      min_knot_span_ratio: 1.0e-9         # shortest non-empty span / domain
      max_weight_ratio: 1.0e+6            # max(weights) / min(weights)
      min_path_length: 1.0e-4             # m
    # Execution needs the drives' feedback: every drive must report Operation
    # Enabled (bridge diagnostics) before streaming, and while streaming the
    # stream stops with an ERROR when /joint_states are older than
    # feedback_timeout (s) or a joint is further than feedback_max_error_rad
    # from its command. false streams open-loop (tests without a bridge).
    require_drive_feedback: true
    feedback_timeout: 1.0
    feedback_max_error_rad: 0.5
    # execute_path goals: a new goal while one runs is rejected (`reject`) or
    # stops the running one and starts after it (`replace`); a goal's 0
    # tolerances take these (m): the measured tool's distance to the path
    # while executing, and to the path's end at the end.
    preemption: reject
    path_tolerance: 0.05
    goal_tolerance: 0.005
