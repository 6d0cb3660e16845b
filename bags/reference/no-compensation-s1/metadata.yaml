rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    controller: pid
    duration_s: '5.0'
    estimator: tilli
    mode: lockstep
    parameter_digest: 461eb670f3fc69f1
    parameters: '{"tsm_controller": {"kind": "pid", "pid": {"kd": 0.05, "ki": 2.0,
      "kp": 2.0}, "reference": {"amplitude": 0.3}}, "tsm_estimator": {"kind": "tilli"},
      "tsm_plant": {"environment": {"A_d": 0.0}, "seed": 1}}'
    scenario: no-compensation
    seed: '1'
  duration:
    nanoseconds: 4990000000
  files:
  - duration:
      nanoseconds: 4990000000
    message_count: 4500
    path: no-compensation-s1.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 4500
  relative_file_paths:
  - no-compensation-s1.mcap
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
  - message_count: 0
    topic_metadata:
      name: /diagnostics
      offered_qos_profiles: []
      serialization_format: cdr
      type: diagnostic_msgs/msg/DiagnosticArray
      type_description_hash: 
        RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
  version: 9
