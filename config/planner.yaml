# planner_node parameters: ros2 run rgg_ros planner_node --ros-args --params-file config/planner.yaml
# (docs/ros-interface.md). Planner settings are commented out: left out, the bundle's task
# chooses them (the value shown is Maze2D's); uncomment one to fix it for any bundle.
planner_node:
  ros__parameters:
    # shipped bundle name (maze2d-large, ...) or bundle folder path [string, configure time]
    bundle: "maze2d-large"
    # the task to plan for ('': the bundle's own); a model plans another task of its dataset (kuka-
    # stacking-conditional with the kuka-stacking bundle) [string, configure time]
    env: ""
    # named planner settings over the bundle's defaults: fast: gap-rank in about a quarter of the
    # time: 2 restorations of 4 DDIM steps per candidate instead of 10 of 8 ('': none; parameters
    # given beside it win) [string, configure time]
    preset: ""
    # planning method: diffuser, rgg, rgg+, gap-rank, batch-gap (the bundle must support it) [string,
    # configure time]
    # method: "gap-rank"
    # denoising sampler: ddpm, ddim [string, configure time]
    # sampler: "ddim"
    # ddim steps (0: every diffusion step; ddpm needs 0) [integer, configure time]
    # n_steps: 8
    # RGG: overall guidance scale (paper alpha) [double, configure time]
    # alpha: 2.0
    # gradient steps before each denoising step (Diffuser's: 2) [integer, configure time]
    # n_guide_steps: 2
    # RGG: restoration gap guidance weight (paper beta) [double, configure time]
    # beta: 1.0
    # RGG+: attribution map regularization weight (paper lambda) [double, configure time]
    # lambda: 3.0
    # RGG+: attribution method: gradcam, gradcam_relu, saliency, deeplift, deeplift_captum [string,
    # configure time]
    # attribution: "gradcam"
    # RGG+: how the attribution TV is differentiated: first_order, exact, finite_difference,
    # forward_difference (finite_ and forward_difference: exact's gradient for saliency, faster)
    # [string, configure time]
    # tv_mode: "first_order"
    # RGG / RGG+: which candidate is kept: objective, gap_and_value (objective: the lowest -J + beta G
    # + lambda TV, the official code's) [string, configure time]
    # pick: "objective"
    # gap-rank: restorations per candidate its gap is measured with (0: the domain's, Maze2D 10; at
    # most 64) [integer, configure time]
    # restorations: 0
    # gap-rank: DDIM steps of each restoration (0: the domain's, Maze2D 8) [integer, configure time]
    # restoration_steps: 0
    # where a closed-loop task reads its state: observation or joint_states (sensor_msgs/JointState,
    # joints matched by name; stacking: with block_poses paired by stamp and stacking_goal) [string,
    # configure time]
    state_input: "observation"
    # how the networks run: auto, fast, eager (fast: traced, small-batch convolution kernels; eager:
    # plain modules; auto: fast where the bundle's domain replans every control step) [string,
    # configure time]
    inference: "auto"
    # torch device of the planner's networks: auto, cpu, cuda, cuda:N, mps (auto: cuda when torch sees
    # one, else mps, else cpu); one this machine lacks is refused at configure [string, configure
    # time]
    device: "cpu"
    # the most memory the planner may need by its estimate (weights, and the activations of candidates
    # x knots x channels per U-Net level, kept for the backward pass where guidance takes gradients),
    # in MB; a configuration estimated above it is refused at configure, a plan drawing more
    # candidates than fit is refused (INVALID_INPUT); 0: half of the memory available when the node
    # configures [integer, configure time]
    max_memory_mb: 0
    # samples per plan (0: the method's default; at most 64) [integer, read for every plan]
    # n_samples: 0
    # sampling seed, the same for every plan (same request, same plan) [integer, read for every plan]
    seed: 0
    # frame of plans (global_frame, where given, overrides it); starts and goals in another frame are
    # transformed into it through TF [string, read for every plan]
    frame_id: "map"
    # as Nav2's: the frame plans are made in ('': frame_id) [string, read for every plan]
    global_frame: ""
    # as Nav2's: the robot's frame on TF; the global_frame -> robot_base_frame transform is the start
    # when no odometry has come (always with start_from_tf) [string, read for every plan]
    robot_base_frame: "base_link"
    # as Nav2's: seconds a TF lookup may reach past the newest (or before the oldest) transform
    # [double, read for every plan]
    transform_tolerance: 0.1
    # as NavFn's: meters a goal inside a wall or outside the map may move, to the nearest free goal
    # (beyond it: refused, naming the distance); a GetPlan call's own tolerance, when > 0, is used
    # instead for that call [double, read for every plan]
    tolerance: 0.0
    # plan every goal without a start from the robot's TF pose (global_frame -> robot_base_frame), as
    # Nav2 does; false: from the newest odometry, and from TF only while no odometry has come [bool,
    # read for every plan]
    start_from_tf: false
    # b: a plan whose predicted restoration gap exceeds it is flagged (WARN); 0: the gap bundle's
    # calibrated b [double, read for every plan]
    # gap_threshold: 0.0
    # rejection: draw a plan again (new seed) up to this many times while its gap exceeds
    # gap_threshold (0: off; at most 16) [integer, read for every plan]
    max_replans: 0
    # after the last replan: warn (serve the lowest-gap plan, WARN) or refuse (NO_VALID_PATH) [string,
    # read for every plan]
    on_rejection: "warn"
    # oldest start state (odometry / observation) a goal is planned from, in seconds of the node's
    # clock (0: any age) [double, read for every plan]
    max_state_age_s: 0.0
    # a goal whose start state is older than max_state_age_s: refuse (STALE_START) or warn (plan,
    # WARN) [string, read for every plan]
    on_stale_start: "refuse"
    # torch threads of the planning thread (0: torch's default, one per core; more than one only
    # contends on a busy machine) [integer, start-up only]
    torch_threads: 1
    # configure and activate at start-up, for a node run on its own; false (the default, as Nav2's
    # servers): a lifecycle manager configures and activates it [bool, start-up only]
    autostart: false
    # content hashes (sha256, comma or space separated) of the only bundles this node loads (its
    # Diffuser, gap predictor, value function); empty: any intact bundle [string, start-up only]
    trusted_bundles: ""
    # refuse set_parameters of every configure-time parameter (bundle, method, ...) in any lifecycle
    # state: only start-up values are ever loaded [bool, start-up only]
    lock_parameters: false
