seed: 1  # seed of every random number generator
threads: 0  # threads: 0 = every core, 1 = none beside the caller (the trajectory is the same for any value)
log_level: "info"  # run.log: trace, debug, info, warn, error
console_log_level: "warn"  # stderr, besides the progress line: trace, debug, info, warn, error (hdpv_slam --verbose: trace)
dataset:
  path: "/work/main/data/sample"  # sequence folder (YUTO layout)
  lcp: ""  # lidar.lcp; empty: the single *.lcp below path
  ccp: ""  # camera.ccp; empty: the single *.ccp below path
  images_dir: "PanoramicImages"  # panorama folder below path
  lidar_dir: "LidarData"  # LiDAR scan folder below path
  ground_truth: ""  # ground-truth file; empty: the single GroundTruth*.txt
  opk_convention: "rx_ry_rz"  # rx_ry_rz or rz_ry_rx (R_world_from_camera)
  extra_scans: 0  # previous/next scans paired with each frame besides the nearest
  max_scan_offset_s: 0.2  # max |t_scan - t_frame| for pairing
  first_frame: 0  # first frame index used
  last_frame: -1  # last frame index used (inclusive), -1 = end
  frame_step: 1  # use every n-th frame
  on_bad_frame: "skip"  # skip | fail: broken input in the middle of a sequence
depth:
  projection:
    min_range_m: 1  # drop returns closer than this (m, range in camera frame)
    max_range_m: 120  # drop returns further than this (m)
    self_box_min: []  # vehicle-body box min corner [x, y, z] in the LiDAR frame; [] = none
    self_box_max: []  # vehicle-body box max corner [x, y, z] in the LiDAR frame; [] = none
    parallel: true  # project in parallel (cv::parallel_for_); results are identical
    surface_tolerance: 0.05  # average a pixel's returns within this relative distance of its nearest (0: nearest only)
  densifier:
    method: "interp"  # densifier: interp (RPV-SLAM bi-interpolation) or panodars (network + LiDAR)
    interp:
      radius_px: 8  # max pixel distance to a LiDAR return in each quadrant; scale with image width
      max_relative_spread: 0.1  # OR_t only where (max-min)/min of the 4 neighbours' ranges <= this
      parallel: true  # interpolate rows in parallel (identical results)
      inverse_range: false  # fit 1 / range as linear in the bearing (exact on planes) instead of range in pixels
    panodars:
      model: "data/models/panodars_net.bin"  # depth network weights (relative: to the working directory, else to the source tree)
      stages: 2  # 1 = Delaunay correction, 2 = PSO refinement + correction
      net_scale: 0.5  # network pixels per panorama pixel (at 1024 px width; scaled)
      margin_px: 32  # panorama rows above/below the LiDAR rows given to the network (at 1024 px width)
      wrap_px: 32  # panorama columns wrapped across the left/right seam (at 1024 px width)
      max_edge_px: 24  # longest trusted Delaunay edge (pixels at 1024 px width); bounds OR_t
      site_cell_px: 3  # one Delaunay site per cell of this many pixels at 1024 px width (1 = every return)
      max_relative_spread: 0.1  # (max-min)/min of a triangle's LiDAR ranges above which the network picks the vertex; 0 = off
      subpixel_sites: true  # Delaunay sites at each return's exact projection (false: at its pixel's centre)
      network_picks_edge_side: true  # in a triangle over a depth edge the network picks each pixel's side (false: such pixels leave OR_t)
      holdout_every: 5  # PSO loss: hold out every k-th LiDAR return
      pso_max_sites: 1500  # PSO loss: max correction returns
      pso_max_holdout: 400  # PSO loss: max held-out returns
      pso:
        particles: 12  # swarm size
        iterations: 8  # PSO iterations after the initial evaluation
        inertia: 0.7  # inertia weight w
        cognitive: 1.5  # cognitive weight c1 (own best)
        social: 1.5  # social weight c2 (swarm best)
        lower: -0.3  # lower bound of every coordinate
        upper: 0.3  # upper bound of every coordinate
        max_velocity: 0.5  # velocity clamp as a fraction of (upper - lower)
        start_at_origin: true  # particle 0 starts at the origin
        seed: 1  # RNG seed
      seed: 1  # seed of the hold-out and subset selection
  road:
    min_horizontal_m: 3  # returns horizontally closer than this are ignored (m)
    max_horizontal_m: 20  # returns horizontally farther than this are ignored (m)
    min_below_m: 0.5  # shallowest road depth below the camera searched (m)
    max_below_m: 6  # deepest road depth below the camera searched (m)
    bin_m: 0.05  # height histogram bin (m)
    min_returns: 100  # returns near the densest height needed for an estimate
  motion_compensation: true  # move scan points to the image time with the motion estimate
  drop_on_mask: true  # drop LiDAR returns that project onto masked pixels (the ego vehicle) before densifying
  ground_truth_depth: false  # diagnostic: depth inside OR_t from the dataset's depth_gt (simulated sequences only)
features:
  n_features: 2000  # ORB features per frame
  scale_factor: 1.2  # pyramid scale factor between levels
  n_levels: 8  # pyramid levels
  fast_threshold: 20  # FAST threshold, first pass
  min_fast_threshold: 7  # FAST threshold in cells the first pass left short
  grid_cols: 32  # grid cells across the image (feature spreading)
  grid_rows: 16  # grid cells down the image
  oversample: 3  # FAST candidates kept per cell (Harris-ranked), times the cell's share
  mask_top_fraction: 0.1  # fraction of rows at the top without features (sky)
  mask_bottom_fraction: 0  # fraction of rows at the bottom without features (vehicle)
  mask_path: ""  # optional mask PNG (non-zero = usable); empty = none
  wrap_seam: true  # detect and describe across the left/right seam
  parallel: true  # process pyramid levels in parallel (identical results)
  sky:
    enabled: true  # drop keypoints near the sky (skyline corners are not scene points)
    margin_px: 3  # distance to the sky that drops a keypoint (px at 1024 width, times scale^octave)
    blue_margin: 10  # blue sky: B >= R + this (8-bit levels)
    bright_min: 170  # clouds/haze: min(R,G,B) >= this (8-bit)
    grey_spread: 40  # clouds/haze: max(R,G,B) - min(R,G,B) <= this
    max_gradient: 24  # sky is smooth: gradient (8-bit levels per px) <= this
    seed_fraction: 0.05  # sky connects to the top rows of this fraction of the height
    connected: true  # sky must connect to the top rows; false: also sky-coloured smooth patches (reflections)
    blue_patches: true  # also blue smooth patches not connected to the sky (glass reflecting it)
  ego_mask:
    enabled: true  # find the ego vehicle's pixels from the sequence (no effect when mask_path is set)
    frames: 30  # frames spread over the sequence compared for static content
    min_coherence: 0.85  # static pixel: |sum of gradients| / sum of |gradients| >= this
    min_gradient: 3  # static pixel: mean gradient >= this (8-bit levels per px)
    dark_max: 20  # dark pixel: never brighter than this (8-bit) in any compared frame
    close_px: 6  # closing radius joining the vehicle's outline (px at 1024 width)
    margin_px: 12  # dilation of the vehicle mask (px at 1024 width)
  keypoint_sigma_px: 0.5  # keypoint position sigma at octave 0 (px, times scale_factor^octave): the bearing sigma of tracking and BA
tracking:
  search_radius_px: 10  # projection search radius (px at 1024 width, octave 0)
  search_radius_wide_px: 30  # radius of the retry search (px)
  refine_radius_px: 5  # radius of the search from the optimised pose (px)
  max_hamming: 64  # maximum descriptor distance of a match
  ratio: 0.9  # best/second-best descriptor distance ratio
  local_map_keyframes: 20  # keyframes of the local map
  min_inliers: 25  # fewer inliers and the frame is lost
  recovery_yaw_step_deg: 10  # yaw step of the recovery guesses (0: off)
  recovery_yaw_max_deg: 60  # largest yaw offset tried by the recovery
  competing_guess_min_m: 0.3  # an extra guess this far (m) from the own guess is tracked too, the one with more inliers kept (0: off)
  max_frames_between_keyframes: 8  # insert a keyframe at least this often
  min_frames_between_keyframes: 2  # frames after a keyframe before the tracked-ratio test may ask for another (keyframe_min_inliers always may)
  keyframe_tracked_ratio: 0.6  # keyframe when inliers < ratio * landmarks of the reference keyframe
  keyframe_min_inliers: 100  # keyframe when inliers fall below this
  pose:
    rounds: 4  # optimise/classify rounds
    iterations_per_round: 10  # solver iterations per round
    chi2_threshold: 5.991  # bearing inlier chi2 (2 dof)
    range_chi2_threshold: 3.841  # range inlier chi2 (1 dof)
    robust_last_round: false  # keep the Huber loss in the last round
    use_ranges: true  # use range priors where a range is given
    min_inliers: 15  # minimum inliers for success
    range_sigma_a_m: 0.05  # range sigma = a + b * range: a (m)
    range_sigma_b: 0.01  # range sigma = a + b * range: b
  relocalisation:
    enabled: true  # try to relocalise a lost frame in the map before starting a new segment
    max_lost_frames: 0  # consecutive lost frames that keep trying to relocalise before a new map segment starts
    rejoin_frames: 5  # frames after a new segment started that also try the map it left; success joins the segment to it
    covisible_candidates: 5  # covisible keyframes of the last reference keyframe tried as candidates
    place_candidates: 5  # place-recognition candidates tried (loop closing on)
    max_hamming: 64  # maximum descriptor distance of a match
    ratio: 0.8  # best/second-best descriptor distance ratio
    min_matches: 20  # descriptor matches needed before RANSAC
    ransac_iterations: 500  # largest number of P3P RANSAC samples
    inlier_px: 3  # bearing error of a RANSAC inlier (px at 1024 width)
    min_ransac_inliers: 15  # RANSAC inliers needed to track from its pose
    min_inliers: 50  # tracked inliers needed to accept the relocalisation
    bootstrap_min_inliers: 12  # RANSAC inliers that accept a segment's second frame against its only keyframe (0: off)
    two_view_min_inliers: 100  # essential-matrix inliers that pose a segment's second frame from all its feature matches with the only keyframe when P3P fails (0: off)
    two_view_ransac_iterations: 1000  # largest number of eight-point RANSAC samples
    two_view_min_depth_points: 10  # inlier ranges (LiDAR, either view) needed for the two-view baseline's length
    two_view_min_parallax_deg: 1  # parallax of an inlier whose range counts for the baseline's length (deg)
    two_view_max_scale_spread: 0.1  # largest median relative deviation of the baseline-length ratios
  lidar_bridge:
    enabled: false  # bridge gaps in the panoramas by LiDAR odometry over the scans in between
    min_missing_frames: 2  # frames with no pose since the last posed one before the next frame is bridged
    max_scans: 200  # longest gap bridged, in scans
    voxel_m: 0.2  # voxel size the scans are filtered to (m)
    min_range_m: 2.5  # returns nearer than this are left out (m)
    max_range_m: 60  # returns farther than this are left out (m)
    max_correspondence_m: 0.5  # ICP correspondence distance (m)
    max_iterations: 40  # ICP iterations per step
    inlier_m: 0.5  # distance of an aligned point that counts as an inlier (m)
    min_inlier_share: 0.5  # share of inliers a step needs
    max_rmse_m: 0.25  # largest RMS distance of a step's inliers to the target's local plane (m)
    max_step_m: 4  # largest translation of one step (m)
    max_step_deg: 15  # largest rotation of one step (deg)
    max_step_change_m: 0.2  # largest change of a step's translation from the step before (m)
    max_step_change_deg: 3  # largest change of a step's rotation from the step before (deg)
mapping:
  points:
    max_depth_range_m: 100  # maximum range of a depth-created point (m)
    num_neighbours: 5  # neighbour keyframes for triangulation
    max_hamming: 50  # maximum Hamming distance of a match
    ratio: 0.8  # ratio test between best and second-best match
    max_epipolar_sigmas: 3  # epipolar test in units of the bearing sigma
    min_baseline_m: 0.05  # skip neighbours closer than this (m)
    triangulate_features_with_range: false  # triangulate features that have a range too
    triangulation:
      min_parallax_deg: 1  # minimum parallax between rays (deg)
      max_chi2: 5.991  # per-view bearing chi2 after triangulation (2 dof)
      min_range_m: 0.1  # minimum distance from every camera (m)
      max_range_m: 1000  # maximum distance from every camera (m)
  local_ba:
    max_window_keyframes: 12  # keyframes optimised (0: all covisible)
    short_window_keyframes: 6  # keyframes optimised where the LiDAR covers the scene (short_window_min_ranged)
    short_window_min_ranged: 115  # mean features on ranged landmarks per candidate keyframe for the short window (0: never)
    min_shared: 1  # shared landmarks to join the window
    max_fixed_keyframes: 0  # fixed keyframes kept (0: all)
    use_range_priors: true  # range priors where a feature has a range
    use_up_priors: true  # roll/pitch priors where a keyframe has a measured up direction
    remove_outliers: true  # unlink outlier observations after BA
    max_landmark_range_m: 300  # erase window landmarks farther than this from all their observers (m, 0: keep)
    solver:
      max_iterations: 10  # solver iterations of the robust stage
      refine_iterations: 0  # iterations after dropping outliers, without the robust loss; 0 = skip
      max_time_s: 0  # time limit per stage (s); 0 = none (results then do not depend on load)
      chi2_threshold: 5.991  # bearing outlier chi2 (2 dof)
      range_chi2_threshold: 3.841  # range outlier chi2 (1 dof)
      use_range_priors: true  # add range priors where range > 0
      range_sigma_a_m: 0.05  # range sigma = a + b * range: a (m)
      range_sigma_b: 0.01  # range sigma = a + b * range: b
      num_threads: 1  # solver threads
      suitesparse: true  # SuiteSparse for the Schur complement (else Eigen)
  landmark_culling:
    min_found_ratio: 0.25  # cull when found/visible is below this
    min_observations: 2  # cull when fewer observations after the grace period
    grace_keyframes: 2  # keyframes after creation before the observation test
    recent_keyframes: 3  # keyframes a new landmark stays on probation
  keyframe_culling:
    redundancy_ratio: 0.9  # fraction of redundant landmarks to cull a keyframe
    min_other_observers: 3  # other keyframes needed for a landmark to be redundant
    max_range_m: 0  # only landmarks closer than this count (0: all)
  up_prior:
    enabled: true  # roll/pitch priors from vertical edges in each keyframe
    sigma_deg: 0.5  # prior sigma per keyframe (deg)
    world_up_keyframes: 50  # first keyframe measurements averaged into the world's up
    first_gate_deg: 10  # vertical gate of the first measurement, predicted from the camera's z (deg)
    vertical:
      work_width: 1024  # LSD runs on the panorama resized to this width (px)
      min_length_deg: 2  # angular length a segment needs to vote (deg)
      gate_deg: 3  # a segment votes when its plane is within this of holding the predicted up (deg)
      refine_gate_deg: 1  # the same gate around the first estimate (deg)
      refine_iterations: 2  # re-estimations with the narrow gate
      min_segments: 20  # voting segments needed for an estimate
      max_correction_deg: 3  # estimates farther than this from the prediction are refused (deg)
      max_abs_elevation_deg: 70  # only rows within this of the horizon are searched (deg)
  below_road:
    enabled: true  # resolve landmarks that lie under the road (cars ahead and repeated road paint seen as far points)
    camera_height_m: 0  # road depth below the camera (m); 0 = measure it from the LiDAR
    road_frames: 15  # frames with LiDAR whose road depths are averaged (median)
    grade: 0.1  # road slope tolerated against the camera's horizon
    margin_m: 0.5  # extra depth tolerated below the road (m)
    min_observations: 2  # test only landmarks with at least this many observations
    action: "road"  # road | erase: move a landmark under the road onto it along its ray, or drop it
  cull_keyframes: false  # erase redundant keyframes
  min_initial_landmarks: 50  # depth landmarks needed to start a map from one frame
depth_association:
  enabled: true  # run Algorithm 1 on every frame
  theta_m: 2  # rejection threshold theta (m): larger moves are refused
loop_closing:
  enabled: true  # detect and close loops
  vocabulary: ""  # vocabulary file (empty: the committed data/vocab one)
  direct_index_levels_up: 2  # guided matching under nodes this far above the words
  min_score: 0.01  # BoW score floor for a candidate
  covisible_min_score: true  # require >= lowest score of the covisible keyframes
  covisible_min_weight: 15  # shared landmarks that make a keyframe covisible
  exclude_recent_keyframes: 30  # the last N keyframes are never candidates
  min_time_gap_s: 10  # s, candidates must be at least this far in time
  cooldown_keyframes: 10  # keyframes after a closure before detecting again
  candidate_group_size: 5  # candidate + best covisible keyframes matched against
  max_verified: 3  # consistent candidates verified per keyframe
  spatial_candidates: 2  # candidates near the estimated pose verified per keyframe (0: off)
  spatial_radius_m: 5  # m, search radius of spatial candidates (constant part)
  spatial_radius_fraction: 0.05  # search radius growth per metre of path since them
  prior_radius_scale: 2  # projection window scale when starting from the estimate
  database:
    max_results: 10  # candidates returned by a query, best first
    min_common_words_ratio: 0.8  # keep keyframes sharing at least this fraction of the best candidate's common words
  consistency:
    min_consecutive: 2  # consecutive keyframes whose candidate groups must overlap before a loop is accepted
  max_hamming: 50  # descriptor match threshold (bits)
  ratio: 0.8  # best / second-best match distance
  min_matches: 12  # descriptor matches needed before RANSAC
  query_depth_first: true  # query points from its own depth where known (else from its landmarks)
  ransac:
    max_iterations: 500  # RANSAC hypotheses at most
    confidence: 0.999  # early stop once an all-inlier sample is this likely
    seed: 1  # RANSAC sampling seed
    inlier_threshold: 0.15  # m, absolute part of the inlier distance
    relative_threshold: 0.02  # fraction of the point range added to it
    min_inliers: 10  # inliers needed to accept
    min_inlier_ratio: 0.3  # inlier fraction needed to accept
    estimate_scale: true  # estimate a similarity (else rigid)
    min_scale: 0.9  # smallest accepted scale
    max_scale: 1.1  # largest accepted scale
    min_sample_area: 0.05  # m^2, smallest triangle of a minimal sample
    refine_iterations: 5  # re-fits on the inliers
  max_rotation_deg: 0  # reject larger loop rotations (0: any)
  projection_radius_px: 15  # projection check window (px at 1024 width)
  projection_max_hamming: 50  # projection check descriptor threshold (bits)
  projection_ratio: 0.8  # projection check best/second-best ratio
  min_pose_inliers: 70  # bearing inliers of the optimised query pose to accept
  structure_min_z_m: -1  # m, query camera frame (z up): pose inliers above this are on structure, not the road
  min_structure_inliers: 10  # pose inliers on structure to accept (0: no check)
  pose:
    rounds: 4  # optimise/classify rounds
    iterations_per_round: 10  # solver iterations per round
    chi2_threshold: 5.991  # bearing inlier chi2 (2 dof)
    range_chi2_threshold: 3.841  # range inlier chi2 (1 dof)
    robust_last_round: false  # keep the Huber loss in the last round
    use_ranges: true  # use range priors where a range is given
    min_inliers: 15  # minimum inliers for success
    range_sigma_a_m: 0.05  # range sigma = a + b * range: a (m)
    range_sigma_b: 0.01  # range sigma = a + b * range: b
  max_correction_m: 2  # m, largest plausible query correction (constant part)
  max_correction_fraction: 0.05  # largest plausible correction per metre of path since the candidate
  max_correction_deg: 10  # deg, largest plausible query rotation correction (constant part)
  merge_max_correction_m: 100  # m added to the plausible correction when a loop merges an unjoined map segment
  merge_max_correction_deg: 180  # deg added to the plausible rotation correction when a loop merges an unjoined map segment
  max_correction_deg_per_km: 5  # largest plausible rotation correction per km of path since the candidate (deg)
  pose_graph:
    covisibility_min_weight: 100  # shared landmarks for a covisibility edge
    use_covisibility: true  # add strong covisibility edges to the spanning tree
    use_loop_edges: true  # add edges of earlier loop closures
    new_loop_weight: 10  # information weight of the new loop's connections
    distribute_correction: true  # start from the correction spread along the path since the candidate
    bound_to_loop: false  # optimise only keyframes made since the candidate (neighbours fixed)
    keep_every: 4  # every n-th free keyframe is a vertex, the others follow by interpolation (1: all)
    solver:
      max_iterations: 20  # Levenberg-Marquardt iterations
      function_tolerance: 1e-08  # relative cost decrease that stops the solver
      parameter_tolerance: 1e-10  # relative step size that stops the solver
      num_threads: 1  # Ceres threads
      huber_delta: 0  # Huber loss on whitened edge residuals; 0 = none
      min_scale: 0.01  # smallest usable vertex scale
      max_scale: 100  # largest usable vertex scale
  loop_ba: true  # bundle adjustment over the loop's keyframes and landmarks
  ba:
    max_window_keyframes: 20  # keyframes optimised (0: all covisible)
    short_window_keyframes: 6  # keyframes optimised where the LiDAR covers the scene (short_window_min_ranged)
    short_window_min_ranged: 0  # mean features on ranged landmarks per candidate keyframe for the short window (0: never)
    min_shared: 1  # shared landmarks to join the window
    max_fixed_keyframes: 0  # fixed keyframes kept (0: all)
    use_range_priors: true  # range priors where a feature has a range
    use_up_priors: true  # roll/pitch priors where a keyframe has a measured up direction
    remove_outliers: true  # unlink outlier observations after BA
    max_landmark_range_m: 300  # erase window landmarks farther than this from all their observers (m, 0: keep)
    solver:
      max_iterations: 10  # solver iterations of the robust stage
      refine_iterations: 10  # iterations after dropping outliers, without the robust loss; 0 = skip
      max_time_s: 0  # time limit per stage (s); 0 = none (results then do not depend on load)
      chi2_threshold: 5.991  # bearing outlier chi2 (2 dof)
      range_chi2_threshold: 3.841  # range outlier chi2 (1 dof)
      use_range_priors: true  # add range priors where range > 0
      range_sigma_a_m: 0.05  # range sigma = a + b * range: a (m)
      range_sigma_b: 0.01  # range sigma = a + b * range: b
      num_threads: 1  # solver threads
      suitesparse: true  # SuiteSparse for the Schur complement (else Eigen)
  max_time_s: 0  # s, stop verifying candidates past this (0: no limit)
evaluation:
  align: "se3"  # ATE alignment: none, se3 or sim3
  association:
    max_dt: 0.01  # largest time difference of an associated pair (s)
    offset_s: 0  # added to the estimate's timestamps before matching (s)
  kitti:
    lengths: [100, 200, 300, 400, 500, 600, 700, 800]  # sub-trajectory lengths along the ground-truth path (m)
    step_frames: 10  # a sub-trajectory starts every step_frames frames
  loops:
    revisit_radius_m: 5  # m, ground-truth distance of a revisit
    min_path_gap_m: 50  # m of path between a place and its revisit
    max_gap_frames: 5  # frames a revisit event may be interrupted
    min_event_m: 8  # m, shorter revisit events are not counted
    opposite_min_deg: 135  # deg, heading difference of an opposite revisit
    same_max_deg: 45  # deg, heading difference of a same-direction revisit
    false_translation_m: 1  # m, closure translation error that makes it false
    false_rotation_deg: 3  # deg, closure rotation error that makes it false
output:
  write_map: true  # write map.ply (map points, coloured)
  write_report: true  # write report.html when ground truth exists
  write_kitti: true  # also write the trajectory in KITTI format (+ its times file)
  progress: false  # progress line on stderr
  frame: "local"  # local | utm: frame of the written trajectories and maps
lidar_map:
  enabled: false  # write map_lidar.ply (and map_lidar_gt.ply with reference poses)
  voxel_m: 0.2  # voxel edge of the downsampling (m)
  min_range_m: 1  # returns nearer than this are dropped (m)
  max_range_m: 60  # returns farther than this are dropped (m)
  vehicle_box_min: [-3, -3, -2.3]  # vehicle box in the camera frame, lower corner (m)
  vehicle_box_max: [3, 3, 0.5]  # vehicle box in the camera frame, upper corner (m)
  max_pose_gap_s: 0.5  # scans in a gap of the trajectory longer than this are left out (s)
  colour: true  # colour points from the nearest panorama
