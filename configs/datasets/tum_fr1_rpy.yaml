# TUM RGB-D freiburg1_rpy, first 250 frames (see ../shared/data/README.md). The path is relative
# to the folder slamperf runs in: the repository's root.
#   slamperf run kfusion --config configs/datasets/tum_fr1_rpy.yaml --config configs/slambench_kfusion.yaml
dataset: tum:../shared/data/tum/fr1_rpy_250
params:
  camera: [517.3, 516.5, 318.6, 255.3]  # freiburg1 fx, fy, cx, cy (distortion: the option undistort)
