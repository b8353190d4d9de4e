# Trousers folding with pen's two strongest variants (docs/results/takeover_diagnosis/pen_in_box/): the state
# lane's round a, the operator that finishes the trial against the default, on two seeds. The data control
# (D_I^20 plus as many demonstration frames as the default round's operator frames) joins once the default
# round has run and its frames are counted, as pen's did.
#   rtot-diagnose --config_path=configs/diagnosis/trousers_fold.yaml
experiment: state
task: trousers_fold
seeds: [1000, 1001]
flags: ["--demos=40", "--subsets=[20]", "--rounds=[a]"]
output_dir: outputs/diagnosis/trousers_fold
variants:
  default:
    tests: the protocol as it is
  op_finish:
    tests: "the operator: once in, finishes the trial (RaC, Diff-DAgger)"
    flags: ["--operator={handback: finish, max_takeover_s: 30.0}"]
