# Trousers folding with pen's two strongest variants (docs/results/takeover_diagnosis/pen_in_box/): the state
# lane's round a on two seeds: the operator that finishes the trial, and the data control (D_I^20 plus as many
# demonstration frames as the default round's operator frames, counted after it ran, as pen's were).
#   rtot-diagnose --config_path=configs/diagnosis/trousers_fold.yaml
# Results: docs/results/takeover_diagnosis/trousers_fold/
experiment: state
task: trousers_fold
seeds: [1000, 1001]
# the operator (handing back at progress) and the natural share of takeover samples pinned: the defaults when
# these rows ran, so they rerun as they ran
flags: ["--round_detector=null", "--demos=40", "--subsets=[20]", "--rounds=[a]", "--operator={own_judgement: true, handback: progress, max_takeover_s: 12.0}",
        "--takeover_share=null"]
output_dir: outputs/diagnosis/trousers_fold
variants:
  default:
    tests: the protocol as it is (the operator hands back 0.5 s after progress)
  op_finish:
    tests: "the operator: once in, finishes the trial (RaC, Diff-DAgger)"
    flags: ["--operator={own_judgement: true, handback: finish, max_takeover_s: 30.0}"]
  more_demos:
    # the default rounds' takeovers hold 419 and 545 operator frames; demonstrations 21-23 hold 454
    tests: "less data or worse data: D_I^23, as many demonstration frames as the takeovers' operator frames"
    flags: ["--subsets=[20, 23]"]
    policy: pi_I_23
  finish_share_25:
    # op_finish's takeovers hold 37-42 % of π_IT^a's frames (with their context, about half), the default's 25 %
    tests: "the finishing operator's takeovers at a quarter of the samples, the default round's share"
    flags: ["--operator={own_judgement: true, handback: finish, max_takeover_s: 30.0}", "--round_train_args=[--takeover_share=0.25]"]
  op_once:
    tests: "the operator: one takeover per rollout"
    flags: ["--operator={own_judgement: true, handback: progress, max_takeover_s: 12.0, takeovers_per_trial: 1}"]
