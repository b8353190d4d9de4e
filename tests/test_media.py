"""The pictures people look at: an episode's video plays in a browser (H.264, yuv420p) and shows its frames."""

import av
import cv2
import numpy as np

from lerobot_rtot.sim.media import save_strip, save_video


def frames(n: int, size: tuple[int, int]) -> list[dict[str, np.ndarray]]:
    """Two cameras; frame i of each is one flat grey level, rising with i."""
    return [{cam: np.full((*size, 3), (20 * i + k * 5) % 256, np.uint8) for k, cam in enumerate(("a", "b"))}
            for i in range(n)]


def test_an_episode_video_is_h264_with_every_frame(tmp_path):
    path = save_video(tmp_path / "ep.mp4", frames(8, (33, 40)), fps=10)  # odd height: cropped to even
    with av.open(str(path)) as f:
        stream = f.streams.video[0]
        assert stream.codec_context.name == "h264" and stream.codec_context.pix_fmt == "yuv420p"
        decoded = [fr.to_ndarray(format="rgb24") for fr in f.decode(stream)]
    assert len(decoded) == 8 and decoded[0].shape == (32, 80, 3)  # both cameras side by side
    levels = [float(d[:, :40].mean()) for d in decoded]
    np.testing.assert_allclose(levels, [20 * i for i in range(8)], atol=3)


def test_a_strip_has_one_row_per_camera(tmp_path):
    png = cv2.imread(str(save_strip(tmp_path / "s.png", frames(20, (16, 16)), columns=4)))
    assert png.shape == (32, 64, 3)


def test_the_expert_command_saves_a_strip_and_a_video_per_trial(tmp_path):
    from lerobot_rtot.scripts.run_expert import RunExpertConfig, run_expert
    from lerobot_rtot.scripts.trial_flags import TrialEnv, TrialRun

    cfg = RunExpertConfig(env=TrialEnv(task="pen_in_box", image_size=32), eval=TrialRun(n_episodes=1),
                          output_dir=tmp_path, video=True)
    (result,) = run_expert(cfg)
    assert result.score.success
    seed = result.config["seed"]
    assert (tmp_path / f"pen_in_box_floating_trial{seed}.png").exists()
    with av.open(str(tmp_path / f"pen_in_box_floating_trial{seed}.mp4")) as f:
        assert sum(1 for _ in f.decode(video=0)) == result.ticks + 1  # the start, then one frame per tick
