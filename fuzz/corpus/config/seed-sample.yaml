# hdpv_slam on the generated sample sequence (scripts/demo.sh makes it in data/sample).
# Every key not given here keeps its documented default; see config_effective.yaml
# of any run for the full list.
seed: 1
dataset:
  path: ../data/sample
depth:
  densifier:
    method: interp
depth_association:
  enabled: true
  theta_m: 2.0
evaluation:
  align: se3
  kitti:
    # The sample is ~250 m: the devkit's 100..800 m do not fit, use shorter sub-trajectories.
    lengths: [25, 50, 75, 100, 125, 150]
