# A visuomotor policy this 2-core CPU trains in hours: the paper's conditioning (2 observation steps, one
# camera through ResNet-18 with 256 spatial-softmax keypoints = 512 image features, plus the pose) with a
# smaller denoising U-Net and small images (record with --robot.image_size=64..96).
policy:
  type: diffusion
  device: cpu
  push_to_hub: false
  pretrained_backbone_weights: null  # nothing downloads at run time
  use_group_norm: true  # the standard choice without pretrained BatchNorm statistics
  n_obs_steps: 2
  horizon: 16
  n_action_steps: 8
  down_dims: [64, 128, 256]
  spatial_softmax_num_keypoints: 256
  noise_scheduler_type: DDPM
  num_train_timesteps: 100
  num_inference_steps: 20
  scheduler_warmup_steps: 200
steps: 3000
batch_size: 32
num_workers: 1
save_freq: 1000
log_freq: 100
env_eval_freq: 0
wandb:
  enable: false
