# Connect another simulator or a vehicle to the waypoint manager and the guidance
# (docs/external_plant.md). Layer it over the mission's file, e.g.:
#   smc_guidance_node --ros-args --params-file config/paper_mission.yaml \
#       --params-file config/external_plant.yaml
# The mission, T and the guidance gains come from the first file; this one says who the plant
# is and how its topics are subscribed. Node names are the executables' (remap with __node).

/**:
  ros__parameters:
    use_sim_time: true          # the plant publishes /clock (a simulator); false for a vehicle on wall-clock time
    # QoS of the state subscriptions (rclpy qos_overrides, read once at start). The defaults
    # below match any reliable publisher, volatile or transient-local (create_publisher(..., 10),
    # ros2 topic pub, most bridges). A best-effort source (PX4's DDS bridge) needs
    # reliability: best_effort here, which matches any publisher but may drop a message:
    # real-time only, lockstep waits for every tick's state and needs reliable.
    qos_overrides:
      /quad/pose:
        subscription:
          reliability: reliable     # reliable | best_effort
          durability: volatile      # volatile matches every publisher
          depth: 10                 # messages queued per subscription
      /quad/twist:
        subscription:
          reliability: reliable
          durability: volatile
          depth: 10

smc_guidance_node:
  ros__parameters:
    setpoint_consumers: [external_plant]   # -, the plant's node(s) that subscribe to both setpoint topics; the first tick waits for them

waypoint_manager_node:
  ros__parameters:
    status_consumers: [external_plant]     # -, the plant's node(s) that subscribe to /waypoints/active and /mission/status (lockstep waits for the status); the first tick waits for them
