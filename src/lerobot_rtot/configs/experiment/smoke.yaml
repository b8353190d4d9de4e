# The plumbing end to end in minutes (the README's main job): every stage of the protocol at toy size.
# The policies learn nothing at 4 training steps; the numbers only show that each stage ran.
name: smoke
task: pen_in_box
camera: ee_cam
image_size: 64
demos: 4
subsets: [2, 3]
rounds: [a, b]
takeovers: 1
takeover_rollouts: 4
train_config: tiny
train_steps: 4
eval_paper: 1
eval_extended: 2
eval_workers: 2  # as the state lane evaluates: two stages at once, a worker process each
train_workers: 2  # and trains: two trainings at once, one torch thread each, round a beside them
estimators: [mcd, oas]
bootstrap: 500
