# The paper's scale: 96 px, the gpu training preset (LeRobot's full diffusion U-Net, 100 000 steps × 64),
# all 50 extended trials. Training runs on CUDA; the rollouts run the policy on the CPU.
#   rtot-experiment --config_path=configs/experiment/gpu.yaml --task=rice_scoop --camera=scene_cam
name: gpu
task: pen_in_box
camera: ee_cam
image_size: 96
demos: 60
subsets: [20, 40]
rounds: [a, b]
takeovers: 20
takeover_rollouts: 200
train_config: gpu
eval_paper: 10
eval_extended: 50
eval_device: cuda
estimators: [mcd, oas, ledoit_wolf]
