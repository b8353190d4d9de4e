# Takeovers asked for by the policy's own score (plan_loss, chosen on pen's and trousers' diagnosis seeds:
# pen_who_decides.yaml, pen_round_b.yaml, trousers_who_decides.yaml) against the operator's own judgement on rice,
# round a, on the seeds of rice's default confirmation (docs/results/rice_scoop_state/patience_fixed/); nothing
# was chosen on rice.
#   rtot-diagnose --config_path=configs/diagnosis/rice_asks_confirm.yaml
experiment: state
task: rice_scoop
seeds: [1300, 1301]
round: a
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--state=tilt", "--demos=40", "--subsets=[20]", "--rounds=[a]"]  # as patience_fixed
output_dir: outputs/diagnosis/rice_asks_confirm
variants:
  default:
    tests: "the operator's own judgement (today's defaults)"
  score_asks:
    tests: "the policy's own score asks (plan_loss over its threshold), the operator only then"
    flags: ["--round_detector=plan_loss", "--operator={own_judgement: false}"]
