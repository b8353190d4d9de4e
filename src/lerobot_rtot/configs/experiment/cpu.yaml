# One task's whole protocol on a 2-core CPU in about two hours: visuomotor (one camera at 64 px through
# ResNet-18, the paper's conditioning), the cpu training preset cut to 600 steps per policy (~14 min each),
# 20 of the 50 extended trials. Pick the task and camera on the command line:
#   rtot-experiment --config_path=configs/experiment/cpu.yaml --task=pen_in_box --camera=ee_cam
name: cpu
task: pen_in_box
camera: ee_cam
image_size: 64
demos: 60
subsets: [20, 40]
rounds: [a, b]
takeovers: 20
takeover_rollouts: 100
train_config: cpu
train_steps: 600
eval_paper: 10
eval_extended: 20
estimators: [mcd, oas]
