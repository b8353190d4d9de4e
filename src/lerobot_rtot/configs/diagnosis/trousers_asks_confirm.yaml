# Confirmation, not diagnosis: takeovers asked for by the policy's own score (plan_loss, chosen on trousers'
# diagnosis seed 1100: configs/diagnosis/trousers_who_decides.yaml, and on pen's 1000/1001) against the operator's
# own judgement, round a on fresh seeds; nothing was chosen on 1200 or 1201 for this comparison.
#   rtot-diagnose --config_path=configs/diagnosis/trousers_asks_confirm.yaml
# Results: docs/results/trousers_fold_state/score_asks/
experiment: state
task: trousers_fold
seeds: [1200, 1201]
round: a
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--demos=40", "--subsets=[20]", "--rounds=[a]"]  # as the diagnosis: D_I^40 the whole collection
output_dir: outputs/diagnosis/trousers_asks_confirm
variants:
  default:
    tests: "the operator's own judgement (today's defaults)"
  score_asks:
    tests: "the policy's own score asks (plan_loss over its threshold), the operator only then"
    flags: ["--round_detector=plan_loss", "--operator={own_judgement: false}"]
