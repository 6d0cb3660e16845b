rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    controller: adaptive_backstepping
    duration_s: '5.0'
    estimator: tilli
    mode: lockstep
    parameter_digest: 7bccb768d1a19820
    parameters: '{"tsm_controller": {"adaptive_backstepping": {"D_max": 0.3, "epsilon":
      0.5, "m_max": 0.08, "m_min": 0.01, "projection": true, "saturation_aware": true},
      "kind": "adaptive_backstepping"}, "tsm_estimator": {"kind": "tilli"}, "tsm_plant":
      {"environment": {"A_d": 0.0}, "seed": 1}}'
    scenario: experiment
    seed: '1'
  duration:
    nanoseconds: 4990000000
  files:
  - duration:
      nanoseconds: 4990000000
    message_count: 4500
    path: experiment-s1.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 4500
  relative_file_paths:
  - experiment-s1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 500
    topic_metadata:
      name: /clock
      offered_qos_profiles: []
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 500
    topic_metadata:
      name: /tsm/encoders
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/loadcells
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/truth
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/estimate
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/reference
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/command
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/controller/state
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 500
    topic_metadata:
      name: /tsm/plant/state
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
