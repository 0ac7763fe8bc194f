# Parameters of the simulated EtherCAT-style servo bridge (node servo_bridge).
#
#   servo_bridge --ros-args --params-file config/servo_bridge.yaml
#
# Joint names and position limits come from the URDF (urdf_path; empty =
# the package's urdf/toas_9dof.urdf): set joint_names, position_min_rad or
# position_max_rad here to override them. Every list has one value per joint.
servo_bridge:
  ros__parameters:
    urdf_path: ""
    # Hardware limits at which the simulated actuators saturate. They equal
    # the paper's joint limits (Eq. 40), so a command stream that respects
    # the `simulation` limit set is followed and one that breaks it (TMP)
    # lags behind with real tracking error.
    velocity_limit_rad_s: [0.8, 0.8, 0.9, 0.9, 0.9, 0.9, 1.0, 1.0, 1.0]
    acceleration_limit_rad_s2: [2.0, 2.0, 3.0, 3.0, 3.0, 3.0, 5.0, 5.0, 5.0]
    # Paper Section 5: velocity loop of 18 Hz bandwidth, 1 kHz encoders,
    # commands at 200 Hz.
    velocity_bandwidth_hz: 18.0
    # Position-loop gain (1/s); 0.0 = 2*pi*18/4, the critically damped loop.
    position_gain_1_s: 0.0
    # Velocity feed-forward gain in [0, 1]: the share of the commanded
    # velocity (/joint_commands velocity, interpolated) added to the position
    # loop's output, as CSP drives do with the velocity offset (0x60B1).
    # 1.0: no steady lag on a constant-velocity ramp; 0.0: a lag of v / Kp.
    velocity_feedforward: 1.0
    servo_rate_hz: 1000.0
    command_rate_hz: 200.0
    joint_state_rate_hz: 200.0
    # /tf from each joint state (Pinocchio FK), /robot_description and
    # /tf_static once (latched): what RViz and Foxglove need to draw the arm.
    publish_tf: true
    diagnostics_rate_hz: 10.0
    # Faults. The watchdog arms with the first command after ~/enable and
    # trips when the stream stops for longer than the timeout while the
    # last command still moves (|velocity| > watchdog_rest_velocity_rad_s);
    # watchdog_trip_at_rest: true makes any gap trip.
    # 250 ms: fifty command periods. The simulation runs in non-real-time
    # Python processes on a shared virtual machine, where whole-machine
    # stalls of ~150 ms were measured; a real EtherCAT drive would use a few
    # cycles.
    watchdog_timeout_s: 0.25
    watchdog_trip_at_rest: false
    watchdog_rest_velocity_rad_s: 0.001
    following_error_limit_rad: 0.1
    # Command timing. dc: a distributed-clock model, as with EtherCAT DC:
    # each command is applied at the servo cycle its header.stamp belongs to
    # (servo time = the system clock on a 1 ms grid), so host stalls delay
    # publication, not physics. The servo cycle runs dc_buffer_s behind the
    # system clock, so stalls of the bridge process up to that long change
    # nothing; joint states carry their cycle's servo time as stamp. A
    # command sent more than late_window_s after its stamp (or arriving after
    # its cycle) is a missed frame: counted (commands_late) while the drive
    # extrapolates one period then stands still (missed_frame: extrapolate)
    # or holds the last setpoint (hold). wall: commands are queued on arrival
    # and the servo cycle follows the wall clock (host jitter shows in the
    # physics).
    clock: dc
    late_window_s: 0.01
    dc_buffer_s: 0.1
    missed_frame: extrapolate
    # CiA 402 object 0x605A: 2 = quick stop ramp, then Switch On Disabled;
    # 6 = quick stop ramp, stay in Quick Stop Active.
    quick_stop_option_code: 2
    stop_all_on_fault: true
    # Home configuration (rad), joint1..joint9: toas_planner.kinematics.robot.HOME_CONFIGURATION.
    initial_position_rad: [-0.3542434936414103, 0.07786586845849433, -0.1066806624226686,
                           0.5667360714080567, 0.42657799570034277, 0.5775831842253818,
                           0.26436942971225547, 0.4311179455066479, -0.48596145263429996]
