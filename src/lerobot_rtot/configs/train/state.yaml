# The state lane: a small diffusion policy on observation.state (--robot.state=tcp) and the task's
# observation.environment_state (--robot.env_state=true), no cameras; trains in minutes on two CPU cores
# because rtot-train reads a camera-less dataset from memory (num_workers 0: no worker beside the model's
# two threads). The paper's structure otherwise: DDPM, 2 observation steps, horizon 16, 8 actions executed.
policy:
  type: diffusion
  device: cpu
  push_to_hub: false
  pretrained_backbone_weights: null
  n_obs_steps: 2
  horizon: 16
  n_action_steps: 8
  down_dims: [32, 64, 128]
  noise_scheduler_type: DDPM
  num_train_timesteps: 100
  num_inference_steps: 100
  optimizer_lr: 3.0e-4
  scheduler_warmup_steps: 200
  normalization_mapping: {VISUAL: MEAN_STD, STATE: MIN_MAX, ENV: MIN_MAX, ACTION: MIN_MAX}
steps: 6000
batch_size: 64
num_workers: 0
save_freq: 6000
log_freq: 200
env_eval_freq: 0
wandb:
  enable: false
