# CI regression thresholds for tests/e2e (hdpv_slam with config/sample.yaml,
# the default full configuration, on `hdpv_sim --preset sample --seed 3
# --length 130 --width 1024 --height 512`).
# How they were set: measured values on that sequence (see the comment on each
# line), plus headroom of about 50% so that a change which really degrades
# tracking fails while ordinary variation between library versions passes.
# Tighten them when the pipeline gets better; never loosen one to make a
# change pass without saying why in the commit.
ate_rmse_m: 0.09       # measured 0.0582 m (2026-12-14, loop closing on, no loop closed); 0.0477 m (2026-12-16, curvature-bounded driving line); 0.0469 m (2026-12-16, drifting clouds); 0.0516 m (session 4 clean-clone CI; session 3's binary gives the same on that sequence); 0.0623 m (session 5: pyramid coordinates fixed, sky mask); 0.0530 m (session 6); 0.0682 m (session 7: keypoint sigma 0.5 px, 70 keyframes)
rte_percent: 0.30      # measured 0.190 % (sub-trajectories 25..150 m); 0.204 % (2026-12-16); 0.243 % (drifting clouds); 0.230 % (session 4); 0.228 % (session 5); 0.244 % (session 6); 0.231 % (session 7)
rre_deg_per_m: 0.0050  # measured 0.00551 deg/m; 0.00567 (2026-12-16); 0.00510 (drifting clouds); 0.00532 (session 4); 0.00559 (session 5); 0.0048 (session 6); 0.00330 (session 7: tightened from 0.0085)
max_frames_lost: 0
