# Default tracker configuration (hppf_ros.config.TrackerConfig) as a ROS 2 params file.
# Every key of the configuration tree; the node reads the same dotted names, and
# `hppf track --config` and hppf_ros.config.load_yaml(path, 'hppf_tracker') read this file.
hppf_tracker:
  ros__parameters:
    seed: 0
    particles: 200
    algorithm: hppf
    model:
      interior_points: 24
      outline_points: 16
    observe:
      edge_threshold: 0.02
      min_blob_px: 10
      keep_largest_blob: false
      bg_risk_cameras:
      - C1
      - C2
      - C3
      - C4
      bg_log10_risk:
      - 80.0
      - 60.0
      - 30.0
      - 80.0
      bg_default_log10_risk: 0.0
      adaptive_method: mog2
      adaptive_history: 100
      adaptive_threshold: 16.0
      adaptive_learning_rate: -1.0
      adaptive_warmup_frames: 10
      foreground_blur_sigma_px: 2.0
      edge_distance_scale_px: 3.0
      colour_space: hsv
      colour_bins:
      - 8
      - 4
      - 4
    motion:
      clusters: 80
      length: 3
      apm_path: ''
      use_apm: true
      heating: 1.0
      switching_probability: 0.5
      difference_probability: 0.5
      segment_probability: 0.5
      diffusion_position_m: 0.05
      diffusion_yaw_rad: 0.05
      diffusion_spine_rad: 0.05
      diffusion_head_rad: 0.03
      diffusion_arm_rad: 0.1
      diffusion_leg_rad: 0.1
      velocity_probability: 0.75
      velocity_frames: 2
      velocity_partitions:
      - torso
      - left_arm
      - right_arm
      - head
      - left_leg
      - right_leg
      velocity_reference: 1.0
      velocity_torso_cap: 0.5
      velocity_spine_cap: 0.5
    filter:
      survival: 0.8
      velocity_gain: 1.0
      velocity_frames: 3
      nudge_scale: 0.25
      nudge_by: level
      level1_global: false
      level1_parts:
      - left_thigh
      - right_thigh
      global_weight: global
      estimate_radius_m: 0.1
      apf_layers: 5
      apf_survival_target: 0.5
      apf_beta_max: 64.0
      apf_diffusion_decay: 0.5
      lost_confidence: 0.1
      lost_frames: 5
      refine_columns:
      - root_x
      - root_y
      - root_z
      - body_yaw
      - left_hip_flexion
      - left_knee_flexion
      - right_hip_flexion
      - right_knee_flexion
      refine_rounds: 2
      refine_steps: 3
      refine_position_m: 0.04
      refine_angle_rad: 0.14
      refine_shrink: 0.6
      refine_feedback: 0.5
    likelihood:
      sharpness: 0.1
      silhouette: true
      edges: false
      colour: true
      contour_tolerance: 0.5
      occluded_penalty: 0.5
      global_scale: 0.25
      bbox_growth: 0.25
      global_samples_along: 8
      global_samples_across: 4
      dtype: float32
      facing_weight: 0.0
    # --- node-only parameters (tracker_node; hppf_ros.ros.params), not part of the core config
    cameras: []                 # namespaces (C1) or image topics (/camera1/color/image_raw); [] = every /<cam>/image_raw seen within the first second
    world_frame: world
    sync:
      mode: approximate         # approximate | exact
      queue_size: 10
      slop_s: 0.05              # approximate: longest span of a set, s
      timeout_frames: 3.0       # a camera lagging this many frame intervals is left out until it is back
    body_id: ''                 # '' = a fresh REP-155 short random id per track
    initial_pose: []            # 45 floats: 15 joints (hppf_ros.joints.JOINT_NAMES) x y z, m
    init:
      source: auto              # auto (ground truth when the frame set has it, else a given pose, else detection) | ground_truth | pose | detect
      use_ground_truth: true    # initialise from /ground_truth/joints when it is published
      wait_s: 2.0
    skeleton2d_camera: ''       # reference camera of /humans/bodies/<id>/skeleton2d; '' = the first camera
    diagnostics_period_s: 1.0
    warn_throttle_s: 5.0
    # per camera, optional (else <cam>/extrinsics, else /tf and /tf_static through each image's
    # header.frame_id), world -> <cam>_optical_frame:
    # extrinsics:
    #   C1: {translation: [x, y, z], rotation: [qx, qy, qz, qw]}
    # per camera, optional: raw (sensor_msgs/Image) or compressed (<image topic>/compressed)
    # transport:
    #   C1: compressed
