# CI regression thresholds for tests/e2e (hdpv_slam with config/sample.yaml,
# the default full configuration, on `hdpv_sim --preset sample --seed 3
# --length 130 --width 1024 --height 512`).
# The sample preset has the real rig's traits (ego vehicle in the panorama,
# LiDAR on one side only; ../shared/yuto/README.md) since commit "sample and CI
# sequence with the real rig": the figures before it were on a clean rig
# (ATE 0.068 m, RTE 0.231 %, RRE 0.0033 deg/m, git log of this file) and are
# not comparable.
# How they were set: the measured value (comment on each line) plus about 50 %
# headroom, so that a change which really degrades tracking fails while
# ordinary variation between library versions passes. Tighten them when the
# pipeline gets better; never loosen one to make a change pass without saying
# why in the commit.
ate_rmse_m: 0.26       # measured 0.144 m at b102c8d (landmarks under the road moved onto it; 0.116 m at 7b96424 with the local BA window 12 and the averaging z-buffer, 0.175 m before); the dropout copy (SlamE2E.CameraDropoutRejoinsTheMap) shares it: 0.172 m
rte_percent: 0.64      # measured 0.492 % at b102c8d (sub-trajectories 25..150 m; 0.424 % at 7b96424, 0.609 % before)
rre_deg_per_m: 0.0064  # measured 0.00407 deg/m at b102c8d (0.00427 at 7b96424, 0.00373 before the window and z-buffer changes, 0.00439 with the window alone)
max_abs_scale_error_percent: 0.60  # measured -0.376 % at 7b96424 (median over 50 m windows; -0.569 % before)
max_frames_lost: 0
# The ego-vehicle mask found from the sequence: the black band is 20 % of the
# panorama, the body, rack, LiDAR head and margin another ~23 % (measured 0.430).
ego_mask_fraction_min: 0.30
ego_mask_fraction_max: 0.55
# The registered LiDAR map (map_lidar.ply, lidar_map.voxel_m 0.2) against
# the one made with the reference poses: the surfaces' offset (distance to
# the reference's local plane, CloudCompare's C2C with a plane model), after
# the ATE alignment. Measured 0.0466 m median, 0.190 m 95th percentile
# (2026-12-18; the sample: 0.044 / 0.176 m, the issue's target 0.05 m median).
lidar_map_c2c_plane_median_m: 0.07
lidar_map_c2c_plane_p95_m: 0.28
