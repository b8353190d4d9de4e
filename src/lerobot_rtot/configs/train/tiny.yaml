# Plumbing only (tests, smoke runs): a few steps of a very small diffusion policy; it learns nothing.
#   rtot-train --config_path=configs/train/tiny.yaml --dataset.repo_id=... --dataset.root=... --output_dir=...
# (lerobot-train takes the same file.) The paper's structure at toy size: DDPM, 2 observation steps.
policy:
  type: diffusion
  device: cpu
  push_to_hub: false
  pretrained_backbone_weights: null
  n_obs_steps: 2
  horizon: 8
  n_action_steps: 4
  down_dims: [32, 64]
  diffusion_step_embed_dim: 32
  spatial_softmax_num_keypoints: 16
  noise_scheduler_type: DDPM
  num_train_timesteps: 20
  num_inference_steps: 4
steps: 4
batch_size: 4
num_workers: 0
save_freq: 4
log_freq: 1
env_eval_freq: 0
wandb:
  enable: false
