# Who decides when to take over, on trousers (issue 31, item 3; pen's: pen_who_decides.yaml): round a on the same
# π_I^20 and trials, the operator's own judgement (today's defaults) against takeovers the policy's own live score
# asks for (plan_loss, the operator only then), on the diagnosis seed 1100 (trousers_grasps' seeds; never the
# seeds that confirm, 1200 on).
#   rtot-diagnose --config_path=configs/diagnosis/trousers_who_decides.yaml
# Results: docs/results/takeover_diagnosis/trousers_who_decides/
experiment: state
task: trousers_fold
seeds: [1100]
round: a
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--demos=40", "--subsets=[20]", "--rounds=[a]"]  # D_I^40 the whole collection: π_I^20 and π_I^40
output_dir: outputs/diagnosis/trousers_who_decides
variants:
  default:
    tests: "the operator's own judgement (today's defaults)"
  score_asks:
    tests: "the policy's own score asks (plan_loss over its threshold), the operator only then"
    flags: ["--round_detector=plan_loss", "--operator={own_judgement: false}"]
