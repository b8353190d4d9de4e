"""The recording session behind `rtot-record` (and each round of `rtot-round`): connect the devices, run the
episodes, hand the takeovers to the writer process; `scripts/record.py` is its command line."""

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

from lerobot.configs import PreTrainedConfig
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.robots import RobotConfig, make_robot_from_config
from lerobot.robots.robot import Robot
from lerobot.teleoperators import Teleoperator, TeleoperatorConfig, make_teleoperator_from_config
from lerobot.utils.constants import HF_LEROBOT_HOME
from lerobot.utils.keyboard_input import init_keyboard_listener

from ..choices import check_choice
from ..datasets import DatasetRef
from ..ood.detector import load_detector
from ..policy.checkpoint import policy_from_cli
from ..policy.runner import PolicyRunner
from ..schema import robot_dataset_features
from ..takeover.alert_sound import AlertSound, announcer
from ..takeover.loop import LoopOptions, run_loop
from ..takeover.ood_alert import OodAlert
from ..takeover.recorder import Ending, TakeoverRecorder
from ..takeover.session import recording
from ..takeover.trigger import TRIGGER_MODES
from ..takeover.writer import DatasetWriter
from ..teleoperators.keyboard import KeyboardTwist
from ..viz.live import LiveView
from .resume import ResumePoint, note_rollouts, resume_point

logger = logging.getLogger(__name__)


@dataclass
class RtotRecordConfig:
    robot: RobotConfig
    teleop: TeleoperatorConfig
    dataset: DatasetRecordConfig
    policy: PreTrainedConfig | None = None  # --policy.path: the checkpoint that drives (with --takeover)
    # go on with the dataset at --dataset.root (as lerobot-record's --resume): its episodes are kept, the recording
    # goes on after the rollout it stopped in (in simulation that rollout plays again: recording/resume.py)
    resume: bool = False
    takeover: bool = False  # the policy drives and the operator takes over; needs --policy.path
    context_s: float = 3.0  # seconds of pre-takeover frames saved with each takeover
    min_takeover_s: float = 0.5  # shorter takeovers are discarded (and said so)
    num_takeovers: int = 0  # with --takeover: stop once this many are saved (0: after --dataset.num_episodes rollouts)
    trigger_mode: str = "hold"  # hold | toggle
    # with --takeover: a release ends the rollout (RaC: recover, finish the task, reset) instead of handing back
    release_ends_rollout: bool = False
    handover_s: float = 2.0  # absolute-position leader arms are first moved to the follower (0: off)
    # with --takeover: a takeover under way when --dataset.episode_time_s runs out goes on this long, so the operator
    # finishes the correction rather than the clock cutting it (0: the clock cuts it)
    takeover_overtime_s: float = 0.0
    keep_unfinished_takeovers: bool = True  # with --takeover: keep a takeover the clock cut while the operator drove
    round_name: str = ""  # stored with every episode (e.g. "a", "b")
    # seed the policy's sampling noise per rollout (in simulation per trial) and tick: a simulated round repeats
    noise_seed: int | None = None
    ood_detector: Path | None = None  # a detector fitted for this policy (rtot-ood): distances per frame, alerts
    ood_request_takeover: bool = False  # on an OOD alert, ask the teleop to take over (the simulated operator)
    ood_sound: str = "bell"  # the alert's sound: tone (a chime through paplay/aplay/afplay), bell, off
    play_sounds: bool = True  # speak the episode starts, as lerobot-record does (spd-say/say)
    display_data: bool = False  # live view in rerun
    display_ip: str | None = None  # stream to a remote rerun viewer instead of spawning one
    display_port: int | None = None  # that viewer's port
    display_save: Path | None = None  # write the live view to this .rrd file instead

    def __post_init__(self) -> None:
        self.policy = policy_from_cli() or self.policy
        if self.takeover and self.policy is None:
            raise ValueError("--takeover=true needs the policy that drives: pass --policy.path=<checkpoint>/"
                             "pretrained_model (or drop --takeover to record initial demonstrations)")
        if not self.takeover and self.policy is not None:
            raise ValueError("--policy.path is only used with --takeover=true; pass both, or neither")
        if self.release_ends_rollout and not self.takeover:
            raise ValueError("--release_ends_rollout ends a policy's rollout at the operator's release: it needs "
                             "--takeover=true (a demonstration ends with → or --dataset.episode_time_s)")
        if self.ood_detector is not None and not self.takeover:
            raise ValueError("--ood_detector scores the policy's observations: it needs --takeover=true")
        # before the writer starts: nothing to undo
        for name in ("context_s", "min_takeover_s", "handover_s", "takeover_overtime_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"--{name}={getattr(self, name)} must be >= 0 seconds")
        check_choice("--trigger_mode", self.trigger_mode, TRIGGER_MODES)
        if not self.dataset.repo_id:
            raise ValueError("pass --dataset.repo_id (and --dataset.root for a local folder)")
        if self.dataset.fps <= 0 or self.dataset.episode_time_s <= 0:
            raise ValueError(f"--dataset.fps={self.dataset.fps} and --dataset.episode_time_s="
                             f"{self.dataset.episode_time_s} must both be > 0")

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]


def dataset_root(dcfg: DatasetRecordConfig) -> Path:
    return Path(dcfg.root) if dcfg.root else HF_LEROBOT_HOME / dcfg.repo_id


def dataset_writer(dcfg: DatasetRecordConfig, robot: Robot, features: dict[str, dict],
                   takeover: bool, resume: bool = False) -> DatasetWriter:
    """The writer process for a new dataset (`resume`: an existing one). Images go to writer threads there, and
    in takeover mode videos are encoded while recording, so closing an episode does not wait for a whole video."""
    return DatasetWriter(resume=resume, create_kwargs=dict(
        repo_id=dcfg.repo_id, fps=dcfg.fps, features=features, root=dataset_root(dcfg), robot_type=robot.name,
        use_videos=dcfg.video,
        image_writer_threads=dcfg.num_image_writer_threads_per_camera * len(getattr(robot, "cameras", {})),
        image_writer_processes=dcfg.num_image_writer_processes,
        streaming_encoding=dcfg.streaming_encoding or (takeover and dcfg.video),
        encoder_threads=dcfg.encoder_threads,  # not encoder_queue_maxsize: the writer's queue drops no frame
        rgb_encoder=dcfg.rgb_encoder, depth_encoder=dcfg.depth_encoder))


def connect(*devices: Robot | Teleoperator) -> None:
    """Connect every device or none: a failure disconnects those that did and names the one that did not."""
    done: list[Robot | Teleoperator] = []
    for device in devices:
        try:
            device.connect()
        except Exception as e:
            for d in done:
                d.disconnect()
            kind = "--robot" if isinstance(device, Robot) else "--teleop"
            raise ConnectionError(f"{type(device).__name__} did not connect ({e}); check that it is powered, "
                                  f"plugged in and not in use by another program, and its {kind}.* flags") from e
        done.append(device)


@dataclass
class Recorded:
    """What a recording left: `episodes` saved episodes of `frames` frames in all, in `root` (removed if none),
    from `rollouts` rollouts; `discarded` takeovers were shorter than the minimum, or unfinished; the policy
    drove `policy_s` seconds."""

    repo_id: str
    root: Path
    episodes: int
    frames: int
    rollouts: int = 0
    discarded: int = 0
    policy_s: float = 0.0


def rtot_record(cfg: RtotRecordConfig) -> Recorded:
    robot = make_robot_from_config(cfg.robot)
    teleop = make_teleoperator_from_config(cfg.teleop)
    features = robot_dataset_features(robot, cfg.dataset.video)
    policy = None
    if cfg.takeover:  # loading checks the policy against the robot's features, before anything is created
        policy = PolicyRunner(cfg.policy.pretrained_path, features, cfg.policy.device or "cpu", cfg.dataset.single_task,
                              robot.name, noise_seed=cfg.noise_seed)
        if cfg.ood_detector is not None:
            policy.attach_detector(load_detector(cfg.ood_detector))
    if cfg.ood_request_takeover and not hasattr(teleop, "request_takeover"):
        raise ValueError(f"--ood_request_takeover: {type(teleop).__name__} cannot take over by itself (the "
                         "simulated operator can); a person gets the alert")
    root = dataset_root(cfg.dataset)
    if root.exists() and not cfg.resume:
        raise FileExistsError(f"{root} already exists: rtot-record starts a new dataset; pass a new --dataset.root "
                              "(datasets are joined afterwards with rtot-dataset --operation.type=merge), or "
                              "--resume=true to go on with it")
    if cfg.resume and not root.exists():
        raise FileNotFoundError(f"--resume=true: there is no recording at {root} to go on with; check "
                                "--dataset.root, or drop --resume to start it")
    connect(teleop, robot)  # before anything is created: a device that does not answer leaves nothing behind
    view = listener = None
    try:
        if cfg.display_data or cfg.display_save:
            view = LiveView(list(robot.action_features), save_to=cfg.display_save, ip=cfg.display_ip,
                            port=cfg.display_port)
        if isinstance(teleop, KeyboardTwist):  # one terminal, one listener: the teleop passes LeRobot's keys on
            events = teleop.session_events
        else:  # LeRobot's keys: → ends a rollout, Esc stops recording
            listener, events = init_keyboard_listener()
        return _record_session(cfg, robot, teleop, features, policy, view, events)
    finally:
        for device in (robot, teleop):
            if device.is_connected:
                device.disconnect()
        if view is not None:
            view.close()
        if listener is not None:
            listener.stop()


def _record_session(cfg: RtotRecordConfig, robot: Robot, teleop: Teleoperator, features: dict[str, dict],
                    policy: PolicyRunner | None, view: LiveView | None, events: dict[str, bool]) -> Recorded:
    """The recording itself, on connected devices: rollouts (or demos) until enough are saved or Esc."""
    sim_world = getattr(robot, "world", None)  # in simulation a trial can end by itself
    ref = DatasetRef(cfg.dataset.repo_id, dataset_root(cfg.dataset))
    start = resume_point(ref, replays=sim_world is not None) if cfg.resume else ResumePoint()
    if start.rollout and sim_world is not None:
        robot.reset_episode(rollout=start.rollout)
        if start.trial is not None and sim_world.config != start.trial:
            raise ValueError(f"--resume=true: rollout {start.rollout} of {ref.path} was trial {start.trial}, this "
                             f"robot's is {sim_world.config}; resume with the --robot flags it was recorded with")
    start.apply(ref)
    alert = None
    if policy is not None and policy.detector is not None:
        alert = OodAlert(policy.detector.threshold, teleop.request_takeover if cfg.ood_request_takeover else None,
                         AlertSound(cfg.ood_sound), policy.detector.alarm)
    say = announcer(cfg.play_sounds)
    writer = dataset_writer(cfg.dataset, robot, features, takeover=cfg.takeover, resume=ref.path.exists())
    meta = {"source": "takeover" if cfg.takeover else "teleop", "round": cfg.round_name,
            "policy": str(cfg.policy.pretrained_path) if cfg.policy is not None else None}
    recorder = TakeoverRecorder(writer, cfg.dataset.single_task, len(robot.action_features),
                                context_s=cfg.context_s if cfg.takeover else 0.0,
                                min_operator_s=cfg.min_takeover_s, meta=meta, stats=start.stats)
    note_rollouts(writer.root, start.rollout, recorder.stats)  # what a taken-out rollout's episodes leave

    def enough() -> bool:
        return cfg.takeover and 0 < cfg.num_takeovers <= len(recorder.stats.kept)

    def stop() -> bool:
        return events["exit_early"] or enough() or (sim_world is not None and sim_world.is_done())

    options = LoopOptions(fps=cfg.dataset.fps, max_ticks=round(cfg.dataset.episode_time_s * cfg.dataset.fps),
                          takeover=cfg.takeover, trigger_mode=cfg.trigger_mode, realtime=sim_world is None,
                          release_ends_rollout=cfg.release_ends_rollout,
                          handover_s=cfg.handover_s, overtime_s=cfg.takeover_overtime_s,
                          keep_unfinished=cfg.keep_unfinished_takeovers, stop=stop,
                          on_tick=view.log_tick if view is not None else None,
                          ood_alert=alert)
    with recording(recorder):
        rollout, redo = start.rollout, False
        while rollout < cfg.dataset.num_episodes and not events["stop_recording"] and not enough():
            events["exit_early"] = events["rerecord_episode"] = False
            if (rollout > start.rollout or redo) and hasattr(robot, "reset_episode"):
                robot.reset_episode(robot.world.config if redo else None)  # a redo replays the same trial
            trial = sim_world.config if sim_world is not None else None
            recorder.new_rollout(rollout=rollout, **({"trial": trial} if trial is not None else {}))
            if policy is not None:
                policy.reset()
                # in simulation the trial's seed keys the noise, as an evaluation's does: a rollout is then the policy
                # alone on its trial (at batch size 1) until the operator's first press
                policy.start_episode(trial["seed"] if trial is not None else rollout)
            say(f"Recording {'rollout' if cfg.takeover else 'episode'} {rollout + 1} of {cfg.dataset.num_episodes}")
            run_loop(robot, teleop, recorder, features, options, policy)
            redo = events["rerecord_episode"] and not cfg.takeover
            if redo:
                recorder.drop("re-recording this episode (←)")
                continue
            if not cfg.takeover:
                recorder.end(Ending.EPISODE_END)
            rollout += 1
            if not (enough() or events["stop_recording"]):  # one the stop cut short plays again, as before
                note_rollouts(writer.root, rollout, recorder.stats)
    say("Stop recording")
    if recorder.stats.saved == 0:  # an empty dataset is not one LeRobot loads: leave nothing
        shutil.rmtree(writer.root, ignore_errors=True)
    return Recorded(cfg.dataset.repo_id, writer.root, recorder.stats.saved,
                    sum(e.context_frames + e.operator_frames for e in recorder.stats.kept), rollout,
                    recorder.stats.discarded, recorder.stats.policy_frames / cfg.dataset.fps)


def push_to_hub(rec: Recorded, dcfg: DatasetRecordConfig) -> None:
    """Upload as `lerobot-record` does (its default); a failed upload leaves the dataset as saved."""
    try:
        DatasetRef(rec.repo_id, rec.root).load().push_to_hub(tags=dcfg.tags, private=dcfg.private)
    except Exception as e:
        raise RuntimeError(f"the dataset is saved in {rec.root}, but pushing it to the Hub as {rec.repo_id} failed "
                           f"({type(e).__name__}: {e}); push it later (LeRobotDataset.push_to_hub), or record with "
                           "--dataset.push_to_hub=false") from e
    logger.info("pushed %s to the Hub", rec.repo_id)
