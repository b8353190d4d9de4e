# The paper's scale on one GPU: DDPM diffusion policy, 2 observation steps, one camera (512 image features)
# + pose, LeRobot's default U-Net. Multi-GPU: `accelerate launch --multi_gpu --num_processes=N -m
# lerobot_rtot.scripts.train --config_path=configs/train/gpu.yaml ...` (batch_size is per process).
policy:
  type: diffusion
  device: cuda
  push_to_hub: false
  pretrained_backbone_weights: null
  use_group_norm: true
  n_obs_steps: 2
  horizon: 16
  n_action_steps: 8
  down_dims: [512, 1024, 2048]
  spatial_softmax_num_keypoints: 256
  noise_scheduler_type: DDPM
  num_train_timesteps: 100
  num_inference_steps: 100
steps: 100000
batch_size: 64
num_workers: 8
save_freq: 20000
log_freq: 200
env_eval_freq: 0
wandb:
  enable: false
