# The main job (`make demo`): scripted demonstrations of each task, recorded and replayed.
# Any field can be overridden on the command line, e.g. --episodes=10 --embodiment=panda.
tasks: [pen_in_box, trousers_fold, rice_scoop]
embodiment: floating
episodes: 3
image_size: 96
output_dir: outputs/demo
overwrite: true
