# Parameters of the adap_rpf_bridge node (tools/ros2/README.md describes each).
# Use: python3 tools/ros2/adap_rpf_bridge.py --ros-args --params-file tools/ros2/config/adap_rpf_bridge.yaml
adap_rpf_bridge:
  ros__parameters:
    # the firmware's wire.listen, and where its telemetry.address points
    firmware_address: "127.0.0.1:47800"
    telemetry_listen: "127.0.0.1:47801"
    key_file: "/etc/adap-rpf/key"        # the same pre-shared key as the firmware's
    # REP 105 frames: positions are sent in tracking_frame (odometry's frame_id);
    # people given in base_frame are transformed with the odometry pose
    tracking_frame: "odom"
    base_frame: "base_link"
    target_id: -1                        # -1 = nobody until an id arrives on target_id
    operator: ""                         # default operator name of a resume
    # freshness, as the firmware's wire.max_age_ms / wire.max_future_ms
    max_age_ms: 250
    max_future_ms: 50
    odom_max_skew_ms: 200                # odometry stamp vs people stamp
    # rates
    max_send_rate_hz: 30.0               # tracks datagrams at most this often
    telemetry_poll_hz: 50.0
    telemetry_max_age_ms: 1000
    diagnostics_rate_hz: 1.0
    cost_color_max: 50.0                 # candidate colour: green at 0 .. red at this total cost
    # the people message and its field mapping (default: visualization_msgs/MarkerArray)
    people_type: "visualization_msgs/msg/MarkerArray"
    people_list_field: "markers"
    people_id_field: "id"
    people_x_field: "pose.position.x"
    people_y_field: "pose.position.y"
    people_frame_field: "item.header.frame_id"
    people_stamp_field: "item.header.stamp"
    people_confidence_field: ""
    people_vx_field: ""                  # the person's velocity (both or neither; "" = none)
    people_vy_field: ""
    marker_namespace: ""                 # only markers of this namespace ("" = all)
