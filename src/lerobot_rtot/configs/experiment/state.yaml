# The state lane: the paper's protocol with policies that see the robot's tcp state and the task's object state
# (no cameras), at the scale chosen by training π_I^60 alone (docs/results/README.md, "the scale"). Pick the task
# on the command line:
#   rtot-experiment --config_path=configs/experiment/state.yaml --task=pen_in_box
name: state
task: pen_in_box
state_only: true
state: tcp
env_state: true
demos: 60
# π_I^10 and π_I^30 beside the paper's π_I^20 / 40 / 60: the curve of score against the seconds the expert drove
# (report/expert_time.png), on which the rounds' π_IT are read; round a still starts from π_I^20
subsets: [10, 20, 30, 40]
round_from: 20
rounds: [a, b]
takeovers: 20
# rollouts a round may play to collect them: at the held-out split of ba2413a the asking threshold is met less
# often (pen seed 1300's round b: 16 takeovers in 100 rollouts; rice seed 1300's round a: 7 in 65); a round that
# finds its takeovers sooner plays no more, and the number is not in the round's key
takeover_rollouts: 200
train_config: state
train_steps: 3000  # the scale check's pick on pen-in-box (6 000: 94 %, above the band; 1 500: 14 %); docs/results/README.md
# every task's environment state min-max normalized, as the preset does: the trousers' landmarks seen from the tool
# since its revision 2 sweep as widely as the tool does (seen from the table and min-max scaled, π_I lost 16 points,
# so they were fed raw until then; docs/results/takeover_diagnosis/trousers_grasps/README.md)
eval_paper: 10
eval_extended: 40
eval_batch_size: 10
eval_workers: 2  # two evaluations at once: each is single-threaded, so both cores work
# two trainings at once, one torch thread each (two threads stall beside any other busy process), and round a
# beside them once π_I^20 is trained
train_workers: 2
estimators: [mcd, oas]
# who decides when to take over: the policy's own live score asks (plan_loss over its threshold, fitted for each
# round's driver), and the operator comes in then and only then; against the operator's own judgement on seeds
# nothing was chosen on, pen +10 / +22 points (rounds a / b), trousers +12, rice level (docs/defaults.md). The
# operator's own judgement instead: --round_detector=null --operator='{own_judgement: true}'
round_detector: plan_loss
operator: {own_judgement: false}
