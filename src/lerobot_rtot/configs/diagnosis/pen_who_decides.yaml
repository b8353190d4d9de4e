# Who decides when to take over (issue 31, item 3): pen-in-box's round a on the same π_I^20 and trials three ways,
# the operator's own judgement (today), the requests of the policy's own live score and only those, and requests
# at random at the rate the score asked (takeovers per second the policy drove, measured in its round).
#   rtot-diagnose --config_path=configs/diagnosis/pen_who_decides.yaml
# Results: docs/results/takeover_diagnosis/pen_who_decides/
experiment: state
task: pen_in_box
seeds: [1000, 1001]  # every way on 1000 (the issue's), the best of them then on 1001 too
round: a
# the default run is the rounds' run of configs/diagnosis/pen_round_b.yaml (the same flags); the variants stop
# after round a
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--subsets=[20, 40]"]
output_dir: outputs/diagnosis/pen_who_decides
variants:
  default:
    tests: "the operator's own judgement: setbacks, stalls, drift (today)"
  score_asks:
    # plan_loss: the denoising loss of the chunk the policy plans, the one policy score whose live cost fits a
    # 10 fps tick (docs/results/pen_in_box_state/round_b/)
    tests: "the policy's own score asks (plan_loss over its calibrated threshold), the operator only then"
    flags: ["--rounds=[a]", "--round_detector=plan_loss", "--operator={own_judgement: false}"]
  random_asks:
    # score_asks' round on seed 1000: 20 presses (0 discarded) in 78.6 s the policy drove, 0.254 per second
    tests: "requests at random, at the rate the score asked"
    flags: ["--rounds=[a]", "--operator={own_judgement: false, random_requests_per_s: 0.254}"]
  op_at_miss:
    # the operator's takeovers begin after a missed grasp has risen without the pen (experiment/pen_grasps: 33 of
    # the default rounds' 80 on these seeds) or while it sits closed beside it: one that takes over an empty grasp
    # when it is seen (0.5 s, trousers' setting; that did not pay there) labels the regrasp at the miss
    tests: "the operator's own judgement, and an empty grasp taken over when seen (0.5 s closed on nothing)"
    flags: ["--rounds=[a]", "--operator={own_judgement: true, empty_grasp_s: 0.5}"]
