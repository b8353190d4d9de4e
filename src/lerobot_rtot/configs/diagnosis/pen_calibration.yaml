# Where the asking score is calibrated (issue 31): round a at the asked default (plan_loss's threshold from every
# frame of the held-out D_I^20 episodes) against plan_loss calibrated where it is taken live (the frames where
# π_I^20 plans, in every episode of D_I^20: a trial's opening plan among them, whose loss runs high). Diagnosis
# seeds; fresh ones confirm what it picks.
#   rtot-diagnose --config_path=configs/diagnosis/pen_calibration.yaml
experiment: state
task: pen_in_box
seeds: [1000, 1001]
round: a
flags: ["--demos=40", "--subsets=[20]", "--rounds=[a]"]  # D_I^40 the whole collection, as pen_in_box.yaml
output_dir: outputs/diagnosis/pen_calibration
variants:
  default:
    tests: "the asked default: plan_loss calibrated on the held-out episodes' frames, every one"
  plans:
    tests: "plan_loss calibrated on the frames where the policy plans, in every training episode"
    flags: ["--round_detector_calibration=plans"]
