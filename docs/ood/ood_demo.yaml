models:
  - {name: pi_I, policy: outputs/demo/train/pen_in_box_pi_I/checkpoints/last/pretrained_model, repo_id: local/rtot_demo_pen_in_box, root: outputs/demo/datasets/pen_in_box_floating}
  - {name: pi_IT_a, policy: outputs/demo/rounds/pen_in_box_a/train/checkpoints/last/pretrained_model, repo_id: local/rtot_demo_pen_in_box_it_a, root: outputs/demo/rounds/pen_in_box_a/dataset}
rollouts:
  - {repo_id: local/eval_pi_I, root: outputs/ood_demo/eval_pi_I, name: pi_I}
  - {repo_id: local/eval_pi_IT_a, root: outputs/ood_demo/eval_pi_IT_a, name: pi_IT_a}
estimators: [mcd]
alpha: 0.2
ridge: 0.001
output_dir: outputs/ood_demo/mcd
