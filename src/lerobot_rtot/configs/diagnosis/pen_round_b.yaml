# Why pen-in-box's second round does not pay (docs/results/pen_in_box_state/round_b/: π_IT^b 20 points below
# π_I^60 on the seeds that confirmed it): the state lane's rounds a and b at today's defaults on two diagnosis
# seeds, π_IT^b's training changed per variant, scored against π_I^20 / 40 / 60 on the same 50 trials.
#   rtot-diagnose --config_path=configs/diagnosis/pen_round_b.yaml
# Results: docs/results/takeover_diagnosis/pen_round_b/
experiment: state
task: pen_in_box
seeds: [1000, 1001]
round: b
# π_I^10 and π_I^30 left out for time: no row reads them
flags: ["--round_detector=null", "--operator={own_judgement: true}", "--subsets=[20, 40]"]
output_dir: outputs/diagnosis/pen_round_b
variants:
  default:
    tests: "the protocol as it is: a quarter of π_IT^b's samples from the union's 40 takeovers, as π_IT^a's from 20"
  share_per_round:
    # π_IT^a's flags are the default's, so π_IT^a and round b's takeovers are reused: only π_IT^b trains again
    tests: "balance: each round's takeovers a quarter of the draw, the data before keeping its proportions (0.4375)"
    flags: ["--takeover_share_per=round"]
  share_10:
    # both rounds' π_IT change, so round b is collected again behind the new π_IT^a
    tests: "balance: a tenth of both rounds' samples from takeovers (are takeover samples worth less than D_I^20's?)"
    flags: ["--takeover_share=0.1"]
  score_asks:
    # round a is pen_who_decides.yaml's score_asks (the same flags and stages: its run folder copied here, so only
    # round b runs); round b's takeovers asked for the same way, behind that π_IT^a
    tests: "who decides, both rounds: the policy's own score asks (plan_loss over its threshold), the operator only then"
    flags: ["--round_detector=plan_loss", "--operator={own_judgement: false}"]
  random_asks:
    # round a is pen_who_decides.yaml's random_asks (copied where it ran), at the score's seed-1000 rate there
    tests: "who decides, both rounds: requests at random at the score's round-a rate on seed 1000 (0.254 per s)"
    flags: ["--operator={own_judgement: false, random_requests_per_s: 0.254}"]
