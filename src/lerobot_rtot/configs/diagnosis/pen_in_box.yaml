# Why pen-in-box's takeovers make π_IT worse than π_I: the state lane's round a (D_I^20, π_I^20 driving, 20
# takeovers) with one thing changed per variant, on two seeds; π_I^20 and π_I^40 on the same 50 trials beside it.
#   rtot-diagnose --config_path=configs/diagnosis/pen_in_box.yaml
# Results: docs/results/takeover_diagnosis/pen_in_box/
experiment: state
task: pen_in_box
seeds: [1000, 1001]
# D_I^40 is D_I^60's first 40 demonstrations (the expert is deterministic per trial): the protocol's π_I^20 and
# π_I^40, without π_I^60 and round b, which no row reads
# the operator (handing back at progress) and the natural share of takeover samples pinned: the defaults when
# these rows ran, so they rerun as they ran
flags: ["--round_detector=null", "--demos=40", "--subsets=[20]", "--rounds=[a]", "--operator={own_judgement: true, handback: progress, max_takeover_s: 12.0}",
        "--takeover_share=null"]
output_dir: outputs/diagnosis/pen_in_box
variants:
  default:
    tests: the protocol as it is (the operator hands back 0.5 s after progress)
  stats_initial:
    tests: "normalization: D_I^20's statistics, not the union's"
    flags: ["--round_train_args=[--normalization_stats=initial]"]
  more_demos:
    # the default rounds' takeovers hold 419 and 504 operator frames; demonstrations 21-28 hold 470
    tests: "less data or worse data: D_I^28, as many demonstration frames as the takeovers' operator frames"
    flags: ["--subsets=[20, 28]"]
    policy: pi_I_28
  op_finish:
    tests: "the operator: once in, finishes the trial (RaC, Diff-DAgger)"
    flags: ["--operator={own_judgement: true, handback: finish, max_takeover_s: 20.0}"]
  finetune:
    tests: "training: fine-tune π_I^20 on the union (its own statistics) instead of a fresh start"
    flags: ["--round_init=driver", "--round_train_args=[--normalization_stats=initial]"]
  share_50:
    tests: "balance: half of the samples from takeovers (IWR)"
    flags: ["--round_train_args=[--takeover_share=0.5]"]
  op_once:
    tests: "the operator: one takeover per rollout"
    flags: ["--operator={own_judgement: true, handback: progress, max_takeover_s: 12.0, takeovers_per_trial: 1}"]
  op_settle:
    tests: "the operator: hands back 2 s after progress, not 0.5 s"
    flags: ["--operator={own_judgement: true, handback: progress, max_takeover_s: 12.0, settle_s: 2.0}"]
  share_25:
    tests: "balance: a quarter of the samples from takeovers"
    flags: ["--round_train_args=[--takeover_share=0.25]"]
  finish_share_25:
    # op_finish's takeovers hold about half of π_IT^a's frames with their context; the default round's a quarter
    tests: "the finishing operator's takeovers at a quarter of the samples, the default round's share"
    flags: ["--operator={own_judgement: true, handback: finish, max_takeover_s: 20.0}", "--round_train_args=[--takeover_share=0.25]"]
