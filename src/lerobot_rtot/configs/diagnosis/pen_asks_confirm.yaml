# Confirmation, not diagnosis: takeovers asked for by the policy's own score (plan_loss, chosen on the diagnosis
# seeds 1000 and 1001: configs/diagnosis/pen_who_decides.yaml, pen_round_b.yaml) on the seeds that confirmed
# today's defaults, against the default run of each (docs/results/pen_in_box_state/round_b/, linked as
# seed_<S>/default); nothing was chosen on these seeds.
#   rtot-diagnose --config_path=configs/diagnosis/pen_asks_confirm.yaml                      # π_IT^b's table
#   rtot-diagnose --config_path=configs/diagnosis/pen_asks_confirm.yaml --report_only=true --round=a \
#     --report_dir=outputs/diagnosis/pen_asks_confirm/report_a                                # π_IT^a's
# Results: docs/results/pen_in_box_state/score_asks/
experiment: state
task: pen_in_box
seeds: [1300, 1301]
round: b
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--subsets=[20, 30, 40]"]  # the default runs' (π_I^30 on the curve)
output_dir: outputs/diagnosis/pen_asks_confirm
variants:
  default:
    tests: "today's defaults: the operator's own judgement"
  score_asks:
    tests: "the policy's own score asks (plan_loss over its threshold), the operator only then, both rounds"
    flags: ["--round_detector=plan_loss", "--operator={own_judgement: false}"]
