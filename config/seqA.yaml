# hdpv_slam on YUTO MMS Sequence A (real data: download it yourself and point
# dataset.path at the "Sequence A" folder, or pass --dataset DIR).
# The released panoramas are 2000x1000. Tracking radii are given for a
# 1024-px-wide panorama and scale with the width; the interpolation radius is
# in pixels of the image, so it is doubled here (PanoDARS's pixel options scale
# with the width by themselves).
seed: 1
dataset:
  path: /data/yuto/Sequence A      # edit, or use --dataset
  opk_convention: rx_ry_rz         # YUTO does not document it; rz_ry_rx is the other choice
depth:
  densifier:
    method: panodars               # the paper's best: PanoDARS with theta = 2 m
    interp:
      radius_px: 16
depth_association:
  enabled: true
  theta_m: 2.0
loop_closing:
  enabled: true
evaluation:
  align: se3
  kitti:
    lengths: [100, 200, 300, 400, 500, 600, 700, 800]   # the KITTI devkit / paper definition
# Sequence A is 324 m: only the 100..300 m sub-trajectories exist.
